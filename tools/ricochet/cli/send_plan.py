"""`ricochet send-plan`: plan a leap (or take a container file), download it to the robot over CAN (ISO-TP), wait
for the acknowledgement and arm it. Exit 0 only when the robot acknowledged the same plan id and CRC and accepted
the arm; a rejection prints the robot's reason.

Exit status: 0 armed; 2 bad arguments or infeasible plan; 3 the robot acknowledged another (plan id, CRC);
4 the robot rejected the plan or the arm (reason printed); 5 no answer / bus failure."""
import json
import secrets
import struct
import sys
import time
import zlib

from ricochet.can.bus import DEFAULT_SPEC, BusSpecError, open_bus
from ricochet.can.protocol import CommandRefused, PlanRejected, ProtocolError, Robot


def add_arguments(p):
    p.add_argument("--bus", default=DEFAULT_SPEC, help=f"bus spec (default {DEFAULT_SPEC}; or socketcan:vcan0)")
    p.add_argument("--node", type=int, default=0, help="robot CAN node id 0..15 (default 0)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--d", type=float, help="plan a leap: horizontal distance to the next bar, m")
    src.add_argument("--plan", metavar="FILE", help="send this plan container file (docs/plan-container.md)")
    p.add_argument("--h", type=float, help="height of the next bar (up positive), m (with --d)")
    p.add_argument("--k", type=float, default=0.5, help="pump swing constraint slope (with --d; default 0.5)")
    p.add_argument("--b", type=float, default=0.0, help="its offset, rad (with --d; default 0)")
    p.add_argument("--plan-id", type=int, help="plan id for a planned leap (default: random, non-zero)")
    p.add_argument("--no-arm", action="store_true", help="download and check the acknowledgement only")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for each answer (default 2)")
    p.add_argument("--fc-timeout-ms", type=int, default=1000,
                   help="ISO-TP: wait this long for the robot's flow control (default 1000, ISO 15765-2's N_Bs; "
                        "raise it only on a very slow host)")
    p.add_argument("--kernel-isotp", action="store_true",
                   help="socketcan buses: let the Linux kernel's can-isotp carry the download (CAN_ISOTP sockets)")
    p.add_argument("--json", action="store_true", help="print the outcome as one JSON object")


def _container(args):
    if args.plan:
        with open(args.plan, "rb") as f:
            return f.read()
    if args.h is None:
        raise ValueError("--d needs --h")
    from ricochet.plan.takeoff import encode_container, plan_takeoff
    plan_id = args.plan_id if args.plan_id is not None else secrets.randbelow(2 ** 32 - 1) + 1
    plan = plan_takeoff(args.d, args.h, k=args.k, b=args.b)
    return encode_container(plan.fields(), plan_id=plan_id)


def _say(args, out, text, stream=sys.stdout):
    if not args.json:
        print(text, file=stream)


def run(args):
    out = {"armed": False}
    try:
        blob = _container(args)
    except (OSError, ValueError) as e:   # InfeasibleCourse is a ValueError
        print(f"ricochet send-plan: {e}", file=sys.stderr)
        return 2
    if len(blob) < 16:
        print(f"ricochet send-plan: {len(blob)} bytes is not a plan container", file=sys.stderr)
        return 2
    want_id = struct.unpack_from("<I", blob, 8)[0]
    want_crc = zlib.crc32(blob[:-4]) & 0xFFFFFFFF
    out.update(plan_id=want_id, crc=want_crc, bytes=len(blob))
    try:
        from ricochet.can.protocol import robot_filters
        bus = open_bus(args.bus, can_filters=robot_filters(args.node))   # only the robot's frames queue up
    except (BusSpecError, ValueError) as e:
        print(f"ricochet send-plan: {e}", file=sys.stderr)
        return 2
    except Exception as e:   # python-can raises its own errors (and OSError) for an unreachable bus
        print(f"ricochet send-plan: cannot open bus {args.bus}: {e}", file=sys.stderr)
        return 5
    status = 5
    try:
        kiso = None
        if args.kernel_isotp:
            from ricochet.can.bus import parse
            spec = parse(args.bus)
            if spec.interface != "socketcan":
                raise ProtocolError("--kernel-isotp needs a socketcan bus")
            kiso = spec.channel
        with Robot(bus, node=args.node, isotp_params={"rx_flowcontrol_timeout": args.fc_timeout_ms},
                   kernel_isotp=kiso) as robot:
            t0 = time.perf_counter()
            got_id, got_crc = robot.send_plan(blob, timeout=args.timeout)
            out["download_ms"] = (time.perf_counter() - t0) * 1e3
            out.update(ack_plan_id=got_id, ack_crc=got_crc)
            if (got_id, got_crc) != (want_id, want_crc):
                print(f"ricochet send-plan: robot acknowledged plan {got_id:#x} CRC {got_crc:#010x}, sent "
                      f"{want_id:#x} CRC {want_crc:#010x}", file=sys.stderr)
                status = 3
            else:
                _say(args, out, f"plan {want_id:#x} ({len(blob)} B, CRC {want_crc:#010x}) acknowledged in "
                                f"{out['download_ms']:.1f} ms")
                if args.no_arm:
                    status = 0
                else:
                    robot.arm(want_id, timeout=args.timeout)
                    out["armed"] = True
                    out["arm_ms"] = (time.perf_counter() - t0) * 1e3
                    _say(args, out, f"armed plan {want_id:#x} ({out['arm_ms']:.1f} ms after the download began)")
                    status = 0
    except (PlanRejected, CommandRefused) as e:
        out["error"] = str(e)
        print(f"ricochet send-plan: {e}", file=sys.stderr)
        status = 4
    except ProtocolError as e:
        out["error"] = str(e)
        print(f"ricochet send-plan: {e}", file=sys.stderr)
        status = 5
    finally:
        bus.shutdown()
    if args.json:
        print(json.dumps(out))
    return status
