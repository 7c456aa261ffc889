"""`make bench-course`: the default course flown by `ricochet traverse` in the SIL over CAN, continuous (the next
plan armed at the catch, each catch kept in the catch band where the planner can: the defaults), with the old
2 s dwell on each bar, and continuous without the catch band (--no-catch-band, docs/control.md "The catch
band"), and the report's course figures and planning time:
course speed, time from the start to the first release, time per leap, the shoulder's work per metre. The figures
are simulated time (deterministic for a given arming tick; the arming tick follows the host, so they can move a
little between runs). Writes a markdown section for docs/BENCHMARKS.md. Usage: bench_course.py OUT.md COURSE"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RUNS = ((0.0, ()), (2.0, ()), (0.0, ("--no-catch-band",)))   # (dwell s, options)
TARGET_SPEED = 1.0        # m/s, issue 13
TARGET_FIRST_S = 5.0      # s from rest to the first release, issue 13


def fly(course, dwell, opts, tmp):
    rep = Path(tmp) / f"dwell{dwell:g}{''.join(opts)}"
    cmd = [str(REPO / ".venv/bin/ricochet"), "traverse", "--course", course, "--dwell", f"{dwell:g}", "--report",
           str(rep), "--no-animation", "--quiet", *opts]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    if not (rep / "summary.json").exists():
        raise SystemExit(f"bench-course: {' '.join(cmd)} wrote no report (exit {p.returncode}): {p.stderr.strip()}")
    return p.returncode, json.loads((rep / "summary.json").read_text())


def _f(v, fmt="{:.2f}"):
    return "-" if v is None else fmt.format(v)


def main(argv):
    out, course = Path(argv[0]), argv[1]
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench-course-") as tmp:
        for dw, opts in RUNS:
            runs.append((dw, " ".join(opts) or "-", *fly(course, dw, opts, tmp)))
    name = runs[0][3]["course"]
    lines = ["## Course traverse: speed, time per leap, shoulder work", "",
             f"Command: `make bench-course` (tests/sil/bench_course.py running `ricochet traverse --course {course} "
             "--dwell D --no-animation`, the figures from its summary.json `metrics` and per-leap timing; "
             "docs/demo.md). D = 0: the next plan armed at the catch (the default, what `make demo` flies); D = 2: "
             "the former default; --no-catch-band: the catches not asked to keep the catch band (docs/control.md, 'The "
             "catch band'). Planning "
             "s: the traverse's own wall time for planning the course. Issue 13's targets: course speed >= "
             f"{TARGET_SPEED:g} m/s, first release <= {TARGET_FIRST_S:g} s after the start at rest. Simulated "
             "seconds.", "",
             "| course | dwell s | options | result | first release s (target) | first release to last catch s | "
             "distance m | course speed m/s (target) | shoulder work J/m: abs (in, out) | simulated s | planning s "
             "(wall) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for dw, opt, rc, s in runs:
        m = s["metrics"]
        wm = m["shoulder_work_J_per_m"]
        work = "-" if not wm else f"{wm['abs_J']:.2f} ({wm['positive_J']:.2f}, {wm['negative_J']:.2f})"
        fr, sp = m["t_first_release_s"], m["course_speed_m_s"]
        lines.append(f"| {name} | {dw:g} | {opt} | {s['result']} (exit {rc}) | {_f(fr)} "
                     f"({'<=' if fr is not None and fr <= TARGET_FIRST_S else 'NOT <='} {TARGET_FIRST_S:g}) | "
                     f"{_f(m['traverse_s'])} | {m['distance_m']:g} | {_f(sp, '{:.3f}')} "
                     f"({'>=' if sp is not None and sp >= TARGET_SPEED else 'NOT >='} {TARGET_SPEED:g}) | {work} | "
                     f"{s['sim_time_s']} | {_f((s.get('timing') or {}).get('plan_s'), '{:.1f}')} |")
    for dw, opt, rc, s in runs:
        lines += ["", f"Per leap, dwell {dw:g} s, options {opt} (on the bar: from the catch of the bar it leaps from, or the start, "
                  "to its release; pump: from the arming to the release):", "",
                  "| leap | d, h m | result | on the bar s | pump s | release to release s | flight s | "
                  "shoulder work J: abs (in, out) |", "|---|---|---|---|---|---|---|---|"]
        for r in s["leaps"]:
            a = r.get("achieved") or {}
            w = a.get("shoulder_work")
            ws = "-" if not w else f"{w['abs_J']:.1f} ({w['positive_J']:.1f}, {w['negative_J']:.1f})"
            lines.append(f"| {r['leap']} | {r['d']:g}, {r['h']:+g} | {r['status']} | {_f(a.get('on_bar_s'))} | "
                         f"{_f(a.get('pump_time_s'))} | {_f(a.get('release_to_release_s'))} | "
                         f"{_f(a.get('flight_time_s'), '{:.3f}')} | {ws} |")
    lines.append("")
    out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1:])
