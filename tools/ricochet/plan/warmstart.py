"""Warm starts for the take-off planner: a table of solved plans over a coarse (d, h) grid (docs/takeoff.md,
'Planning time').

`python -m ricochet.plan.warmstart --out build/gen/takeoff_table.json` (the make rule `make takeoff-table`, a
prerequisite of the Python and SIL tests) plans every node of GRID_D x GRID_H with the full multi-start search
(`plan_takeoff(table=False)`), then tries each node again from its neighbours' solutions and keeps the lowest
objective, then solves each node at the fixed pump energies of LEVELS (`plan_takeoff(e_pump=...)`: the least peak
torque at each energy, the front a start level chooses from). Only robust plans go into the table.
plan_takeoff then starts from the table, stage 2 only: without e_start from the cell's corners and their
interpolation (`Table.starts`); with e_start from the fixed-energy plans scored by the objective they would have
(`Table.pinned_starts`). It runs the full search only when no start from the table gives a robust plan, or when
the course is outside the grid.

The table is generated, never edited. Its key is a hash of what the solutions depend on: the robot (robot.json as
loaded), the margins, the swing constraint (k, b), the degree and table sizes, the grid and levels, and the text of
the planner's sources. `load_for` returns the table only when the key matches the call; otherwise (another robot,
a changed planner, other margins) the planner falls back to the full search, so a stale table can cost time but
never changes what is planned for the robot in hand. The make rule remakes the table when robot.json or those
sources change. The plans from it are deterministic: the starts and their order are a function of the course
and the table, never of time.
"""
import argparse
import hashlib
import json
import math
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ricochet.params import load

REPO = Path(__file__).resolve().parents[3]
DEFAULT_PATH = REPO / "build" / "gen" / "takeoff_table.json"
GRID_D = tuple(round(2.5 + 0.5 * i, 2) for i in range(12))     # 2.5 .. 8.0 m
GRID_H = (-0.5, -0.25, 0.0, 0.25, 0.5)
# the plans solved per node: None (no e_start: today's objective) and the least-torque plans at these pump energies
# (plan_takeoff(e_pump=...)), fractions of the highest swing below the bar on the pump constraint (e_top; 0.95 e_top
# is the planner's cap on e_pump): the front of peak torque against pump energy that a start level chooses from
LEVELS = (None, 0.95, 0.8, 0.65, 0.5, 0.35)
# after the levels (at index len(LEVELS)), each node holds its least-torque plan whose catch keeps the catch band
# (catch.band_before; no e_start), or None: the starts of takeoff.keep_band (the multi-start search with the band's
# rows took 2-8 s a leap)
# what the solutions depend on besides the robot and the call's arguments
SOURCES = ("takeoff.py", "leapsim.py", "catch.py", "model.py", "profiles.py", "warmstart.py", "../params.py")
VERSION = 4


def _sources_digest():
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in SOURCES:
        h.update(name.encode())
        h.update((here / name).read_bytes())
    return h.hexdigest()


_SOURCES = _sources_digest()


def key(robot, margins, k, b, degree, n_takeoff, n_flight):
    """The hash a table is valid for (hex)."""
    doc = {"version": VERSION, "robot": asdict(robot), "margins": asdict(margins), "k": float(k), "b": float(b),
           "degree": int(degree), "n_takeoff": int(n_takeoff), "n_flight": int(n_flight),
           "grid_d": list(GRID_D), "grid_h": list(GRID_H), "levels": list(LEVELS), "sources": _SOURCES}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _cls(entry):
    """The class of a solution that interpolation must not mix: the catch branch (sign of theta2f) and the body's
    whole turns in flight."""
    return (entry["x"][-3] > 0, entry["turns"])


