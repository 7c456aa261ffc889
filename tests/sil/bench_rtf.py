"""Bench: the SIL's real-time factor (simulated seconds per wall second, one core) for full leaps, from hanging at
rest through pump, take-off, flight, catch and 3 s of swing on bar B, at the accuracy the tests use (1 kHz, one
ODE step per tick). Writes a markdown section for docs/BENCHMARKS.md.
Usage: bench_rtf.py BUILD/bin/ricochet-sil OUT.md"""
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
from ricochet.sim import sil  # noqa: E402

CASES = [(2.5, -0.5), (5.0, 0.0), (8.0, 0.5)]
REPEATS = 5


def main():
    binary, out = Path(sys.argv[1]), Path(sys.argv[2])
    pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for d, h in CASES:
            plan = Path(tmp) / f"p{d}_{h}.bin"
            subprocess.run([sys.executable, "-m", "ricochet", "takeoff", "--d", str(d), "--h", str(h), "--out",
                            str(plan)], check=True, capture_output=True, cwd=REPO,
                           env={"PYTHONPATH": str(REPO / "tools"), "PATH": os.environ.get("PATH", "")})
            for log in (False, True):
                rtf, crtf, sim = [], [], 0.0
                for i in range(REPEATS):
                    summ = Path(tmp) / "s.json"
                    cmd = pin + [str(binary), "--plan", str(plan), "--summary", str(summ), "--quiet"]
                    if log:
                        cmd += ["--log", str(Path(tmp) / "log.csv")]
                    subprocess.run(cmd, capture_output=True)
                    s = json.loads(summ.read_text())
                    rtf.append(s["realtime_factor"])
                    crtf.append(s["cpu_realtime_factor"])
                    sim = s["sim_time_s"]
                    caught = s["leaps_caught"] == 1
                rows.append((d, h, log, sim, statistics.median(rtf), max(rtf), statistics.median(crtf), caught))
    lines = ["## SIL real-time factor", "",
             f"Command: `make bench-sil` (tests/sil/bench_rtf.py: `{' '.join(pin)} build/bin/ricochet-sil --plan P "
             f"[--log L]` per leap, {REPEATS} runs, the harness's own sim-time / wall-time). One core, 1 kHz "
             "control, one ODE step per tick (the tests' setting). Target: >= 200x for a full leap. Wall figures "
             "suffer when other processes share the core; the CPU figure (simulated s per s of the process's own "
             "CPU time) is the one-core cost.", "",
             "| leap d, h (m) | CSV log | simulated s | wall RTF (median) | wall RTF (best) | CPU RTF (median) | caught |",
             "|---|---|---|---|---|---|---|"]
    for d, h, log, sim, med, best, cmed, caught in rows:
        lines.append(f"| {d:g}, {h:g} | {'yes' if log else 'no'} | {sim:.1f} | {med:.0f}x | {best:.0f}x | {cmed:.0f}x | "
                     f"{'yes' if caught else 'NO'} |")
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
