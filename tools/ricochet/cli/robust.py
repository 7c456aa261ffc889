"""`ricochet robust --profile NAME --runs N --seed S --report DIR`: a seeded robustness campaign in the SIL
(ricochet.sim.campaign, docs/robustness.md). Exit 0 when it ran (whatever it measured), 2 on bad arguments."""
import json
import shlex
import sys

from ricochet.sim import campaign, perturb


def add_arguments(p):
    p.add_argument("--profile", default="realistic",
                   help=f"perturbation profile: {', '.join(perturb.PROFILES)}, or realistic-CLASS[-CLASS...] (realistic "
                        "with those classes at the belief: an ablation), optionally NAME@MAGNITUDE (default realistic)")
    p.add_argument("--runs", type=int, default=100, help="leaps to fly (default 100)")
    p.add_argument("--seed", type=int, default=1, help="campaign seed (default 1)")
    p.add_argument("--d-range", type=float, nargs=2, metavar=("A", "B"), default=campaign.D_RANGE,
                   help="gap range, m (default 2.5 8)")
    p.add_argument("--h-range", type=float, nargs=2, metavar=("A", "B"), default=campaign.H_RANGE,
                   help="height range, m (default -0.5 0.5)")
    p.add_argument("--leap-step", type=float, default=0.1, help="gaps drawn on this grid, m (0: any; default 0.1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    g.add_argument("--dask", metavar="ADDRESS", help="run on a dask.distributed scheduler, e.g. tcp://host:8786")
    p.add_argument("--report", metavar="DIR", required=True, help="write the report folder here")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args):
    try:
        perturb.parse_profile(args.profile)
        if args.runs < 1:
            raise ValueError(f"--runs {args.runs}: at least 1")
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers {args.workers}: at least 1")
        if not 0 <= args.leap_step <= 1:
            raise ValueError(f"--leap-step {args.leap_step}: 0..1 m")
        res = campaign.run_campaign(args.profile, args.runs, args.seed, tuple(args.d_range), tuple(args.h_range),
                                    workers=args.workers, dask=args.dask, step=args.leap_step,
                                    progress_stream=None if args.json else sys.stderr)
    except (perturb.ProfileError, ValueError) as e:
        print(f"ricochet robust: {e}", file=sys.stderr)
        return 2
    from ricochet.report import robustness
    runs = campaign.runs_of(args.runs, args.seed, args.profile, tuple(args.d_range), tuple(args.h_range),
                            args.leap_step)
    robustness.write(res, runs, args.report, "ricochet robust " + " ".join(shlex.quote(a) for a in sys.argv[2:]))
    if args.json:
        print(json.dumps({k: v for k, v in res.items() if k != "runs_detail"}))
    else:
        lo, hi = res["ci95"]
        print(f"{res['caught']}/{res['runs']} caught ({100 * res['success_rate']:.1f} %, 95 % interval "
              f"{100 * lo:.1f}..{100 * hi:.1f} %); report: {args.report}/summary.md")
        for c, v in res["by_class"].items():
            print(f"  {c}: {v['caught']}/{v['runs']}")
    return 0