class Table:
    """Solved plans on the grid: plans[(i, j)][level] for GRID_D[i], GRID_H[j] and LEVELS[level] (None where no
    robust plan was found); e_top: the level scale, J."""

    def __init__(self, plans, e_top):
        self.plans, self.e_top = plans, e_top

    def __bool__(self):
        return True

    @staticmethod
    def covers(d, h):
        return GRID_D[0] <= d <= GRID_D[-1] and GRID_H[0] <= h <= GRID_H[-1]

    def starts(self, d, h, e_start=None):
        """Start points (name, x) for a course without a start level, in the order to try: the interpolation of the
        cell's corners of the nearest corner's class, then those corners, nearest first. Empty outside the grid
        (the full search runs)."""
        if not self.covers(d, h):
            return []
        return [(n, x) for n, x, _, _ in self._cell(d, h, 0)]

    def band_starts(self, d, h):
        """Start points (name, x) whose catch keeps the catch band, as `starts` orders them; empty outside the grid."""
        if not self.covers(d, h):
            return []
        return [(n, x) for n, x, _, _ in self._cell(d, h, len(LEVELS))]

    def pinned_starts(self, d, h, e_start, weight, e_max):
        """Candidates (estimated objective, e_pump, name, x) for a course planned from the swing level e_start:
        the table's plans at fixed pump energies (and the no-e_start plan at its own), interpolated to the
        course, plus the plan at e_pump = e_start (at most e_max) interpolated between the two fixed energies
        around it; each scored z + weight |e_pump - e_start| / e_top with z interpolated from the table, best
        first. Empty outside the grid."""
        if not self.covers(d, h):
            return []
        pts = []
        for lv in range(len(LEVELS)):
            cell = self._cell(d, h, lv)
            if cell:
                name, x, e, _ = cell[0]
                pts.append((e, float(x[-1]), name, x))
        score = lambda e, z: z + weight * abs(e - e_start) / self.e_top
        out = [(score(e, z), e, n, x) for e, z, n, x in pts]
        et = min(e_start, e_max)
        pts.sort(key=lambda p: p[0])
        for (ea, za, na, xa), (eb, zb, nb, xb) in zip(pts, pts[1:]):
            if ea <= et <= eb and eb - ea > 1e-9:
                t = (et - ea) / (eb - ea)
                same = len(xa) == len(xb) and (xa[-3] > 0) == (xb[-3] > 0)
                x = (1 - t) * xa + t * xb if same else (xa if t < 0.5 else xb)
                out.append((score(et, (1 - t) * za + t * zb), et, na if t < 0.5 else nb, x))
                break
        out.sort(key=lambda c: (c[0], c[1]))
        return out

    def _cell(self, d, h, lv):
        """[(name, x, e_pump, weight)]: the interpolation of the corners of the nearest corner's class (when two or
        more), then the corners, nearest first."""
        i = min(int(np.searchsorted(GRID_D, d, side="right")) - 1, len(GRID_D) - 2)
        j = min(int(np.searchsorted(GRID_H, h, side="right")) - 1, len(GRID_H) - 2)
        u = (d - GRID_D[i]) / (GRID_D[i + 1] - GRID_D[i])
        v = (h - GRID_H[j]) / (GRID_H[j + 1] - GRID_H[j])
        corners = []
        for di, dj, wgt in ((0, 0, (1 - u) * (1 - v)), (1, 0, u * (1 - v)), (0, 1, (1 - u) * v), (1, 1, u * v)):
            e = self.plans.get((i + di, j + dj), [None] * (len(LEVELS) + 1))[lv]
            if e is not None:
                corners.append((math.hypot(u - di, v - dj), di, dj, wgt, e))
        if not corners:
            return []
        corners.sort(key=lambda c: (c[0], c[1], c[2]))
        out = []
        cls = _cls(corners[0][4])
        same = [c for c in corners if _cls(c[4]) == cls]
        wsum = sum(c[3] for c in same)
        if len(same) > 1 and wsum > 1e-9:
            out.append((corners[0][4]["strategy"], sum(c[3] * np.asarray(c[4]["x"]) for c in same) / wsum,
                        sum(c[3] * c[4]["e_pump"] for c in same) / wsum, wsum))
        out += [(c[4]["strategy"], np.asarray(c[4]["x"]), c[4]["e_pump"], c[3]) for c in corners]
        return out


_cache = {}


