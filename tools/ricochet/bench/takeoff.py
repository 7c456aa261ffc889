"""`make bench` section for the take-off planner: plans every course of the acceptance grid, flies each in the
reduced model, and writes a markdown table (per gap: strategy, peak torque, pump energy, release state, flight,
planning time, misses) to the file given, plus the same rows as JSON next to it; then the planning time over
random courses of the range, each planned without and with a start level e_start (the energy the previous
random course's catch leaves, ricochet.plan.catch), wall and CPU time (time.process_time) per call."""
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ricochet.plan import catch, leapsim
from ricochet.params import load
from ricochet.plan.takeoff import InfeasibleCourse, plan_takeoff

GRID = [(d, h) for d in (2.5, 3, 4, 5, 6, 7, 8) for h in (-0.5, 0.0, 0.5)]
N_RANDOM, SEED = 40, 13   # the timing courses: d ~ U[2.5, 8] m, h ~ U[-0.5, 0.5] m
CMD = "make bench-takeoff  (.venv/bin/python -m ricochet.bench.takeoff build/bench/takeoff.md)"


def row(robot, d, h):
    t0 = time.perf_counter()
    try:
        p = plan_takeoff(d, h, robot=robot)
    except InfeasibleCourse as e:
        return {"d": d, "h": h, "error": str(e), "plan_time_s": time.perf_counter() - t0}
    return figures(robot, p)


def figures(robot, p):
    d, h = p.d, p.h
    f = p.fields()
    tick = leapsim.simulate(robot, f, release="tick")
    corr = leapsim.simulate(robot, dict(f, e_pump=f["e_pump"] - 0.15), release="tick", correct=True)
    return {"d": d, "h": h, "strategy": p.strategy, "turns": p.body_turns,
            "tau_takeoff": p.peak_torque_takeoff, "tau_flight": p.peak_torque_flight, "max_rate": p.max_rate,
            "max_theta2_deg": math.degrees(p.max_abs_theta2), "e_pump": p.e_pump,
            "release": [p.theta10, p.theta20, p.dtheta10, p.dtheta20], "v0": p.v0, "beta0_deg": math.degrees(p.beta0),
            "tf": p.tf, "takeoff_time_s": p.takeoff_time_s, "catch_speed": p.catch_speed,
            "catch_energy": p.catch_energy, "robust": p.robust,
            "plan_time_s": p.plan_time_s, "search": p.search, "miss_mm": p.verify["miss_m"] * 1e3,
            "miss_tick_open_mm": tick["miss_m"] * 1e3,
            "miss_tick_corrected_mm": corr["miss_m"] * 1e3, "corrected_within_limits": corr.get("within_limits")}


