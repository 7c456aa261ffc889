"""`make bench-robust`: a seeded realistic campaign (ricochet robust) and the SIL's real-time factor with a full
plant file. Writes a markdown section for docs/BENCHMARKS.md.
Usage: bench_robust.py OUT.md RUNS REPORT_DIR"""
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from ricochet.sim import campaign, perturb  # noqa: E402


def rtf_with_full_plant(runs=5):
    """CPU real-time factor of one leap with every plant-file term on (one core)."""
    b = campaign.belief()
    plant, _, _ = perturb.draw("realistic", 0, 1, b)
    plant["torque_ripple"] = 0.02
    blob, _ = campaign.plan_leap(5.0, 0.0)
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "p.bin").write_bytes(blob)
        (Path(tmp) / "plant.json").write_text(json.dumps(plant))
        for _ in range(runs):
            subprocess.run(["taskset", "-c", "0", str(REPO / "build/bin/ricochet-sil"), "--plan", f"{tmp}/p.bin",
                            "--plant", f"{tmp}/plant.json", "--summary", f"{tmp}/s.json", "--duration", "40",
                            "--quiet"], capture_output=True, timeout=300)
            out.append(json.loads((Path(tmp) / "s.json").read_text())["cpu_realtime_factor"])
    return statistics.median(out), min(out), max(out)


def main(argv):
    out, runs, report = Path(argv[0]), int(argv[1]), argv[2]
    cmd = [str(REPO / ".venv/bin/ricochet"), "robust", "--profile", "realistic", "--runs", str(runs), "--seed", "1",
           "--json", "--report", report]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        print(r.stderr)
        return 1
    res = json.loads(r.stdout)
    med, lo, hi = rtf_with_full_plant()
    lines = ["## Robustness campaign (bench-robust)", "",
             f"Command: `make bench-robust` (tests/sil/bench_robust.py: `ricochet robust --profile realistic --runs "
             f"{runs} --seed 1`, both cores). Wall time {wall:.1f} s ({res['plan_time_s']:.1f} s planning: "
             f"{res['plans_made']} plans made, {res['plans_cached']} cached; {res['fly_time_s']:.1f} s flying, "
             f"{res['fly_time_s'] / runs * 1000:.0f} ms per leap on 2 workers).", "",
             f"Caught {res['caught']}/{res['runs']} ({100 * res['success_rate']:.1f} %, 95 % interval "
             f"{100 * res['ci95'][0]:.1f}..{100 * res['ci95'][1]:.1f} %); never released {res['never_released']}; "
             f"misses after a release ending in FAULT: {res['misses_ending_in_fault']}.", "",
             f"SIL with a full plant file (every realistic term plus 2 % ripple, d = 5 m leap, one core, 5 runs): "
             f"CPU real-time factor median {med:.0f}x (min {lo:.0f}x, max {hi:.0f}x); target >= 200x.", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
