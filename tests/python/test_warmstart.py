"""The warm-start table (tools/ricochet/plan/warmstart.py) and the take-off from a given swing level (plan_takeoff's
e_start): plans from the generated table are robust and fly, anywhere in the range, with or without e_start; the
table is used only for the robot and planner it was solved for; outside it, or when it does not fit, the full
search runs; the planning time per call (CPU time, the figure that does not depend on what else the machine runs)."""
import dataclasses
import json
import statistics
import time

import numpy as np
import pytest

from ricochet.params import load
from ricochet.plan import catch, leapsim, warmstart
from ricochet.plan.takeoff import InfeasibleCourse, Margins, plan_takeoff
from test_takeoff import check_plan

R = load()
RNG = np.random.default_rng(2026)
COURSES = [(round(float(d), 4), round(float(h), 4)) for d, h in zip(RNG.uniform(2.5, 8, 10), RNG.uniform(-0.5, 0.5, 10))]


@pytest.fixture(scope="module")
def table():
    t = warmstart.load_for(R, Margins(), 0.5, 0.0, 8, 64, 64)
    assert t is not None, (f"{warmstart.DEFAULT_PATH} is missing or was solved for another robot or planner: "
                           f"`make takeoff-table` (a prerequisite of make test-python) writes it")
    return t


def test_random_courses_plan_from_the_table_robust_and_fast(table):
    cpu, plans = [], []
    for d, h in COURSES:
        c0 = time.process_time()
        p = plan_takeoff(d, h, robot=R)
        cpu.append(time.process_time() - c0)
        plans.append(p)
    for p in plans:
        assert p.search == "table" and p.robust, (p.d, p.h, p.search)
        assert max(p.peak_torque_takeoff, p.peak_torque_flight) <= 0.93 * R.tau_max
    for p in plans[:3]:
        check_plan(p)
    # measured 0.10-0.13 s median CPU per call on the shared 2-core machine (docs/takeoff.md); the full search
    # takes 0.5-1.5 s, so a table that is not used fails this
    assert statistics.median(cpu) < 0.3, cpu


def test_a_plan_from_the_table_is_deterministic(table):
    d, h = COURSES[0]
    a = plan_takeoff(d, h, robot=R)
    b = plan_takeoff(d, h, robot=R)
    assert a.fields() == b.fields() and a.search == b.search == "table"


def test_starting_from_a_given_swing_prefers_it_and_stays_robust(table):
    # a short leap with more swing than it needs (the catch before left 26.5 J): the plan keeps most of it
    # instead of damping to the least energy; a long leap started from less: it pumps less than without e_start
    for d, h, e in ((2.8, 0.1, 26.5), (5.2, -0.2, 22.0), (7.1, 0.3, 26.5)):
        p0 = plan_takeoff(d, h, robot=R)
        p = plan_takeoff(d, h, robot=R, e_start=e)
        assert p.robust and p.search == "table" and p.e_start == e
        assert abs(p.e_pump - e) < abs(p0.e_pump - e) - 0.5, (d, h, p0.e_pump, p.e_pump)
        assert max(p.peak_torque_takeoff, p.peak_torque_flight) <= 0.93 * R.tau_max
        check_plan(p)


def test_a_chain_of_leaps_plans_each_from_the_last_catch_fast(table):
    # the continuous ricochet: each leap planned from the level the previous catch leaves (catch.pump_start_level)
    e, cpu = 0.0, []
    for d, h in COURSES[:6]:
        c0 = time.process_time()
        p = plan_takeoff(d, h, robot=R, e_start=e)
        cpu.append(time.process_time() - c0)
        assert p.robust and p.search == "table"
        sim = leapsim.simulate(R, dict(p.fields(), e_pump=p.e_pump - 0.15), release="tick", correct=True)
        assert sim["caught"] and sim["within_limits"]
        e = catch.pump_start_level(R, catch.after_plan(R, p))
        assert 0 < e <= catch.wrap_energy(R)
    assert statistics.median(cpu) < 0.3, cpu


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "20", True])
def test_a_bad_start_level_is_refused(bad):
    with pytest.raises(ValueError, match="e_start"):
        plan_takeoff(4.0, 0.0, robot=R, e_start=bad)