def read(path=None):
    """(key, Table) from a table file, or None when there is none or it cannot be read."""
    path = Path(path or os.environ.get("RICOCHET_TAKEOFF_TABLE") or DEFAULT_PATH)
    try:
        st = path.stat()
    except OSError:
        return None
    ck = (str(path), st.st_mtime_ns, st.st_size)
    if ck not in _cache:
        try:
            doc = json.loads(path.read_text())
            plans = {(int(n["i"]), int(n["j"])): list(n["plans"]) for n in doc["nodes"]}
            if any(len(v) != len(LEVELS) + 1 for v in plans.values()):
                raise ValueError("levels")
            _cache[ck] = (doc["key"], Table(plans, float(doc["e_top"])))
        except (OSError, ValueError, KeyError, TypeError):
            _cache[ck] = None
    return _cache[ck]


def load_for(robot, margins, k, b, degree, n_takeoff, n_flight, path=None):
    """The generated table if it was solved for exactly this robot, margins and planner; else None."""
    got = read(path)
    if got is None or got[0] != key(robot, margins, k, b, degree, n_takeoff, n_flight):
        return None
    return got[1]


def _x_of(plan, robot):
    return [plan.A, plan.theta10] + list(plan.coeffs) + \
        [plan.theta2f, plan.tf, max(plan.peak_torque_takeoff, plan.peak_torque_flight) / robot.tau_max]


def _entry(plan, robot, source):
    return {"strategy": plan.strategy, "turns": plan.body_turns, "x": [float(v) for v in _x_of(plan, robot)],
            "e_pump": plan.e_pump, "peak_torque": max(plan.peak_torque_takeoff, plan.peak_torque_flight),
            "objective": plan.objective, "from": source}


class Fixed:
    """Given start points (name, x), the same for every course: the generator's passes, and tests."""

    def __init__(self, starts):
        self.list = [(n, np.asarray(x, float)) for n, x in starts]

    def __bool__(self):
        return True

    def starts(self, d, h, e_start=None):
        return list(self.list)


def _warm(d, h, robot, starts, e_pump=None, fallback=False):
    """plan_takeoff from the given starts (then the full search only with fallback): a robust plan or None."""
    from ricochet.plan.takeoff import InfeasibleCourse, plan_takeoff
    try:
        p = plan_takeoff(d, h, robot=robot, table=Fixed(starts), fallback=fallback, e_pump=e_pump,
                         screen=False)
    except InfeasibleCourse:
        return None
    return p if p.robust else None


def _search(args):
    """First pass, one node: the full multi-start search (no e_start)."""
    from ricochet.plan.takeoff import InfeasibleCourse, plan_takeoff
    i, j = args
    robot = load()
    try:
        p = plan_takeoff(GRID_D[i], GRID_H[j], robot=robot, table=False, screen=False)
    except InfeasibleCourse:
        return None
    return _entry(p, robot, "search") if p.robust else None


def _improve(args):
    """Second pass, one node: its own solution and each neighbour's as a warm start; the lowest objective wins."""
    i, j, own, neighbours = args
    robot = load()
    best = own
    for src, e in neighbours:
        if e is None:
            continue
        p = _warm(GRID_D[i], GRID_H[j], robot, [(e["strategy"], e["x"])])
        if p is not None and (best is None or p.objective < best["objective"] - 1e-12):
            best = _entry(p, robot, src)
    return best


def _levels(args):
    """Third pass, one node: the least-torque plan at each fixed pump energy of LEVELS, highest first, each from
    the plan of the energy above it (or the no-e_start plan), else by the full search at that energy."""
    i, j, base, e_top = args
    robot = load()
    out, prev = [], base
    for frac in LEVELS[1:]:
        tries = [(e["strategy"], e["x"]) for e in (prev, base) if e is not None]
        tries = [t for n_, t in enumerate(tries) if all(t[1] is not u[1] for u in tries[:n_])]
        p = _warm(GRID_D[i], GRID_H[j], robot, tries, e_pump=frac * e_top, fallback=True)
        e = _entry(p, robot, "fixed e_pump") if p is not None else None
        out.append(e)
        prev = e or prev
    return out


