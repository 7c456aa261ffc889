"""The robustness campaign (`ricochet robust`, docs/robustness.md): N seeded leaps, each a random gap of the range
flown in the SIL from rest on a plant drawn from a perturbation profile (ricochet.sim.perturb).

Run i draws its gap and its plant from (seed, i) alone and its sensor noise seed from them too, so a campaign
gives the same runs, and the same result, for any number of workers, local or on a dask.distributed cluster.
Plans are made for the firmware's belief (robot.json: the robot it is built for) and cached on disk per gap and
belief; gaps are drawn on a grid of --leap-step (0.1 m by default) so a campaign reuses its plans.
"""
import hashlib
import json
import math
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ricochet.params import PARAMS_FILE
from ricochet.sim import perturb

REPO = Path(__file__).resolve().parents[3]
CACHE = Path(os.environ.get("RICOCHET_PLAN_CACHE", REPO / "build" / "plan-cache"))
D_RANGE, H_RANGE = (2.5, 8.0), (-0.5, 0.5)
SIL_DURATION_S = 45.0   # pump from rest (<= ~20 s), flight, the 3 s settle: a run still pumping then never released
SETTLE_S = 3.0


def belief():
    """robot.json, the firmware's belief, as a dict."""
    return json.loads(Path(PARAMS_FILE).read_text())


def belief_key():
    """Plans depend on the belief and on the planner's code: both go into the cache key."""
    h = hashlib.sha256(Path(PARAMS_FILE).read_bytes())
    for f in sorted((REPO / "tools" / "ricochet" / "plan").glob("*.py")):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def draw_leap(run_index, seed, d_range=D_RANGE, h_range=H_RANGE, step=0.1):
    rng = np.random.default_rng([int(seed), int(run_index), 0])
    d, h = float(rng.uniform(*d_range)), float(rng.uniform(*h_range))
    if step > 0:
        # on the grid, inside the range (an end of the range is a grid point when it is a multiple of the step)
        d = min(max(round(round(d / step) * step, 6), d_range[0]), d_range[1])
        h = min(max(round(round(h / step) * step, 6), h_range[0]), h_range[1])
    return d + 0.0, h + 0.0   # never -0.0: the cache names a gap by its printed value


def runs_of(n, seed, profile, d_range=D_RANGE, h_range=H_RANGE, step=0.1):
    """The campaign's runs: [{index, d, h, plant, class, severity, sil_seed}] (no flying)."""
    b = belief()
    out = []
    for i in range(n):
        d, h = draw_leap(i, seed, d_range, h_range, step)
        plant, label, sev = perturb.draw(profile, i, seed, b)
        sil_seed = int(np.random.default_rng([int(seed), i, 2]).integers(1, 2 ** 31))
        out.append({"index": i, "d": d, "h": h, "plant": plant, "class": label, "severity": sev,
                    "sil_seed": sil_seed})
    return out


# ---- plans (cached) ----
def _cache_files(d, h, key):
    """(container, figures) files of a gap's cached plan."""
    stem = CACHE / key / f"d{d:.4f}_h{h:+.4f}"
    return stem.parent / (stem.name + ".bin"), stem.parent / (stem.name + ".json")


def plan_leap(d, h):
    """(container bytes, figures) for a gap, or (None, {'error': why}); a pure function of (d, h, belief)."""
    from ricochet.plan.takeoff import InfeasibleCourse, encode_container, plan_takeoff
    try:
        p = plan_takeoff(d, h)
    except InfeasibleCourse as e:
        return None, {"error": str(e)}
    return encode_container(p.fields(), plan_id=1), {"robust": p.robust, "strategy": p.strategy,
                                                     "plan_time_s": p.plan_time_s}


def cached_plans(gaps, key, mapper):
    """{(d, h): (blob, info)} for every gap, planning the missing ones through mapper(fn, items)."""
    have, todo = {}, []
    for g in sorted(set(gaps)):
        fbin, fjson = _cache_files(*g, key)
        if fjson.exists():
            have[g] = (fbin.read_bytes() if fbin.exists() else None, json.loads(fjson.read_text()))
        else:
            todo.append(g)
    for g, (blob, info) in zip(todo, mapper(_plan_task, todo)):
        fbin, fjson = _cache_files(*g, key)
        fbin.parent.mkdir(parents=True, exist_ok=True)
        if blob is not None:
            fbin.write_bytes(blob)
        fjson.write_text(json.dumps(dict(info, d=g[0], h=g[1])))
        have[g] = (blob, info)
    return have, len(todo)


def _plan_task(g):
    return plan_leap(*g)


# ---- one flight ----
def fly_run(run, blob, sil_bin=None):
    """Flies one run in the SIL; returns its result row (the run's fields without the plant, plus the outcome)."""
    from ricochet.sim import sil
    row = {k: run[k] for k in ("index", "d", "h", "class", "severity", "sil_seed")}
    if blob is None:
        return dict(row, caught=False, outcome="not planned", miss_mm=None, phase_at_end="HANG",
                    fault_at_end="NONE", released=False)
    with tempfile.TemporaryDirectory(prefix="ricochet-robust-") as tmp:
        plan, plant = Path(tmp) / "plan.bin", Path(tmp) / "plant.json"
        plan.write_bytes(blob)
        plant.write_text(json.dumps(run["plant"]))
        r = sil.run(plans=[plan], plant=plant, seed=run["sil_seed"], settle=SETTLE_S, duration=SIL_DURATION_S,
                    extra=["--quiet"], binary=sil_bin)
    s = r.summary
    if s is None or not s.get("leaps"):
        why = (s or {}).get("rejected") or (s or {}).get("stop_reason") or r.stderr.strip()[-200:]
        return dict(row, caught=False, outcome=f"no leap: {why}", miss_mm=None, released=False,
                    phase_at_end=(s or {}).get("phase_at_end"), fault_at_end=(s or {}).get("fault_at_end"))
    lp = s["leaps"][0]
    return dict(row, caught=bool(lp["caught"] and lp["stable"]), outcome=lp["outcome"], miss_mm=lp["miss_mm"],
                released=lp["t_release"] is not None, phase_at_end=s["phase_at_end"], fault_at_end=s["fault_at_end"],
                pump_time_s=lp["pump_time_s"], peak_torque=lp["peak_torque"])


