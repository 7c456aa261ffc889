"""The take-off planner (tools/ricochet/plan/takeoff.py): every course of the range gets a reachable plan that the
reduced model flies to bar B within the limits, from the state the firmware's pump reaches; infeasible courses
are rejected with a reason; the container and the CLI carry the plan."""
import json
import math
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from ricochet.plan import leapsim
from ricochet.params import load
from ricochet.plan.takeoff import InfeasibleCourse, encode_container, plan_takeoff

R = load()
ROOT = Path(__file__).resolve().parents[2]
GRID = [(d, h) for d in (2.5, 3, 4, 5, 6, 7, 8) for h in (-0.5, 0.0, 0.5)]
# make test flies the corners and a spread of the grid (about a minute); RICOCHET_FULL_GRID=1 flies all 21, as
# `make bench-takeoff` does (it fails when a course of the grid gets no plan)
if not os.environ.get("RICOCHET_FULL_GRID"):
    GRID = [(2.5, -0.5), (2.5, 0.5), (3, 0.0), (4, 0.5), (5, -0.5), (6, 0.0), (7, 0.5), (8, -0.5), (8, 0.5)]
BETWEEN = [(3.37, 0.21), (5.55, -0.38), (7.41, 0.44)]   # not on the grid: the range, not the examples
_cache = {}


def planned(d, h):
    if (d, h) not in _cache:
        _cache[(d, h)] = plan_takeoff(d, h, robot=R)
    return _cache[(d, h)]


def check_plan(p):
    m = leapsim.Model(R)
    f = p.fields()
    # the pumped start: the back extreme of the swing on theta2 = k theta1 + b at e_pump, covered by the table
    A = m.pump_amplitude(p.e_pump, p.k, p.b)
    assert A == pytest.approx(p.A, abs=1e-9)
    assert f["theta1_to"] < -A < f["theta10"]
    grid = np.linspace(f["theta1_to"], f["theta10"], len(f["to_theta2"]))
    below = grid <= -A + 1e-9
    assert below.sum() >= 2
    assert np.allclose(np.array(f["to_theta2"])[below], p.k * grid[below] + p.b, atol=1e-9)
    assert np.allclose(np.array(f["to_slope"])[below], p.k, atol=1e-9)
    # flown by the reduced model from the float32 tables the firmware gets, releasing at theta10
    f32 = {k: (np.float32(v).tolist() if isinstance(v, list) else float(np.float32(v))) for k, v in f.items()}
    sim = leapsim.simulate(R, f32)
    assert sim["caught"], sim["reason"]
    assert sim["miss_m"] < 1e-3
    assert sim["within_limits"]
    assert sim["peak_torque"] <= R.tau_max and sim["max_rate"] <= R.rate_max
    assert sim["max_abs_theta2"] <= R.theta2_max
    # the reached release state is the planned one
    err = np.abs(np.array(sim["release_error"]))
    assert err[0] < 1e-6 and err[1] < 1e-4 and err[2] < 2e-3 and err[3] < 2e-3, err
    # the firmware's reality: release at the first 1 kHz tick past theta10 and a pump 0.15 J off its target;
    # the in-flight re-plan from the reached release still catches within the limits
    for de in (-0.15,):
        s = leapsim.simulate(R, dict(f, e_pump=f["e_pump"] + de), release="tick", correct=True)
        assert s["caught"] and s["within_limits"], (de, s["reason"])
    assert p.plan_time_s < 30


@pytest.mark.parametrize("d,h", GRID + BETWEEN)
def test_every_course_in_the_range_gets_a_plan_that_flies(d, h):
    check_plan(planned(d, h))


# Issue 9: the verdict must not hinge on rounding. The four corners of the range, each moved by +-1e-9 m in d and
# h, and the hardest band of the range (long and high: d in [7.9, 8], h in [0.4, 0.5]) on its corners and inside.
EPS = 1e-9
CORNERS = [(d + sd * EPS, h + sh * EPS) for d in (2.5, 8.0) for h in (-0.5, 0.5)
           for sd, sh in ((0, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))]
BAND = [(7.9, 0.4), (7.9, 0.5), (8.0, 0.4), (7.95, 0.45), (7.97, 0.41), (7.92, 0.48), (8.0, 0.44), (7.99, 0.5)]


@pytest.mark.parametrize("d,h", CORNERS + BAND, ids=[f"{d!r}-{h!r}" for d, h in CORNERS + BAND])
def test_the_corners_and_the_long_high_band_get_robust_plans(d, h):
    p = planned(d, h)
    assert p.robust, f"d = {d!r}, h = {h!r}: no plan kept the in-flight correction margins"
    # the optimiser holds the 0.9 tau_max margin at its check points; the finished tables, sampled finer, may
    # peak a little between them: well inside the limit all the same
    assert max(p.peak_torque_takeoff, p.peak_torque_flight) <= 0.93 * R.tau_max
    check_plan(p)


