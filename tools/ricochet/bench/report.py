"""Assemble docs/BENCHMARKS.md from the fragments that each `make bench` target wrote to build/bench/*.md.
Each fragment is a markdown section that names the command that produced its figures."""
import datetime
import platform
import sys
from pathlib import Path


# the instruction-set features numerical results could hinge on (numpy's kernels pick by them; issue 9)
FLAGS_OF_NOTE = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl")


def cpu_line(cpuinfo="/proc/cpuinfo"):
    """'CPU: MODEL (N logical CPUs), flags of note: ...' from /proc/cpuinfo, or the platform's word for it."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:
        return f"CPU: {platform.processor() or platform.machine()} (no /proc/cpuinfo)"
    model = next((ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith("model name")), "unknown")
    flags = next((ln.split(":", 1)[1].split() for ln in text.splitlines() if ln.startswith("flags")), [])
    n = sum(1 for ln in text.splitlines() if ln.startswith("processor"))
    have = [f for f in FLAGS_OF_NOTE if f in flags]
    missing = [f for f in FLAGS_OF_NOTE if f not in flags]
    return (f"CPU: {model} ({n} logical CPUs); flags of note present: {', '.join(have) or 'none'}; "
            f"absent: {', '.join(missing) or 'none'}.")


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
        cpu_line(),
        "",
    ]
    body = [f.read_text().rstrip() + "\n" for f in frags]
    out.write_text("\n".join(head) + "\n" + "\n".join(body))
    print(f"wrote {out} from {len(frags)} sections")


if __name__ == "__main__":
    main()
