"""Assemble docs/BENCHMARKS.md from the fragments that each `make bench` target wrote to build/bench/*.md.
Each fragment is a markdown section that names the command that produced its figures."""
import datetime
import platform
import sys
from pathlib import Path


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out, frag_dir = Path(argv[0]), Path(argv[1])
    frags = sorted(frag_dir.glob("*.md"))
    head = [
        "# Benchmarks",
        "",
        "Written by `make bench` (each section names the command behind its figures). Medians and ratios are",
        "from one run on one machine; the machines are shared and noisy, so compare ratios rather than absolutes.",
        "",
        f"Last run: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, {platform.machine()}, "
        f"{platform.python_implementation()} {platform.python_version()}.",
        "",
    ]
    body = [f.read_text().rstrip() + "\n" for f in frags]
    out.write_text("\n".join(head) + "\n" + "\n".join(body))
    print(f"wrote {out} from {len(frags)} sections")


if __name__ == "__main__":
    main()