def test_plan_figures_are_consistent():
    p = planned(4, 0.0)
    m = leapsim.Model(R)
    v = m.com_velocity(p.theta10, p.theta20, p.dtheta10, p.dtheta20)
    assert p.v0 == pytest.approx(math.hypot(*v), abs=1e-12)
    assert p.beta0 == pytest.approx(math.atan2(v[1], v[0]), abs=1e-12)
    assert p.H0 == pytest.approx(float(m.momentum(p.theta20, p.dtheta10, p.dtheta20)), abs=1e-9)
    assert p.fl_theta2[0] == pytest.approx(p.theta20) and p.fl_theta2[-1] == pytest.approx(p.theta2f)
    assert p.fl_dtheta2[0] == pytest.approx(p.dtheta20) and p.fl_dtheta2[-1] == pytest.approx(0.0, abs=1e-12)
    assert p.to_theta2[-1] == pytest.approx(p.theta20, abs=1e-12)
    assert p.to_slope[-1] * p.dtheta10 == pytest.approx(p.dtheta20, rel=1e-9)


@pytest.mark.parametrize("d,h,why", [
    (9.5, 1.5, "no seed take-off|no take-off"),      # beyond what the pumped swing and 40 N m can throw
    (1.6, 0.0, "within the robot's reach"),
    (12.0, 0.0, "outside the plan container's range"),
    (float("nan"), 0.0, "not a finite number"),
])
def test_an_infeasible_course_is_rejected_with_a_reason(d, h, why):
    with pytest.raises(InfeasibleCourse, match=why):
        plan_takeoff(d, h, robot=R)


def test_the_limits_bind_the_plan():
    # a weaker shoulder: the same course is either planned within it or refused, never planned above it
    import dataclasses
    weak = dataclasses.replace(R, tau_max=6.0)
    try:
        p = plan_takeoff(5.0, 0.0, robot=weak, max_starts=3)
    except InfeasibleCourse as e:
        assert "N m" in str(e) or "correction" in str(e)
    else:
        assert max(p.peak_torque_takeoff, p.peak_torque_flight) <= 6.0


def test_container_layout(tmp_path):
    p = planned(4, 0.0)
    blob = encode_container(p.fields(), plan_id=77)
    n_to, n_fl = len(p.to_theta2), len(p.fl_theta2)
    assert len(blob) == 80 + 8 * (n_to + n_fl) + 4
    magic, version, length, pid, nt, nf, flags, res = struct.unpack_from("<IHHIBBBB", blob, 0)
    assert (magic, version, length, pid, nt, nf, flags, res) == (0x4C504352, 1, len(blob), 77, n_to, n_fl, 1, 0)
    assert struct.unpack_from("<I", blob, len(blob) - 4)[0] == zlib.crc32(blob[:-4])
    hdr = struct.unpack_from("<16f", blob, 16)
    assert hdr[4] == pytest.approx(p.e_pump, rel=1e-6) and hdr[6] == pytest.approx(p.theta10, rel=1e-6)
    tabs = struct.unpack_from(f"<{2 * n_to + 2 * n_fl}f", blob, 80)
    assert np.allclose(tabs[:n_to], p.to_theta2, atol=1e-6)
    from ricochet.can import container
    back = container.decode(blob)
    for k, v in p.fields().items():
        assert np.allclose(back[k], v, rtol=1e-6, atol=1e-6), k