def test_a_fixed_pump_energy_is_planned_exactly_or_refused(table):
    p = plan_takeoff(5.2, 0.1, robot=R, e_pump=28.0)
    assert p.e_pump == pytest.approx(28.0, abs=1e-3) and p.robust
    check_plan(p)
    with pytest.raises(InfeasibleCourse, match="outside"):
        plan_takeoff(5.2, 0.1, robot=R, e_pump=37.0)
    with pytest.raises(ValueError, match="exclude"):
        plan_takeoff(5.2, 0.1, robot=R, e_pump=28.0, e_start=20.0)


def test_outside_the_grid_the_full_search_runs(table):
    for d, h in ((2.4, 0.0), (8.2, 0.0), (5.0, 0.6), (5.0, -0.6)):
        assert table.starts(d, h) == [] and table.pinned_starts(d, h, 20.0, 1.0, 34.0) == []
    p = plan_takeoff(2.45, 0.1, robot=R)
    assert p.search == "full" and p.robust
    check_plan(p)


def test_a_table_for_another_robot_or_planner_is_not_used(table, tmp_path, monkeypatch):
    heavier = dataclasses.replace(R, m2=1.1)
    assert warmstart.load_for(heavier, Margins(), 0.5, 0.0, 8, 64, 64) is None
    assert warmstart.load_for(R, Margins(torque=0.85), 0.5, 0.0, 8, 64, 64) is None
    p = plan_takeoff(4.3, 0.2, robot=heavier, max_starts=4)
    assert p.search == "full"
    # a table whose key is not the planner's (another version of the sources) or that cannot be read
    doc = json.loads(warmstart.DEFAULT_PATH.read_text())
    stale = tmp_path / "stale.json"
    stale.write_text(json.dumps(dict(doc, key="0" * 64)))
    broken = tmp_path / "broken.json"
    broken.write_text("{ not json")
    for path in (stale, broken, tmp_path / "missing.json"):
        monkeypatch.setenv("RICOCHET_TAKEOFF_TABLE", str(path))
        assert warmstart.load_for(R, Margins(), 0.5, 0.0, 8, 64, 64) is None


def test_the_generator_writes_a_table_the_planner_uses(tmp_path, monkeypatch):
    # the generator itself on a 2 x 2 grid and two levels (the make rule runs the same build() on the full grid)
    monkeypatch.setattr(warmstart, "GRID_D", (4.0, 4.5))
    monkeypatch.setattr(warmstart, "GRID_H", (0.0, 0.25))
    monkeypatch.setattr(warmstart, "LEVELS", (None, 0.8))
    out = tmp_path / "table.json"
    warmstart.build(out, jobs=1, log=lambda *_: None)
    doc = json.loads(out.read_text())
    assert len(doc["nodes"]) == 4 and all(len(n["plans"]) == 3 for n in doc["nodes"])   # two levels, the band
    assert all(n["plans"][0] is not None for n in doc["nodes"])
    t = warmstart.load_for(R, Margins(), 0.5, 0.0, 8, 64, 64, path=out)
    assert t is not None
    # the band's entries keep it: their catches stay below 0.92 e_wrap, and the planner starts from them
    from ricochet.plan import catch
    from ricochet.plan.takeoff import _Problem
    band = catch.band_before(R)
    banded = [n for n in doc["nodes"] if n["plans"][2] is not None]
    assert banded and all(n["plans"][2]["from"] == "catch band" for n in banded)
    for n in banded:
        prob = _Problem(R, n["d"], n["h"], 0.5, 0.0, 8, Margins())
        prob.set_catch_band(band)
        assert max(prob.violation(np.asarray(n["plans"][2]["x"]))) <= 1e-4
    assert t.band_starts(4.2, 0.1)
    pb = plan_takeoff(4.2, 0.1, robot=R, table=t, catch_band=band, band_search=False)
    assert pb.catch_band is not None and catch.after_plan(R, pb.to_json()).energy <= band[1] + 0.01
    p = plan_takeoff(4.2, 0.1, robot=R, table=t)
    assert p.search == "table" and p.robust
    with pytest.raises(InfeasibleCourse, match="table"):
        plan_takeoff(4.2, 0.1, robot=R, table=warmstart.Fixed([]), fallback=False)


