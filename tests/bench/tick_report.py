"""Turns tick_bench's callgrind output (one part per sampled tick) and its tick log into the markdown section
build/bench/firmware.md: instructions per tick in each phase (mean and max over the sampled ticks).
    python3 tests/bench/tick_report.py CALLGRIND.out TICKS.log IMAGE_SIZES.md OUT.md "COMMAND" """
import sys

PHASES = ["HANG", "PUMP", "TAKEOFF", "FLIGHT", "CATCH", "SWING", "FAULT"]
TARGET = 10000


def parts(path):
    """Instruction count of each dump, in order (each part of a combined callgrind file has one 'summary:')."""
    return [int(line.split()[1]) for line in open(path) if line.startswith("summary:")]


def main(argv):
    cg, log, sizes, out, cmd = argv
    irs = parts(cg)
    ticks = [tuple(map(int, l.split())) for l in open(log) if l.strip()]
    if len(irs) == len(ticks) + 1:  # callgrind's own final dump at exit (whatever ran after the last tick)
        irs = irs[:-1]
    if len(irs) != len(ticks):
        raise SystemExit(f"tick_report: {len(irs)} callgrind parts but {len(ticks)} logged ticks")
    per = {}
    for (k, before, after), ir in zip(ticks, irs):
        per.setdefault(before, []).append((ir, k, after))
    rows = ["| phase (at tick start) | ticks sampled | mean instr/tick | max instr/tick (tick) | target <= 10,000 | "
            "max off the 10 Hz stream ticks |",
            "|---|---|---|---|---|---|"]
    for ph, name in enumerate(PHASES):
        v = per.get(ph)
        if not v:
            rows.append(f"| {name} | 0 | not reached in this run | | |")
            continue
        mean = sum(x[0] for x in v) / len(v)
        mx = max(v)
        off = [x for x in v if x[1] % 100 != 0]
        mo = f"{max(off)[0]:,} (tick {max(off)[1]})" if off else "-"
        rows.append(f"| {name} | {len(v)} | {mean:,.0f} | {mx[0]:,} (tick {mx[1]}) | "
                    f"{'yes' if mx[0] <= TARGET else 'NO'} | {mo} |")
    text = ["## Firmware: instructions per tick, image size", "",
            f"Command: `{cmd}` (x86-64 host build, -O2; callgrind counts the instructions of `rc_fw_step` only,",
            "zeroing the counters just before it and dumping them just after; every tick of take-off, flight, catch",
            "and fault, every tick in the 50 after a phase change and every 10th tick otherwise are sampled). Closed loop on the reduced-model plant",
            "(tests/support/acrobot_sim.c): 1 s hanging unarmed, then a 2.6 m level leap planned by `ricochet takeoff`",
            "and, from its catch, the same gap again from gripper b taken off on the way (`ricochet takeoff --after`:",
            "its table starts at that catch; the pass at 4 steps a tick, the steering, the accelerometer fit of the",
            "free end),",
            "the IMU reported bad for 10 ticks 1.5 s before the end (fault), an abort 0.75 s before the end.",
            "At 1 kHz the CAN endpoint sends its 100 Hz frames every 10th tick and its 10 Hz frames with them every",
            "100th tick (ticks where t is a multiple of 0.1 s): those are the costliest ticks of each phase.", ""] + rows + ["", open(sizes).read().rstrip(), ""]
    open(out, "w").write("\n".join(text) + "\n")
    print("\n".join(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