def _fly_task(args):
    run, blob, sil_bin = args
    return fly_run(run, blob, sil_bin)


# ---- statistics ----
def wilson(k, n, z=1.959963984540054):
    """95 % Wilson score interval of a success rate k / n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def rate(rows):
    k, n = sum(r["caught"] for r in rows), len(rows)
    lo, hi = wilson(k, n)
    return {"runs": n, "caught": k, "success_rate": k / n if n else None, "ci95": [lo, hi]}


# ---- the campaign ----
class Progress:
    def __init__(self, total, stream=sys.stderr, label="flying"):
        self.total, self.done, self.caught, self.stream, self.label = total, 0, 0, stream, label
        self.t0 = time.perf_counter()

    def step(self, caught):
        self.done += 1
        self.caught += bool(caught)
        if self.stream is None:
            return
        w = 30
        filled = int(w * self.done / max(self.total, 1))
        el = time.perf_counter() - self.t0
        end = "\n" if self.done == self.total else ""
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (w - filled)}] {self.done}/{self.total}, "
                          f"caught {self.caught}, {el:.0f} s{end}")
        self.stream.flush()


def _local_mapper(workers):
    def mapper(fn, items, progress=None):
        items = list(items)
        if workers <= 1:
            out = []
            for it in items:
                out.append(fn(it))
                if progress:
                    progress(out[-1])
            return out
        with ProcessPoolExecutor(max_workers=workers) as ex:
            out = []
            for res in ex.map(fn, items, chunksize=1):
                out.append(res)
                if progress:
                    progress(res)
            return out
    return mapper


def _dask_mapper(address):
    from dask.distributed import Client, as_completed

    client = Client(address) if isinstance(address, str) else address

    def mapper(fn, items, progress=None):
        items = list(items)
        futs = client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futs)}
        out = [None] * len(items)
        for f in as_completed(futs):
            out[index[f.key]] = f.result()
            if progress:
                progress(out[index[f.key]])
        return out
    return mapper


def run_campaign(profile, n_runs, seed, d_range=D_RANGE, h_range=H_RANGE, workers=None, dask=None, step=0.1,
                 progress_stream=sys.stderr, sil_bin=None):
    """Plans (cached), flies and scores a campaign; returns the result dict (see docs/robustness.md)."""
    perturb.parse_profile(profile)
    if not (isinstance(n_runs, int) and n_runs >= 1):
        raise ValueError(f"--runs {n_runs!r}: at least 1")
    for name, (lo, hi), full in (("d", d_range, D_RANGE), ("h", h_range, H_RANGE)):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"--{name}-range {lo} {hi}: needs two finite numbers, low <= high")
    t0 = time.perf_counter()
    workers = workers or os.cpu_count() or 1
    mapper = _dask_mapper(dask) if dask else _local_mapper(workers)
    runs = runs_of(n_runs, seed, profile, d_range, h_range, step)
    key = belief_key()
    plans, n_planned = cached_plans([(r["d"], r["h"]) for r in runs], key, mapper)
    t_plan = time.perf_counter() - t0
    prog = Progress(len(runs), progress_stream)
    sil_bin = str(sil_bin) if sil_bin else None
    rows = mapper(_fly_task, [(r, plans[(r["d"], r["h"])][0], sil_bin) for r in runs],
                  progress=lambda res: prog.step(res["caught"]))
    t_fly = time.perf_counter() - t0 - t_plan
    by_class = {}
    for r in rows:
        by_class.setdefault(r["class"], []).append(r)
    result = {
        "profile": profile, "seed": seed, "d_range": list(d_range), "h_range": list(h_range), "leap_step": step,
        **rate(rows),
        "by_class": {c: rate(v) for c, v in sorted(by_class.items())},
        "not_planned": sum(1 for r in rows if r["outcome"] == "not planned"),
        "never_released": sum(1 for r in rows if not r["released"]),
        "misses_ending_in_fault": sum(1 for r in rows if not r["caught"] and r["released"]
                                      and r["phase_at_end"] == "FAULT"),
        "plans_made": n_planned, "plans_cached": len(plans) - n_planned,
        "plan_time_s": t_plan, "fly_time_s": t_fly, "workers": "dask" if dask else workers,
        "runs_detail": rows,
    }
    return result


def refly_command(row, plant_path):
    """The one command that re-flies a run (the same plan, plant and noise)."""
    return (f".venv/bin/ricochet fly --d {row['d']:g} --h {row['h']:g} --plant {plant_path} "
            f"--seed {row['sil_seed']} --settle {SETTLE_S:g} --duration {SIL_DURATION_S:g}")