def test_cli_writes_the_plan_and_fails_cleanly(tmp_path):
    exe = [sys.executable, "-m", "ricochet", "takeoff"]
    out = tmp_path / "plan.bin"
    r = subprocess.run(exe + ["--d", "3", "--h", "0.2", "--out", str(out), "--json"], capture_output=True,
                       text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    js = json.loads(r.stdout)
    for key in ("e_pump", "theta1_to", "theta10", "theta20", "dtheta10", "dtheta20", "tf", "theta2f",
                "peak_torque", "plan_time_s"):
        assert key in js and math.isfinite(js[key])
    assert out.stat().st_size == 80 + 8 * (len(js["to_theta2"]) + len(js["fl_theta2"])) + 4
    r = subprocess.run(exe + ["--d", "9.5", "--h", "1.5"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_plans_are_deterministic():
    a = plan_takeoff(3.0, 0.0, robot=R).fields()
    b = planned(3, 0.0).fields()
    assert a == b


def test_a_plan_without_correction_margins_is_flagged_not_hidden():
    # margins no take-off can keep (one Newton step of the correction landing within 1 um): the least-torque
    # reachable plan comes back marked robust = False, and it still flies exactly at the planned release
    from ricochet.plan.takeoff import Margins
    p = plan_takeoff(4.0, 0.0, robot=R, margins=Margins(corr_step_miss=1e-6), max_starts=2, give_up_starts=2)
    assert p.robust is False
    sim = leapsim.simulate(R, p.fields())
    assert sim["caught"] and sim["within_limits"]


def test_a_catch_band_moves_the_catch_below_going_over_the_bar():
    # d = 4.86, h = 0.08 from 26 J: the least-torque plan's catch leaves 48.6 J, above e_wrap (a landing first);
    # asked for the band, the plan's catch keeps it, swinging forwards with the arm nearly still, and still flies
    from ricochet.plan import catch
    r = load()
    band = catch.band_before(r)
    free = plan_takeoff(4.86, 0.08, robot=r, e_start=26.0)
    assert catch.after_plan(r, free.to_json()).energy > band[1] + 5.0 and free.catch_band is None
    p = plan_takeoff(4.86, 0.08, robot=r, e_start=26.0, catch_band=band)
    cs = catch.after_plan(r, p.to_json())
    assert p.catch_band == pytest.approx(list(band))
    assert cs.energy <= band[1] + 0.01 and cs.dtheta1 >= band[2] - 0.01
    assert abs(cs.dtheta2) <= catch.CATCH_ARM_RATE + 0.01 and abs(cs.theta2) <= catch.CATCH_ARM_ANGLE + 0.01
    assert p.verify["caught"] and p.verify["within_limits"] and p.robust
    assert p.catch_energy == pytest.approx(cs.energy, abs=1e-6)


def test_a_band_no_plan_can_keep_leaves_the_plan_as_found():
    from ricochet.plan import catch
    r = load()
    free = plan_takeoff(2.5, 0.0, robot=r, e_start=15.0)
    p = plan_takeoff(2.5, 0.0, robot=r, e_start=15.0, catch_band=(0.0, 5.0, 1.5))   # 5 J: below the bar's level
    assert p.catch_band is None
    assert (p.theta10, p.theta2f, p.tf, p.e_pump) == pytest.approx((free.theta10, free.theta2f, free.tf, free.e_pump))
    with pytest.raises(ValueError, match="e_lo < e_hi"):
        plan_takeoff(2.5, 0.0, robot=r, catch_band=(6.0, 5.0, 1.5))


def test_a_plan_the_container_cannot_hold_is_not_returned():
    # d = 6.4, h = -0.4 once got a plan with theta1f = 15.56 rad (past the container's 4 pi): the campaign's encoder
    # refused it and its process pool broke; the verdict now rejects such an optimum and the search goes on
    from ricochet.can import container
    r = load()
    p = plan_takeoff(6.4, -0.4, robot=r)
    lo, hi = container.field_range(r, "theta1f")
    assert lo <= p.theta1f <= hi
    assert container.decode(encode_container(p.fields(), plan_id=1, robot=r))["plan_id"] == 1


def _stage2_problem():
    """A leap from a given swing at a start of the warm-start table, with stage 2's rows and back-off (407 rows)."""
    from ricochet.plan import takeoff, warmstart
    prob = takeoff._Problem(R, 5.0, 0.0, 0.5, 0.0, 8, takeoff.Margins())
    prob.set_start(20.0, takeoff.START_WEIGHT)
    prob.robust, prob.backoff = True, 0.02
    table = warmstart.read()
    x0 = prob.with_slack(table[1].starts(5.0, 0.0)[0][1])
    return prob, x0


def _runs(prob, monkeypatch):
    """The row counts of each SLSQP run of prob.solve."""
    runs, inner = [], type(prob)._slsqp

    def counted(self, x0, lo, hi, rows, *a):
        runs.append(len(rows))
        return inner(self, x0, lo, hi, rows, *a)
    monkeypatch.setattr(type(prob), "_slsqp", counted)
    return runs


@pytest.mark.parametrize("screen", [1.0, 0.01])
def test_slsqp_on_the_rows_near_active_still_meets_every_row(screen, monkeypatch):
    # SLSQP gets the rows within SCREEN of active at its start; a row left out that the result brings within
    # SCREEN_NEAR is added and SLSQP runs again from there. With a screen of 0.01 nearly every row is left out at
    # first, so the result meets every row only through the re-runs
    from ricochet.plan import takeoff
    monkeypatch.setattr(takeoff, "SCREEN", screen)
    prob, x0 = _stage2_problem()
    runs = _runs(prob, monkeypatch)
    total = len(prob.constraints(x0)[1])
    x = prob.solve(x0, maxeval=200, ftol=takeoff.STAGE2_FTOL, xtol=takeoff.STAGE2_FTOL, ctol=takeoff.STAGE2_CTOL)
    assert runs[0] < total
    if screen < 0.1:
        assert len(runs) >= 2 and runs[-1] > runs[0]
    xa = prob.accept(x)
    assert xa is not None and max(prob.violation(xa)) <= 1e-4


def test_without_the_screen_slsqp_runs_once_on_every_row(monkeypatch):
    prob, x0 = _stage2_problem()
    prob.screen = False
    runs = _runs(prob, monkeypatch)
    prob.solve(x0, maxeval=200)
    assert runs == [len(prob.constraints(x0)[1])]
