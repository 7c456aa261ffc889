"""`make bench` section for the take-off planner: plans every course of the acceptance grid, flies each in the
reduced model, and writes a markdown table (per gap: strategy, peak torque, pump energy, release state, flight,
planning time, misses) to the file given, plus the same rows as JSON next to it."""
import json
import math
import statistics
import sys
import time
from pathlib import Path

from ricochet.plan import leapsim
from ricochet.params import load
from ricochet.plan.takeoff import InfeasibleCourse, plan_takeoff

GRID = [(d, h) for d in (2.5, 3, 4, 5, 6, 7, 8) for h in (-0.5, 0.0, 0.5)]
CMD = "make bench-takeoff  (.venv/bin/python -m ricochet.bench.takeoff build/bench/takeoff.md)"


def row(robot, d, h):
    t0 = time.perf_counter()
    try:
        p = plan_takeoff(d, h, robot=robot)
    except InfeasibleCourse as e:
        return {"d": d, "h": h, "error": str(e), "plan_time_s": time.perf_counter() - t0}
    f = p.fields()
    tick = leapsim.simulate(robot, f, release="tick")
    corr = leapsim.simulate(robot, dict(f, e_pump=f["e_pump"] - 0.15), release="tick", correct=True)
    return {"d": d, "h": h, "strategy": p.strategy, "turns": p.body_turns,
            "tau_takeoff": p.peak_torque_takeoff, "tau_flight": p.peak_torque_flight, "max_rate": p.max_rate,
            "max_theta2_deg": math.degrees(p.max_abs_theta2), "e_pump": p.e_pump,
            "release": [p.theta10, p.theta20, p.dtheta10, p.dtheta20], "v0": p.v0, "beta0_deg": math.degrees(p.beta0),
            "tf": p.tf, "takeoff_time_s": p.takeoff_time_s, "catch_speed": p.catch_speed,
            "catch_energy": p.catch_energy, "robust": p.robust,
            "plan_time_s": p.plan_time_s, "miss_mm": p.verify["miss_m"] * 1e3,
            "miss_tick_open_mm": tick["miss_m"] * 1e3,
            "miss_tick_corrected_mm": corr["miss_m"] * 1e3, "corrected_within_limits": corr.get("within_limits")}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0])
    robot = load()
    rows = [row(robot, d, h) for d, h in GRID]
    ok = [r for r in rows if "error" not in r]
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
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    print(f"wrote {out}")
    return 0 if len(ok) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