def test_the_catch_band_is_asked_only_where_the_table_found_it(table):
    # the table's fourth pass says where a plan keeps the band: the longest leaps arrive too fast for it, and there
    # the planner gives the plan without the band at once (keep_band took 1.7-3.1 s a leap to find none again)
    from ricochet.plan.takeoff import band_out_of_reach
    band = catch.band_before(R)
    cells = [(float(d), h) for d in np.arange(2.75, 8.0, 0.5) for h in (-0.4, 0.1, 0.4)]
    far = [c for c in cells if band_out_of_reach(table, *c)]
    near = [c for c in cells if not band_out_of_reach(table, *c)]
    # TABLE I: no banded plan from 6.5 m on, and only long leaps without one
    assert near and all(d > 6.0 for d, _ in far) and all(band_out_of_reach(table, *c) for c in cells if c[0] > 6.5)
    assert all(not table.band_starts(*c) for c in far) and all(table.band_starts(*c) for c in near)
    assert not band_out_of_reach(table, 8.5, 0.0) and not band_out_of_reach(None, 7.5, 0.0)   # not known: tried
    d, h = far[len(far) // 2]
    p = plan_takeoff(d, h, robot=R, e_start=20.0, catch_band=band, band_search=False)
    q = plan_takeoff(d, h, robot=R, e_start=20.0)
    assert p.catch_band is None and p.robust and (p.coeffs, p.e_pump, p.tf) == (q.coeffs, q.e_pump, q.tf)
    d, h = near[0]
    p = plan_takeoff(d, h, robot=R, e_start=20.0, catch_band=band, band_search=False)
    assert p.search == "table" and p.robust and p.catch_band == pytest.approx(list(band))
    assert catch.after_plan(R, p.to_json()).energy <= band[1] + 0.01


def test_the_band_is_solved_first_only_where_the_search_would_start_outside_it(table):
    # where the plan without the band starts (and ends) in it, that plan is the one given: the band changes nothing;
    # where it starts outside, the band's stage 2 runs first and its plan keeps the band
    from ricochet.plan.takeoff import _Problem, _outside_band
    band = catch.band_before(R)
    inside, outside = [], []
    for d in (2.6, 3.1, 3.6, 4.1, 4.6, 5.1, 5.6):
        for h in (-0.4, 0.0, 0.4):
            prob = _Problem(R, d, h, 0.5, 0.0, 8, Margins())
            prob.set_start(20.0, 0.5)
            first = table.pinned_starts(d, h, 20.0, 0.5, prob.e_max)[0][3]
            (outside if _outside_band(prob, band, first) else inside).append((d, h))
    assert inside and outside
    d, h = inside[0]
    p = plan_takeoff(d, h, robot=R, e_start=20.0, catch_band=band, band_search=False)
    q = plan_takeoff(d, h, robot=R, e_start=20.0)
    assert (p.coeffs, p.e_pump) == (q.coeffs, q.e_pump) and p.catch_band == pytest.approx(list(band))
    d, h = outside[0]
    p = plan_takeoff(d, h, robot=R, e_start=20.0, catch_band=band, band_search=False)
    q = plan_takeoff(d, h, robot=R, e_start=20.0)
    assert p.catch_band == pytest.approx(list(band)) and p.robust and p.search == "table"
    in_band = lambda cs: (cs.energy <= band[1] + 0.01 and cs.dtheta1 >= band[2] - 0.01   # noqa: E731
                          and abs(cs.dtheta2) <= catch.CATCH_ARM_RATE + 0.01)
    assert in_band(catch.after_plan(R, p.to_json())) and not in_band(catch.after_plan(R, q.to_json()))
