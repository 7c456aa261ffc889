"""The robustness campaign's report folder: summary.json, summary.md (success per class with 95 % intervals, the
failures with the command that re-flies each), success_vs_magnitude.png and miss_histogram.png; the plant file
of every failure under plants/."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ricochet.sim.campaign import rate, refly_command  # noqa: E402


def _pct(x):
    return "n/a" if x is None else f"{100 * x:.1f} %"


def write(result, runs, out, command):
    """result: run_campaign's dict; runs: campaign.runs_of's list (the plants); out: the folder."""
    out = Path(out)
    (out / "plants").mkdir(parents=True, exist_ok=True)
    rows = result["runs_detail"]
    fails = [r for r in rows if not r["caught"]]
    for r in fails:
        (out / "plants" / f"run-{r['index']:05d}.json").write_text(json.dumps(runs[r["index"]]["plant"], indent=1))
    (out / "summary.json").write_text(json.dumps(result, indent=1))
    _plot_magnitude(rows, out / "success_vs_magnitude.png")
    _plot_misses(rows, out / "miss_histogram.png")
    lo, hi = result["ci95"]
    lines = [f"# Robustness campaign: profile `{result['profile']}`", "",
             f"Command: `{command}`", "",
             f"{result['caught']}/{result['runs']} leaps caught and settled: {_pct(result['success_rate'])} "
             f"(95 % interval {_pct(lo)}..{_pct(hi)}); d in {result['d_range']} m, h in {result['h_range']} m on a "
             f"{result['leap_step']} m grid, seed {result['seed']}.",
             f"Never released: {result['never_released']}; misses after a release that ended in FAULT: "
             f"{result['misses_ending_in_fault']} of {sum(1 for r in rows if not r['caught'] and r['released'])}; "
             f"not planned: {result['not_planned']}.",
             f"Planning {result['plan_time_s']:.1f} s ({result['plans_made']} plans made, {result['plans_cached']} "
             f"from the cache), flying {result['fly_time_s']:.1f} s on {result['workers']} worker(s).", "",
             "| class | runs | caught | success | 95 % interval |", "|---|---|---|---|---|"]
    for c, v in result["by_class"].items():
        lines.append(f"| {c} | {v['runs']} | {v['caught']} | {_pct(v['success_rate'])} | "
                     f"{_pct(v['ci95'][0])}..{_pct(v['ci95'][1])} |")
    lines += ["", "![success against magnitude](success_vs_magnitude.png)", "",
              "![miss distances](miss_histogram.png)", "", f"## Failures ({len(fails)})", ""]
    if fails:
        lines += ["| run | d m | h m | class | outcome | miss mm | phase, fault at end | re-fly |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in fails:
            miss = "" if r["miss_mm"] is None else f"{r['miss_mm']:.1f}"
            cmd = refly_command(r, out / "plants" / f"run-{r['index']:05d}.json")
            lines.append(f"| {r['index']} | {r['d']:g} | {r['h']:g} | {r['class']} | {r['outcome']} | {miss} | "
                         f"{r['phase_at_end']}, {r['fault_at_end']} | `{cmd}` |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def _plot_magnitude(rows, path):
    """Success rate against each class's severity (0 = the belief, 1 = the edge of the realistic range)."""
    classes = sorted({c for r in rows for c in r["severity"]})
    fig, ax = plt.subplots(figsize=(7, 4))
    edges = [0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 4.0]
    for c in classes:
        xs, ys = [], []
        for a, b in zip(edges, edges[1:]):
            sel = [r for r in rows if c in r["severity"] and a <= r["severity"][c] < b]
            if sel:
                xs.append(0.5 * (a + b))
                ys.append(100 * rate(sel)["success_rate"])
        ax.plot(xs, ys, marker="o", label=c)
    ax.set_xlabel("severity of the draw (1 = edge of the realistic range)")
    ax.set_ylabel("leaps caught, %")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    if classes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_misses(rows, path):
    miss = [r["miss_mm"] for r in rows if r["miss_mm"] is not None]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if miss:
        ax.hist([min(m, 300.0) for m in miss], bins=40)
    ax.axvline(20.0, color="k", ls="--", lw=1, label="catch tolerance 20 mm")
    ax.set_xlabel("closest tip-to-bar distance, mm (clipped at 300)")
    ax.set_ylabel("leaps")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
