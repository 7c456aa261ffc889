"""Leaps flown end to end: planner (ricochet takeoff) -> plan container -> firmware (rc_fw_load_plan, the CAN
download's validation path) -> ODE plant, from hanging at rest on bar A to a settled swing on bar B.
The paper's example and the grid d in {2.5..8} m x h in {-0.5, 0, 0.5} m; every case must be caught within the
tolerance, within the actuator limits, from rest to release in under 40 s, with a stable swing for 3 s after."""
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from conftest import SETTLE_S, TOL_MM, assert_caught_and_settled

REPO = Path(__file__).resolve().parents[2]
GRID = [(d, h) for d in (2.5, 3, 4, 5, 6, 7, 8) for h in (-0.5, 0, 0.5)]
CASES = [(2.5, -0.5)] + [c for c in GRID if c != (2.5, -0.5)]


def fly(case):
    d, h = case
    p = subprocess.run([sys.executable, "-m", "ricochet", "fly", "--d", str(d), "--h", str(h), "--json",
                        "--settle", str(SETTLE_S)], capture_output=True, text=True, cwd=REPO,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": os.environ.get("PATH", "")}, timeout=900)
    try:
        return p.returncode, json.loads(p.stdout), p.stderr
    except json.JSONDecodeError:
        return p.returncode, None, p.stdout + p.stderr


def write_report(results, path):
    """The grid's figures as a markdown table (docs/sil.md quotes it)."""
    rows = ["| d, h (m) | caught | miss mm | catch speed m/s | pump s | flight s | peak torque N m | "
            "release err theta1 mrad | correction rad | stable |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (d, h), (rc, s, err) in results.items():
        if s is None or not s["leaps"]:
            rows.append(f"| {d:g}, {h:g} | not flown: {err.strip()[:90]} | | | | | | | | |")
            continue
        lp = s["leaps"][0]
        f = lambda v, fmt: (fmt % v) if v is not None else "-"
        re0 = lp["release_err"][0]
        rows.append(f"| {d:g}, {h:g} | {'yes' if lp['caught'] else 'NO'} | {f(lp['miss_mm'], '%.2f')} | "
                    f"{f(lp['catch_speed'], '%.2f')} | {f(lp['pump_time_s'], '%.2f')} | "
                    f"{f(lp['flight_time_s'], '%.3f')} | {lp['peak_torque']:.1f} | "
                    f"{f(re0 * 1e3 if re0 is not None else None, '%+.2f')} | {f(lp['correction'], '%+.4f')} | "
                    f"{'yes' if lp['stable'] else 'no'} |")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("Command: `make test-sil` (tests/sil/test_leaps.py: `ricochet fly --d D --h H --json`)\n\n"
                    + "\n".join(rows) + "\n")


@pytest.fixture(scope="module")
def flown(sil_bin):
    # every case in parallel processes (planning dominates: ~2 s each), one per core
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as ex:
        results = dict(zip(CASES, ex.map(fly, CASES)))
    write_report(results, REPO / "build" / "tests" / "sil" / "leap_grid.md")
    return results


@pytest.mark.parametrize("case", CASES, ids=[f"d{d}_h{h}" for d, h in CASES])
def test_leap_caught_and_settled(flown, case):
    rc, s, err = flown[case]
    assert s is not None, f"no summary: {err}"
    assert_caught_and_settled(rc, s)


def test_course_of_three_leaps_flown_continuously(sil_bin, planned):
    """sil/courses/short.json with one plan per leap: each armed in the swing after the previous catch."""
    from ricochet.sim import sil
    course = sil.load_course(sil.COURSES / "short.json")
    plans = [planned(round(d, 6), round(h, 6), plan_id=i + 1) for i, (d, h) in enumerate(course.gaps())]
    r = sil.run(plans=plans, course=sil.COURSES / "short.json", duration=200)
    s = r.summary
    assert s["leaps_attempted"] == 3 and s["leaps_caught"] == 3, r.stdout
    assert [lp["to_bar"] for lp in s["leaps"]] == [1, 2, 3]
    assert all(lp["stable"] and lp["miss_mm"] <= TOL_MM for lp in s["leaps"])
    assert s["holding_bar"] == 3 and s["stop_reason"] == "plans done" and r.returncode == 0
