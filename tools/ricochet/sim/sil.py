"""Run the SIL harness (build/bin/ricochet-sil) and read what it writes: the JSON summary and the per-tick CSV log.
Also reads course files (docs/course.md) with the same rules the harness applies. Used by `ricochet fly`, the
end-to-end tests and the demo's traverse."""
import csv
import json
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
SIL_BIN = Path(os.environ.get("RICOCHET_SIL", REPO / "build" / "bin" / "ricochet-sil"))
COURSES = REPO / "sil" / "courses"

# The gap rules of sil/course.c (a plan container must be able to carry every gap).
GAP_D_MIN, GAP_D_MAX, GAP_H_MAX, BARS_MAX = 0.5, 10.0, 2.0, 64
PHASES = ("HANG", "PUMP", "TAKEOFF", "FLIGHT", "CATCH", "SWING", "FAULT")


class CourseError(ValueError):
    pass


class SilError(RuntimeError):
    pass


@dataclass
class Course:
    name: str
    bars: list  # [(x, y)], bar 0 first

    def gaps(self):
        """[(d, h)] of each leap, bar i -> i + 1."""
        return [(b[0] - a[0], b[1] - a[1]) for a, b in zip(self.bars, self.bars[1:])]


def check_course(c):
    if not 2 <= len(c.bars) <= BARS_MAX:
        raise CourseError(f"a course needs 2..{BARS_MAX} bars, this one has {len(c.bars)}")
    for i, (x, y) in enumerate(c.bars):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise CourseError(f"bar {i}: position is not a finite number")
    for i, (d, h) in enumerate(c.gaps()):
        if not GAP_D_MIN <= d <= GAP_D_MAX:
            raise CourseError(f"gap {i} (bar {i} -> {i + 1}): d = {d:.3f} m outside {GAP_D_MIN}..{GAP_D_MAX} m "
                              f"(bars go in +x order)")
        if not abs(h) <= GAP_H_MAX:
            raise CourseError(f"gap {i} (bar {i} -> {i + 1}): h = {h:.3f} m outside -{GAP_H_MAX}..{GAP_H_MAX} m")
    return c


def load_course(path):
    """A Course from a course file, or CourseError saying what is wrong."""
    path = Path(path)
    if not path.exists() and (COURSES / f"{path}.json").exists():
        path = COURSES / f"{path}.json"   # a shipped course by name
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CourseError(f"{path}: {e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("bars"), list):
        raise CourseError(f"{path}: expected an object with a \"bars\" array")
    bars = []
    for i, b in enumerate(doc["bars"]):
        ok = isinstance(b, dict) and all(isinstance(b.get(k), (int, float)) and not isinstance(b.get(k), bool)
                                         for k in ("x", "y"))
        if not ok:
            raise CourseError(f"{path}: bar {i}: expected {{\"x\": number, \"y\": number}}")
        bars.append((float(b["x"]), float(b["y"])))
    try:
        return check_course(Course(str(doc.get("name", path)), bars))
    except CourseError as e:
        raise CourseError(f"{path}: {e}") from None


def write_course(course, path):
    doc = {"name": course.name, "bars": [{"x": x, "y": y} for x, y in course.bars]}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")


@dataclass
class SilRun:
    returncode: int
    summary: dict      # the JSON summary (None if the harness wrote none)
    stdout: str
    stderr: str
    log: Path = None   # the CSV log, when one was asked for

    @property
    def caught_all(self):
        s = self.summary
        return bool(s) and s["leaps_attempted"] > 0 and s["leaps_caught"] == s["leaps_attempted"]


# the options `ricochet fly` and `ricochet traverse` pass on to the harness as they are: the robot and its sensors
PLANT_OPTIONS = ("catch_tol", "noise", "latency", "seed", "plant")


def add_plant_arguments(p):
    """The robot the SIL simulates and its sensors, for a sub-command that runs the SIL (PLANT_OPTIONS)."""
    p.add_argument("--catch-tol", type=float, help="gripper capture tolerance, m (SIL default 0.02)")
    p.add_argument("--noise", help="sensor noise ANG[:RATE] (rad, rad/s)")
    p.add_argument("--latency", type=float, help="sensor latency, s")
    p.add_argument("--plant", metavar="FILE", help="the robot simulated, when it differs from robot.json "
                                                   "(plant file, docs/robustness.md)")
    p.add_argument("--seed", type=int, help="noise seed")


def run(plans=(), course=None, log=None, summary=None, bus=None, catch_tol=None, noise=None, latency=None,
        seed=None, settle=None, dwell=None, duration=None, until_phase=None, substeps=None, log_every=None,
        realtime=None, start=None, plant=None, extra=(), timeout=600, binary=None):
    """Runs the harness to completion and returns a SilRun. plans: plan container files, one per leap in course
    order; course: a course file path (or a Course, written to a temporary file); plant: a plant file (the robot
    simulated, docs/robustness.md)."""
    binary = Path(binary or SIL_BIN)
    if not binary.exists():
        raise SilError(f"{binary} is not built: run `make sil`")
    with tempfile.TemporaryDirectory(prefix="ricochet-sil-") as tmp:
        if isinstance(course, Course):
            cpath = Path(tmp) / "course.json"
            write_course(course, cpath)
            course = cpath
        summary = Path(summary) if summary else Path(tmp) / "summary.json"
        cmd = [str(binary), "--summary", str(summary)]
        for p in plans:
            cmd += ["--plan", str(p)]
        opt = {"--course": course, "--log": log, "--bus": bus, "--catch-tol": catch_tol, "--noise": noise,
               "--latency": latency, "--seed": seed, "--settle": settle, "--dwell": dwell, "--duration": duration,
               "--until-phase": until_phase, "--substeps": substeps, "--log-every": log_every,
               "--realtime": realtime, "--start": start, "--plant": plant}
        for k, v in opt.items():
            if v is not None:
                cmd += [k, str(v)]
        cmd += list(extra)
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        s = json.loads(summary.read_text()) if summary.exists() and summary.stat().st_size else None
    return SilRun(p.returncode, s, p.stdout, p.stderr, Path(log) if log else None)


def start(args, **popen):
    """Starts the harness in the background (e.g. on a bus, for `ricochet traverse`); returns the Popen."""
    if not SIL_BIN.exists():
        raise SilError(f"{SIL_BIN} is not built: run `make sil`")
    return subprocess.Popen([str(SIL_BIN)] + [str(a) for a in args], **popen)


def read_log(path):
    """The CSV log as a dict of column -> list of floats (columns in docs/sil.md)."""
    with open(path, newline="") as f:
        rows = csv.reader(f)
        head = next(rows)
        cols = [[] for _ in head]
        for r in rows:
            for c, v in zip(cols, r):
                c.append(float(v))
    return dict(zip(head, cols))
