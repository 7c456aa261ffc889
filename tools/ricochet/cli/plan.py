"""`ricochet plan`: one NCP free-flight plan for the gap (d, h), printed as text or one JSON object, optionally
with Fig. 7 / Fig. 8-like plots. An infeasible course exits 2 with one line saying why."""
import json
import math
import sys

from ricochet.plan import ncp
from ricochet.params import ParamError, load

FIELDS = ("theta_c0", "l_c0", "theta_cf", "l_cf", "v0", "tf", "beta0", "theta10", "theta20", "dtheta10",
          "dtheta20", "theta1f", "theta2f", "H0", "e", "e_pump", "turns")


def add_arguments(p):
    p.add_argument("--d", type=float, required=True, help="horizontal distance to bar B, m")
    p.add_argument("--h", type=float, required=True, help="height of bar B above bar A, m (down negative)")
    p.add_argument("--beta0", type=float, default=math.pi / 4, help="take-off angle of the CoM velocity, rad")
    p.add_argument("--k", type=float, default=0.5, help="natural constraint theta2 = k theta1 + b: k")
    p.add_argument("--b", type=float, default=0.0, help="natural constraint: b, rad")
    p.add_argument("--mode", choices=ncp.MODES, default="default",
                   help="paper: fminsearch as the paper; fold: the family's fold; default: least take-off energy")
    p.add_argument("--profile", choices=("c1", "half_sine"), default=None,
                   help="flight profile (default: half_sine for paper/fold, c1 for default)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="DIR", help="write fig7_snapshots.png and fig8_states.png to DIR")


def _fail(msg):
    print(f"ricochet plan: {msg}", file=sys.stderr)
    return 2


def run(args):
    try:
        robot = load()
    except (OSError, ParamError, ValueError) as e:
        return _fail(f"robot parameters: {e}")
    try:
        p = ncp.plan(args.d, args.h, beta0=args.beta0, k=args.k, b=args.b, mode=args.mode, robot=robot,
                     profile=args.profile)
    except ncp.Infeasible as e:
        return _fail(f"infeasible: {e.reason}")
    d = p.to_dict()
    bad = [k for k, v in d.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:  # never print NaN: a plan with a non-finite field is no plan
        return _fail(f"infeasible: non-finite {', '.join(bad)}")
    if args.json:
        print(json.dumps(d))
    else:
        print(f"NCP plan ({p.mode} mode, {p.profile} profile): d = {p.d} m, h = {p.h} m, beta0 = {p.beta0:.4f} rad, "
              f"k = {p.k}, b = {p.b}")
        for k in FIELDS:
            v = d[k]
            print(f"  {k:9s} = {v:.6g}" if isinstance(v, float) else f"  {k:9s} = {v}")
    if args.plot:
        from ricochet.report import plots
        try:
            files = plots.write_all(p, args.plot, robot)
        except OSError as e:
            return _fail(f"--plot {args.plot}: {e}")
        if not args.json:
            for f in files:
                print(f"wrote {f}")
    return 0
