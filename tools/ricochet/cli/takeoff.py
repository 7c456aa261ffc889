"""`ricochet takeoff`: plan a leap the firmware can reach (ricochet.plan.takeoff) and write its plan container."""
import json
import math
import sys

from ricochet.params import load, ParamError
from ricochet.plan.takeoff import InfeasibleCourse, encode_container, plan_takeoff


def add_arguments(p):
    p.add_argument("--d", type=float, required=True, help="horizontal distance to bar B, m")
    p.add_argument("--h", type=float, required=True, help="height of bar B above bar A, m")
    p.add_argument("--k", type=float, default=0.5, help="pump swing constraint theta2 = k theta1 + b (default 0.5)")
    p.add_argument("--b", type=float, default=0.0, help="its offset, rad (default 0)")
    p.add_argument("--out", metavar="PLAN.bin", help="write the plan container here")
    p.add_argument("--plan-id", type=int, default=1, help="plan_id in the container (1..2^32-1)")
    p.add_argument("--e-start", type=float, metavar="J", help="the swing energy the pump starts from (e.g. what "
                   "the previous catch leaves): the plan prefers e_pump near it (docs/takeoff.md)")
    p.add_argument("--after", metavar="PLAN.bin", help="a take-off on the way: plan this leap to start from the state "
                   "the catch of that plan leaves (ricochet.plan.ricochet; docs/control.md)")
    p.add_argument("--json", action="store_true", help="print the plan as one JSON object")


def run(args):
    try:
        robot = load()
        if args.after:
            from ricochet.can import container
            from ricochet.plan import catch
            from ricochet.plan.ricochet import plan_ricochet
            with open(args.after, "rb") as f:
                before = container.decode(f.read())
            cs = catch.after_plan(robot, before)
            seed = plan_takeoff(args.d, args.h, robot=robot, k=args.k, b=args.b,
                                e_start=catch.pump_start_level(robot, cs))
            plan = plan_ricochet(args.d, args.h, cs.state(), robot=robot, k=args.k, b=args.b, seed=seed)
        else:
            plan = plan_takeoff(args.d, args.h, robot=robot, k=args.k, b=args.b, e_start=args.e_start)
        blob = encode_container(plan.fields(), plan_id=args.plan_id) if args.out else None
    except (InfeasibleCourse, ParamError, ValueError, OSError) as e:
        print(f"ricochet takeoff: {e}", file=sys.stderr)
        return 2
    if args.out:
        with open(args.out, "wb") as f:
            f.write(blob)
    if args.json:
        print(json.dumps(plan.to_json()))
    else:
        p = plan
        print(f"leap d = {p.d:g} m, h = {p.h:g} m: {p.strategy} take-off, {p.body_turns} body turn(s) in flight"
              + ("" if p.robust else "; WARNING: the in-flight correction margins could not be kept"))
        if p.start is not None:
            print(f"  on the way from the catch's theta1 = {p.start[0]:.3f} rad at {p.start[2]:.2f} rad/s, take-off "
                  f"{p.takeoff_time_s:.2f} s; fallback pump to {p.e_pump:.2f} J")
        else:
            print(f"  pump to {p.e_pump:.2f} J (back extreme theta1 = {-p.A:.3f} rad), take-off "
                  f"{p.takeoff_time_s:.2f} s" + (f"; from a {p.e_start:.2f} J swing" if p.e_start is not None else ""))
        print(f"  release theta1 = {p.theta10:.4f}, theta2 = {p.theta20:.4f} rad, rates {p.dtheta10:.3f}, "
              f"{p.dtheta20:.3f} rad/s; v0 = {p.v0:.3f} m/s at {math.degrees(p.beta0):.1f} deg, H0 = {p.H0:.3f}")
        print(f"  flight tf = {p.tf:.4f} s to theta2f = {p.theta2f:.4f} rad, catch speed {p.catch_speed:.2f} m/s, "
              f"{p.catch_energy:.1f} J left on bar B")
        print(f"  peak torque {p.peak_torque_takeoff:.1f} N m take-off, {p.peak_torque_flight:.1f} N m flight; "
              f"max |theta2'| {p.max_rate:.1f} rad/s, max |theta2| {math.degrees(p.max_abs_theta2):.0f} deg")
        print(f"  reduced-model check: miss {p.verify.get('miss_m', float('nan')) * 1e3:.3f} mm; "
              f"planned in {p.plan_time_s:.2f} s ({'from the warm-start table' if p.search == 'table' else 'full search'})"
              + (f"; wrote {args.out}" if args.out else ""))
    return 0
