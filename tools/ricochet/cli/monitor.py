"""`ricochet monitor`: watch one robot's status and telemetry on a CAN bus: phase changes as they happen, a live
line of energy, angles, torque and faults, and (--log) every frame of the bus in a file python-can reads back
(.asc or .blf, chosen by the extension)."""
import json
import math
import signal
import sys
import time

from ricochet.can.bus import DEFAULT_SPEC, BusSpecError, open_bus
from ricochet.can.protocol import PHASES, decode

FAULTS = ("NONE", "MISSED_CATCH", "NO_PLAN", "SENSOR", "SATURATION", "OVERRUN")


def add_arguments(p):
    p.add_argument("--bus", default=DEFAULT_SPEC, help=f"bus spec (default {DEFAULT_SPEC}; or socketcan:vcan0)")
    p.add_argument("--node", type=int, default=0, help="robot CAN node id 0..15 (default 0)")
    p.add_argument("--log", metavar="FILE", help="record every frame to FILE.asc or FILE.blf")
    p.add_argument("--duration", type=float, help="stop after S seconds (default: until Ctrl-C)")
    p.add_argument("--until-phase", choices=PHASES, help="stop once the robot reports this phase")
    p.add_argument("--rate", type=float, default=5.0, help="live lines per second (default 5; 0: phase changes only)")
    p.add_argument("--json", action="store_true", help="at the end print a summary object (phases in order, counts)")


def _name(table, v):
    return table[v] if 0 <= v < len(table) else str(v)


def run(args):
    import can
    if args.log and not args.log.lower().endswith((".asc", ".blf")):
        print("ricochet monitor: --log wants a .asc or .blf file", file=sys.stderr)
        return 2
    try:
        bus = open_bus(args.bus, deep_queue=True)
    except (BusSpecError, ValueError) as e:
        print(f"ricochet monitor: {e}", file=sys.stderr)
        return 2
    except Exception as e:
        print(f"ricochet monitor: cannot open bus {args.bus}: {e}", file=sys.stderr)
        return 5
    logger = can.Logger(args.log) if args.log else None
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *a: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *a: stop.update(flag=True))
    live = {"phase": None, "fault": 0, "energy": math.nan, "theta1": math.nan, "theta2": math.nan,
            "tau": math.nan, "armed": 0, "leaps": 0}
    phases, counts = [], {}
    t_end = time.monotonic() + args.duration if args.duration else math.inf
    next_line = 0.0
    out = sys.stdout
    try:
        draining = None
        while True:
            if draining is None and (stop["flag"] or time.monotonic() >= t_end):
                draining = time.monotonic() + 2.0   # stopping: still log what has already arrived
            msg = bus.recv(timeout=0.0 if draining else 0.05)
            if msg is None:
                if draining:
                    break
                continue
            if draining and time.monotonic() > draining:
                break
            if logger is not None:
                logger.on_message_received(msg)
            d = decode(msg, args.node)
            if d is None:
                continue
            name, s = d
            counts[name] = counts.get(name, 0) + 1
            if name == "Status":
                live.update(fault=s["fault"], armed=s["armed_plan_id"], leaps=s["leaps_done"])
                if s["phase"] != live["phase"]:
                    live["phase"] = s["phase"]
                    phases.append(_name(PHASES, s["phase"]))
                    if not args.json:
                        print(f"{msg.timestamp:.3f} phase {phases[-1]}"
                              + (f" fault {_name(FAULTS, s['fault'])}" if s["fault"] else ""), file=out, flush=True)
                    if args.until_phase and phases[-1] == args.until_phase:
                        break
            elif name == "TelAngles":
                live.update(theta1=s["theta1"], theta2=s["theta2"])
            elif name == "TelDrive":
                live.update(energy=s["energy"], tau=s["tau"])
            elif name in ("PlanAck", "PlanReject", "CmdAck") and not args.json:
                print(f"{msg.timestamp:.3f} {name} {s}", file=out, flush=True)
            now = time.monotonic()
            if args.rate > 0 and not args.json and name == "Status" and now >= next_line:
                next_line = now + 1.0 / args.rate
                print(f"{msg.timestamp:.3f} {_name(PHASES, live['phase']):7s} E {live['energy']:7.2f} J  "
                      f"theta1 {live['theta1']:+7.3f}  theta2 {live['theta2']:+7.3f} rad  tau {live['tau']:+6.2f} N m"
                      f"  fault {_name(FAULTS, live['fault'])}  armed {live['armed']:#x}  leaps {live['leaps']}",
                      file=out, flush=True)
    finally:
        if logger is not None:
            logger.stop()
        bus.shutdown()
    if args.json:
        print(json.dumps({"phases": phases, "counts": counts, "log": args.log}))
    return 0