def _banded(args):
    """Fourth pass, one node: the least-torque plan (no e_start) whose catch keeps the catch band, from the node's
    own plans, else by the multi-start search with the band's rows; None when there is none."""
    from ricochet.plan import catch
    from ricochet.plan.takeoff import InfeasibleCourse, plan_takeoff
    i, j, plans = args
    robot = load()
    starts = [(e["strategy"], e["x"]) for e in plans if e is not None]
    try:
        p = plan_takeoff(GRID_D[i], GRID_H[j], robot=robot, table=Fixed(starts), fallback=True,
                         catch_band=catch.band_before(robot), screen=False)
    except InfeasibleCourse:
        return None
    return _entry(p, robot, "catch band") if p.robust and p.catch_band is not None else None


def build(path, jobs=1, log=print):
    """Solve the grid and write the table to path (the make rule's command). The result does not depend on jobs:
    every node of a pass is solved from the previous pass's results only."""
    from ricochet.plan.takeoff import Margins, _Problem
    robot = load()
    t0 = time.perf_counter()
    nodes = [(i, j) for i in range(len(GRID_D)) for j in range(len(GRID_H))]

    def run(fn, tasks):
        if jobs > 1:
            from multiprocessing import get_context
            with get_context("spawn").Pool(jobs) as pool:
                return list(pool.map(fn, tasks, chunksize=1))
        return [fn(t) for t in tasks]

    first = dict(zip(nodes, run(_search, nodes)))
    log(f"search pass: {sum(e is not None for e in first.values())}/{len(nodes)} nodes robust "
        f"({time.perf_counter() - t0:.0f} s)")
    tasks = [(i, j, first[(i, j)], [(f"from ({GRID_D[i + di]}, {GRID_H[j + dj]})", first[(i + di, j + dj)])
                                    for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1)) if (i + di, j + dj) in first])
             for i, j in nodes]
    second = dict(zip(nodes, run(_improve, tasks)))
    moved = sum(1 for n in nodes if second[n] is not None and second[n]["from"] != "search")
    log(f"neighbour pass: {moved} nodes took a neighbour's optimum ({time.perf_counter() - t0:.0f} s)")
    e_top = _Problem(robot, GRID_D[0], GRID_H[0], 0.5, 0.0, 8, Margins()).e_top
    third = dict(zip(nodes, run(_levels, [(i, j, second[(i, j)], e_top) for i, j in nodes])))
    solved = sum(e is not None for n in nodes for e in third[n])
    log(f"level pass: {solved}/{len(nodes) * (len(LEVELS) - 1)} node levels ({time.perf_counter() - t0:.0f} s)")
    fourth = dict(zip(nodes, run(_banded, [(i, j, [second[(i, j)]] + third[(i, j)]) for i, j in nodes])))
    log(f"band pass: {sum(e is not None for e in fourth.values())}/{len(nodes)} nodes keep the catch band "
        f"({time.perf_counter() - t0:.0f} s)")
    doc = {"_doc": "Generated by `python -m ricochet.plan.warmstart` (make takeoff-table): robust take-off plans "
                   "solved on the grid at each start level, the warm starts of ricochet.plan.takeoff.plan_takeoff. "
                   "Do not edit: valid only for its key (robot, margins, planner sources); x = (A, theta10, "
                   "c_2..c_8, theta2f, tf, z); levels: e_start / e_top (null: no e_start), then the plan "
                   "that keeps the catch band.",
           "key": key(robot, Margins(), 0.5, 0.0, 8, 64, 64), "grid_d": list(GRID_D), "grid_h": list(GRID_H),
           "levels": list(LEVELS), "e_top": e_top,
           "nodes": [{"i": i, "j": j, "d": GRID_D[i], "h": GRID_H[j],
                      "plans": [second[(i, j)]] + third[(i, j)] + [fourth[(i, j)]]}
                     for i, j in nodes]}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=0) + "\n")
    tmp.replace(path)
    log(f"wrote {path} ({time.perf_counter() - t0:.0f} s)")


def main(argv=None):
    ap = argparse.ArgumentParser(description="generate the take-off planner's warm-start table")
    ap.add_argument("--out", default=str(DEFAULT_PATH))
    ap.add_argument("--jobs", type=int, default=1, help="processes (the result does not depend on it)")
    a = ap.parse_args(argv)
    build(a.out, jobs=max(1, a.jobs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
