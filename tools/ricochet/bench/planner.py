"""Planner benchmark (`make bench-planner`): median wall time per plan for each mode over random courses, the
default/paper ratio from the same run, and the vectorised 100 x 100 (d, h) grid. Writes a markdown section.

Wall time is the target's measure; the CPU time of the process (time.process_time) and the load average are
reported next to it because on a shared machine the wall time grows with the other jobs' load while the CPU
time hardly moves."""
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ricochet.plan import ncp
from ricochet.params import load

CMD = "make bench-planner  (= .venv/bin/python -m ricochet.bench.planner build/bench/planner.md)"


def time_mode(robot, mode, courses):
    try:
        ncp.plan(2.5, 0.0, mode=mode, robot=robot)   # warm caches and imports
    except ncp.Infeasible:
        pass
    times, cpu, ok = [], [], 0
    for d, h in courses:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            ncp.plan(float(d), float(h), mode=mode, robot=robot)
            ok += 1
        except ncp.Infeasible:
            pass
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(times), ok, statistics.median(cpu)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path("build/bench/planner.md")
    n = int(argv[1]) if len(argv) > 1 else 240
    robot = load()
    load0 = os.getloadavg()[0]
    rng = np.random.default_rng(2024)
    courses = np.stack([rng.uniform(2.5, 8.0, n), rng.uniform(-0.5, 0.5, n)], -1)
    res = {m: time_mode(robot, m, courses) for m in ("default", "paper", "fold")}
    ds, hs = np.linspace(2.5, 8.0, 100), np.linspace(-0.5, 0.5, 100)
    t0, c0 = time.perf_counter(), time.process_time()
    grid = ncp.plan_grid(ds, hs, robot=robot)
    t_grid, c_grid = time.perf_counter() - t0, time.process_time() - c0
    load1 = os.getloadavg()[0]
    feas = sum(isinstance(p, ncp.Plan) for p in grid.ravel())
    worst_e = max(abs(p.e) for p in grid.ravel() if isinstance(p, ncp.Plan))
    lines = [
        "## Planner (NCP)",
        "",
        f"Command: `{CMD}`. {n} random courses, d uniform in [2.5, 8] m, h uniform in [-0.5, 0.5] m (seed 2024), "
        "beta0 = pi/4, k = 0.5, b = 0, TABLE I robot; wall time of one `ricochet.plan.ncp.plan` call each (infeasible "
        "courses included: they end in `Infeasible`). Load average (1 min) at the start and the end of the run: "
        f"{load0:.2f}, {load1:.2f} on {os.cpu_count()} CPUs.",
        "",
        "| mode | median wall time per plan | median CPU time per plan | plans found |",
        "|---|---|---|---|",
    ]
    for m, (t, ok, c) in res.items():
        lines.append(f"| {m} | {t * 1e3:.2f} ms | {c * 1e3:.2f} ms | {ok} / {n} |")
    lines += [
        "",
        f"Ratio default / paper (medians, same run): {res['default'][0] / res['paper'][0]:.3f} "
        f"(default is {res['paper'][0] / res['default'][0]:.1f}x faster). Target: default <= 1 ms per plan.",
        "",
        f"Vectorised grid `ricochet.plan.ncp.plan_grid` over 100 x 100 (d, h) in [2.5, 8] x [-0.5, 0.5]: "
        f"{t_grid:.2f} s wall ({c_grid:.2f} s CPU) for 10,000 plans ({t_grid * 0.1:.3f} ms per plan), {feas} feasible, "
        f"max |e| = {worst_e:.1e} rad. Target: <= 10 s.",
        "",
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