def timed(robot, d, h, e_start):
    """One plan_takeoff call: (plan or None, wall s, CPU s)."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        p = plan_takeoff(d, h, robot=robot, e_start=e_start)
    except InfeasibleCourse:
        p = None
    return p, time.perf_counter() - t0, time.process_time() - c0


def courses_and_levels(robot, n=N_RANDOM, seed=SEED):
    """Random courses of the range, each planned without e_start, and the swing level each one's pump starts
    from in a chain of them: what the previous course's catch leaves by the firmware's landing rule
    (catch.pump_start_level; the first course starts from the last one's)."""
    rng = np.random.default_rng(seed)
    courses = [(float(d), float(h)) for d, h in zip(rng.uniform(2.5, 8.0, n), rng.uniform(-0.5, 0.5, n))]
    plain = [timed(robot, d, h, None) for d, h in courses]
    left = [catch.pump_start_level(robot, catch.after_plan(robot, p)) if p else 0.0 for p, _, _ in plain]
    return courses, plain, left[-1:] + left[:-1]


def timing(robot, courses, plain, es):
    """Planning time per call without and with e_start (the chain's levels es)."""
    n = len(courses)
    started = [timed(robot, d, h, e) for (d, h), e in zip(courses, es)]
    out = {}
    for name, runs in (("without e_start", plain), ("with e_start", started)):
        ok = [p for p, _, _ in runs if p is not None]
        out[name] = {"n": n, "planned": len(ok), "robust": sum(p.robust for p in ok),
                     "from_table": sum(p.search == "table" for p in ok),
                     "wall_median_s": statistics.median(w for _, w, _ in runs), "wall_max_s": max(w for _, w, _ in runs),
                     "cpu_median_s": statistics.median(c for _, _, c in runs), "cpu_max_s": max(c for _, _, c in runs),
                     "peak_torque_median": statistics.median(max(p.peak_torque_takeoff, p.peak_torque_flight)
                                                             for p in ok),
                     "pump_median_J": statistics.median(abs(p.e_pump - e) for p, e in zip((r[0] for r in runs), es)
                                                        if p is not None)}
    return out


def on_the_way(robot, n=N_RANDOM, seed=SEED):
    """A chain of n short leaps (d ~ U[2.5, 4] m, h ~ U[-0.5, 0.5] m), each planned by the traverse's own planning
    step (cli/traverse.py: _start_after the previous plan's catch, then _plan_one: on the way when that catch is
    below e_wrap and moving forwards, else or when none is found from the swing level it leaves); wall time per
    leap, and of the leaps planned on the way."""
    from ricochet.cli.traverse import _plan_one, _start_after
    rng = np.random.default_rng(seed + 1)
    gaps = [(float(d), float(h)) for d, h in zip(rng.uniform(2.5, 4.0, n), rng.uniform(-0.5, 0.5, n))]
    prev = plan_takeoff(*gaps[0], robot=robot, e_start=0.0).to_json()
    leap_s, rico_s, tried = [], [], 0
    for i, (d, h) in enumerate(gaps[1:], 1):
        e_start, start = _start_after(robot, prev)
        _, plan, _, reason, dt = _plan_one((i, d, h, e_start) + ((start,) if start is not None else ()))
        if plan is None:
            raise InfeasibleCourse(reason)
        tried += start is not None
        leap_s.append(dt)
        if plan.get("start"):
            rico_s.append(dt)
        prev = plan
    return {"n": len(gaps) - 1, "tried": tried, "planned": len(rico_s),
            "leap_median_s": statistics.median(leap_s), "leap_max_s": max(leap_s),
            "rico_median_s": statistics.median(rico_s) if rico_s else float("nan"),
            "rico_max_s": max(rico_s, default=float("nan"))}


N_CHAIN, CHAIN_LEAPS = 12, 6   # random courses of the chain benchmark: leaps each, d ~ U[2.5, 8] m, h ~ U[-0.5, 0.5] m
SHIPPED = ("default", "long", "short", "stairs")   # and the courses sil/courses ships


def course_chains(robot, n=N_CHAIN, seed=SEED):
    """Whole courses planned the way the traverse plans them (ricochet.cli.traverse._chained: each leap from the
    swing the previous catch leaves, on the way where it can), with the catch band (the traverse's default) and
    without it (--no-catch-band): per leap wall and CPU time, leaps planned on the way, catches that keep the band,
    catches above e_wrap (a landing before the next leap). The shipped courses and n random ones."""
    from ricochet.cli.traverse import _chained
    from ricochet.sim.sil import load_course
    rng = np.random.default_rng(seed + 2)
    courses = [[(float(d), float(h)) for d, h in zip(rng.uniform(2.5, 8.0, CHAIN_LEAPS),
                                                       rng.uniform(-0.5, 0.5, CHAIN_LEAPS))] for _ in range(n)]
    root = Path(__file__).resolve().parents[3] / "sil" / "courses"
    courses = [load_course(root / f"{c}.json").gaps() for c in SHIPPED] + courses
    e_wrap = catch.wrap_energy(robot)
    out = {}
    for band in (True, False):
        wall, cpu, way, kept, above, n_next, failed = [], [], 0, 0, 0, 0, 0
        for gaps in courses:
            c0 = time.process_time()
            for i, plan, _, _, dt in _chained(gaps, catch_band=band):
                c1 = time.process_time()
                if plan is None:
                    failed += 1
                    break
                wall.append(dt)
                cpu.append(c1 - c0)
                c0 = c1
                way += bool(plan.get("start"))
                kept += bool(plan.get("catch_band"))
                if i + 1 < len(gaps):
                    n_next += 1
                    above += catch.after_plan(robot, plan).energy >= e_wrap
        q = sorted(wall)
        out["band" if band else "no band"] = {
            "courses": len(courses), "leaps": len(wall), "failed": failed, "on_the_way": way, "kept": kept,
            "with_next": n_next, "above_wrap": above, "wall_median_s": statistics.median(wall),
            "wall_p90_s": q[int(0.9 * (len(q) - 1))], "wall_max_s": q[-1], "wall_mean_s": statistics.mean(wall),
            "cpu_median_s": statistics.median(cpu)}
    return out


WEIGHTS = (0.2, 0.5, 1.0, 2.0)


def weights(robot, courses, plain, es, n=16):
    """The start weight's trade: per weight, over the first n courses from their chain levels, the peak torque
    against the plan without e_start, |e_pump - e_start|, robust plans and CPU time."""
    out = []
    for w in WEIGHTS:
        rows = []
        for (d, h), e, (p0, _, _) in list(zip(courses, es, plain))[:n]:
            c0 = time.process_time()
            try:
                p = plan_takeoff(d, h, robot=robot, e_start=e, start_weight=w)
            except InfeasibleCourse:
                continue
            c = time.process_time() - c0
            pk = lambda q: max(q.peak_torque_takeoff, q.peak_torque_flight)
            rows.append((pk(p) - pk(p0), abs(p.e_pump - e), abs(p0.e_pump - e), p.robust, c))
        out.append({"weight": w, "n": len(rows), "robust": sum(r[3] for r in rows),
                    "rise_median": statistics.median(r[0] for r in rows), "rise_max": max(r[0] for r in rows),
                    "pump_median": statistics.median(r[1] for r in rows), "pump_mean": statistics.mean(r[1] for r in rows),
                    "pump_none_median": statistics.median(r[2] for r in rows),
                    "cpu_median": statistics.median(r[4] for r in rows)})
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0])
    robot = load()
    rows = [row(robot, d, h) for d, h in GRID]
    ok = [r for r in rows if "error" not in r]
    courses, plain, es = courses_and_levels(robot)
    tm = timing(robot, courses, plain, es)
    wt = weights(robot, courses, plain, es)
    ow = on_the_way(robot)
    ch = course_chains(robot)
    lines = [
        "## Take-off planner: reachable leaps across the range",
        "",
        f"Command: `{CMD}`. Each course planned by `ricochet.plan.takeoff.plan_takeoff` (defaults), then flown in the",
        "reduced model (`ricochet.plan.leapsim.simulate`) from its float32 tables: 'miss' releases exactly at theta10;",
        "'tick' releases at the first 1 kHz tick past it with no in-flight correction; 'corr' also pumps 0.15 J",
        "short and re-plans the flight from the reached release (what the firmware must do).",
        "",
        f"Planned {len(ok)}/{len(rows)}; planning time median {statistics.median(r['plan_time_s'] for r in rows):.2f} s, "
        f"max {max(r['plan_time_s'] for r in rows):.2f} s (one core, shared machine).",
        "",
        f"Planning time per `plan_takeoff` call over {N_RANDOM} random courses (`numpy.random.default_rng({SEED})`, "
        "d ~ U[2.5, 8] m, h ~ U[-0.5, 0.5] m), without e_start and with e_start = the level the previous course's "
        "catch leaves for the next pump (`catch.pump_start_level` of `catch.after_plan`: the impact's energy, or "
        "0.9 e_wrap when the landing law has to take it down); 'pump' is |e_pump - that level| in both rows (the "
        "pumping or damping the plan asks for):",
        "",
        "| e_start | planned | robust | from the table | wall median / max s | CPU median / max s | peak tau median N m |"
        " pump median J |",
        "|---|---|---|---|---|---|---|---|",
    ] + [f"| {k} | {v['planned']}/{v['n']} | {v['robust']} | {v['from_table']} | {v['wall_median_s']:.3f} / "
         f"{v['wall_max_s']:.2f} | {v['cpu_median_s']:.3f} / {v['cpu_max_s']:.2f} | {v['peak_torque_median']:.1f} |"
         f" {v['pump_median_J']:.1f} |" for k, v in tm.items()] + [
        "",
        f"Planning a chain of {ow['n'] + 1} short leaps (`numpy.random.default_rng({SEED + 1})`, d ~ U[2.5, 4] m, "
        "h ~ U[-0.5, 0.5] m) by the traverse's own step after each catch (`ricochet.cli.traverse._plan_one`): on the "
        "way (`ricochet.plan.ricochet.plan_ricochet`, seeded from the warm-start table, then the take-off planner's "
        "seeds; its fallback from a back extreme is on its own table) when the catch is below e_wrap and moving "
        "forwards, else, or when none is found, from the swing level it leaves (`plan_takeoff`(e_start)): "
        f"{ow['tried']} of {ow['n']} leaps tried on the way, {ow['planned']} planned so; wall time per leap median "
        f"{ow['leap_median_s']:.3f} s, max {ow['leap_max_s']:.2f} s; the leaps planned on the way alone median "
        f"{ow['rico_median_s']:.3f} s, max {ow['rico_max_s']:.2f} s.",
        "",
        f"Whole courses planned as the traverse plans them (`ricochet.cli.traverse._chained`: each leap from the "
        f"swing the previous catch leaves, on the way where it can; the sil/courses {', '.join(SHIPPED)} and "
        f"{N_CHAIN} random courses of {CHAIN_LEAPS} leaps, `numpy.random.default_rng({SEED + 2})`, d ~ U[2.5, 8] m, "
        "h ~ U[-0.5, 0.5] m), with the catch band (the traverse's default, docs/control.md 'The catch band') and "
        "without it (`--no-catch-band`). Issue 13's target: at most 0.2 s median per leap.",
        "",
        "| catch band | leaps (courses) | not planned | on the way | catch kept in the band | catch above e_wrap |"
        " wall median / p90 / max s per leap | wall mean s | CPU median s |",
        "|---|---|---|---|---|---|---|---|---|",
    ] + [f"| {k} | {v['leaps']} ({v['courses']}) | {v['failed']} | {v['on_the_way']} | {v['kept']}/{v['with_next']} | "
         f"{v['above_wrap']}/{v['with_next']} | {v['wall_median_s']:.3f} / {v['wall_p90_s']:.2f} / "
         f"{v['wall_max_s']:.2f} | {v['wall_mean_s']:.3f} | {v['cpu_median_s']:.3f} |" for k, v in ch.items()] + [
        "",
        "The start weight (`plan_takeoff(start_weight=...)`, default 0.5) over the first 16 random courses of the "
        "planning-time table above: peak "
        "torque against the plan without e_start (rise), |e_pump - e_start| with it (pump) and without it:",
        "",
        "| weight | robust | peak tau rise median / max N m | pump median / mean J | without e_start median J |"
        " CPU median s |",
        "|---|---|---|---|---|---|",
    ] + [f"| {r['weight']} | {r['robust']}/{r['n']} | {r['rise_median']:.2f} / {r['rise_max']:.2f} | "
         f"{r['pump_median']:.2f} / {r['pump_mean']:.2f} | {r['pump_none_median']:.2f} | {r['cpu_median']:.3f} |"
         for r in wt] + [
        "",
        "Per gap of the grid:",
        "",
        "| d m | h m | strategy | turns | peak tau take-off / flight N m | max rate rad/s | e_pump J |"
        " release theta1, theta2, rates | v0 m/s, beta0 deg | tf s | catch m/s, J on B | plan s | miss mm | tick mm |"
        " corr mm |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['d']} | {r['h']} | infeasible: {r['error']} |" + " |" * 12)
            continue
        rel = ", ".join(f"{v:.2f}" for v in r["release"])
        lines.append(
            f"| {r['d']} | {r['h']} | {r['strategy']} | {r['turns']} | {r['tau_takeoff']:.1f} / {r['tau_flight']:.1f} |"
            f" {r['max_rate']:.1f} | {r['e_pump']:.1f} | {rel} | {r['v0']:.2f}, {r['beta0_deg']:.0f} | {r['tf']:.2f} |"
            f" {r['catch_speed']:.1f}, {r['catch_energy']:.0f} | {r['plan_time_s']:.2f} | {r['miss_mm']:.3f} | {r['miss_tick_open_mm']:.1f} |"
            f" {r['miss_tick_corrected_mm']:.4f}{'' if r['corrected_within_limits'] else ' (limits!)'}"
            f"{'' if r['robust'] else ' (not robust)'} |")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps({"grid": rows, "timing": tm, "weights": wt, "on_the_way": ow,
                                                     "course_chains": ch}, indent=1))
    print(f"wrote {out}")
    return 0 if len(ok) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
