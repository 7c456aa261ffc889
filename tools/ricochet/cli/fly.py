"""`ricochet fly --d D --h H [--json]`: plan one leap (ricochet.plan.takeoff), write its plan container, fly it in the
SIL from hanging at rest on bar A to a settled swing on bar B, and print the summary. Exit status 0 when bar B is
caught and the swing after it is stable, 1 on a miss, 2 when the leap cannot be planned (nothing is flown)."""
import json
import sys
import tempfile
from pathlib import Path

from ricochet.sim import sil
from ricochet.params import ParamError, load
from ricochet.plan.takeoff import InfeasibleCourse, encode_container, plan_takeoff

PLAN_KEYS = ("strategy", "e_pump", "theta10", "theta20", "dtheta10", "dtheta20", "theta1f", "theta2f", "tf", "v0",
             "beta0", "H0", "peak_torque", "catch_speed", "body_turns", "takeoff_time_s", "plan_time_s")


def add_arguments(p):
    p.add_argument("--d", type=float, required=True, help="horizontal distance to bar B, m")
    p.add_argument("--h", type=float, required=True, help="height of bar B above bar A, m")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--log", metavar="CSV", help="write the SIL's per-tick log here")
    p.add_argument("--summary", metavar="JSON", help="write the SIL's summary here")
    p.add_argument("--plan-out", metavar="PLAN.bin", help="keep the plan container here")
    sil.add_plant_arguments(p)
    p.add_argument("--settle", type=float, default=3.0, help="swing on bar B watched after the catch, s (default 3)")
    p.add_argument("--duration", type=float, default=120.0, help="simulated time limit, s (default 120)")


def fly(d, h, log=None, summary=None, plan_out=None, **sil_opts):
    """Plans and flies one leap: returns (plan, SilRun). Raises InfeasibleCourse before anything flies."""
    plan = plan_takeoff(d, h, robot=load())
    blob = encode_container(plan.fields(), plan_id=1)
    with tempfile.TemporaryDirectory(prefix="ricochet-fly-") as tmp:
        path = Path(plan_out) if plan_out else Path(tmp) / "plan.bin"
        path.write_bytes(blob)
        r = sil.run(plans=[path], log=log, summary=summary, **sil_opts)
    return plan, r


def _planned(plan):
    pj = plan.to_json()
    return {k: pj[k] for k in PLAN_KEYS if k in pj}


def run(args):
    opts = {k: getattr(args, k) for k in sil.PLANT_OPTIONS + ("settle", "duration")}
    try:
        plan, r = fly(args.d, args.h, log=args.log, summary=args.summary, plan_out=args.plan_out, **opts)
    except (InfeasibleCourse, ParamError) as e:
        print(f"ricochet fly: leap d = {args.d:g} m, h = {args.h:g} m rejected before take-off: {e}", file=sys.stderr)
        return 2
    except sil.SilError as e:
        print(f"ricochet fly: {e}", file=sys.stderr)
        return 2
    s = r.summary
    if s is None:
        print(f"ricochet fly: the SIL wrote no summary (exit {r.returncode}): {r.stderr.strip()}", file=sys.stderr)
        return 2
    s["plan"] = _planned(plan)
    leap = s["leaps"][0] if s["leaps"] else None
    ok = bool(leap and leap["caught"] and leap["stable"])
    if args.json:
        print(json.dumps(s))
        return 0 if ok else 1
    if s.get("rejected"):
        print(f"plan rejected by the firmware: {s['rejected']}")
        return 2
    p = s["plan"]
    print(f"leap d = {args.d:g} m, h = {args.h:g} m ({p['strategy']} take-off, {p['body_turns']} body turn(s)):")
    if leap is None:
        print(f"  no leap started ({s['stop_reason']}); phase {s['phase_at_end']}")
        return 1
    verdict = "CAUGHT" if leap["caught"] else "MISSED" if leap["t_release"] is not None else "NO TAKE-OFF"
    print(f"  {verdict}: {leap['outcome']}; phase at end {leap['phase_at_end']} ({leap['fault_at_end']})")
    if leap["miss_mm"] is not None:
        print(f"  miss {leap['miss_mm']:.2f} mm (tolerance {s['catch_tol_m'] * 1e3:.0f} mm)"
              + (f", catch speed {leap['catch_speed']:.2f} m/s" if leap["caught"] else ""))
    if leap["pump_time_s"] is not None:
        print(f"  pumped {leap['pump_time_s']:.2f} s from rest to release"
              + (f", flight {leap['flight_time_s']:.3f} s (planned {p['tf']:.3f} s)" if leap["caught"] else ""))
    re_ = leap["release_err"]
    if all(v is not None for v in re_):
        print("  release error (measured - planned): theta1 %+.4f, theta2 %+.4f rad, rates %+.3f, %+.3f rad/s"
              % tuple(re_))
    if leap["correction"] is not None:
        print(f"  in-flight correction {leap['correction']:+.4f} rad of theta2 at the catch")
    print(f"  peak torque {leap['peak_torque']:.1f} N m (planned {p['peak_torque']:.1f}), "
          f"peak shoulder rate {leap['peak_rate']:.1f} rad/s")
    if leap["caught"]:
        print(f"  swing on bar B for {leap['settle_s']:.1f} s: {'stable' if leap['stable'] else 'NOT stable'} "
              f"(peak energy {leap['energy_after_catch']:.2f} J in the first second, {leap['energy_end_settle']:.2f} J in the last)")
    print(f"  {s['sim_time_s']:.1f} s simulated at {s['realtime_factor']:.0f}x real time"
          if s.get("realtime_factor") else "")
    return 0 if ok else 1
