"""The `ricochet` command: a thin argument layer; each sub-command lives in ricochet/cli/<name>.py and
exposes add_arguments(parser) and run(args) -> exit status. Only the chosen sub-command's module is imported,
so one command's dependencies never slow down or break another."""
import argparse
import importlib
import sys

# name -> (module, one-line help)
COMMANDS = {
    "plan": ("cli.plan", "compute an NCP free-flight plan for a gap (d, h)"),
    "takeoff": ("cli.takeoff", "plan a take-off the firmware can reach and write the plan container"),
    "fly": ("cli.fly", "plan one leap and fly it in the SIL"),
    "send-plan": ("cli.send_plan", "plan, download over CAN, wait for the acknowledgement, arm"),
    "monitor": ("cli.monitor", "watch the robot's status and telemetry on a CAN bus"),
    "traverse": ("cli.traverse", "fly a course of bars, leap after leap, and write a report"),
    "robust": ("cli.robust", "a seeded robustness campaign: many leaps on robots that differ from robot.json"),
}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(prog="ricochet", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (mod, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_)
        if name == chosen:
            importlib.import_module(f"ricochet.{mod}").add_arguments(p)
    args = ap.parse_args(argv)
    return importlib.import_module(f"ricochet.{COMMANDS[args.command][0]}").run(args)

