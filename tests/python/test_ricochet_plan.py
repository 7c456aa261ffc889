"""The take-off on the way (ricochet.plan.ricochet, issue 13): a leap planned from the swing the previous catch
leaves starts its table at the catch, flies from that state in the reduced model, carries a fallback that flies from
a back extreme, is flagged in its container, and refuses starts it cannot take off from with a reason."""
import math
from pathlib import Path

import numpy as np
import pytest

from ricochet.can import container
from ricochet.cli.traverse import plan_course
from ricochet.params import load
from ricochet.plan import catch, leapsim
from ricochet.plan.ricochet import MIN_START_RATE, ON_TABLE, plan_ricochet
from ricochet.plan.takeoff import InfeasibleCourse, encode_container, plan_takeoff
from ricochet.sim.sil import Course

ROBOT = load()


def _after(d, h, e_start=0.0):
    """The state the plan of (d, h) from e_start leaves on its new bar."""
    p = plan_takeoff(d, h, robot=ROBOT, e_start=e_start)
    return p, catch.after_plan(ROBOT, p)


@pytest.mark.parametrize("first,nxt", [((2.5, 0.5), (2.5, 0.5)), ((3.0, 0.0), (3.0, 0.5)),
                                       ((2.5, -0.5), (3.5, -0.3)), ((3.0, 0.5), (2.5, -0.5))])
def test_a_leap_takes_off_from_the_swing_its_catch_leaves(first, nxt):
    _, cs = _after(*first)
    assert cs.energy < catch.wrap_energy(ROBOT) and cs.dtheta1 >= MIN_START_RATE
    seed = plan_takeoff(*nxt, robot=ROBOT, e_start=catch.pump_start_level(ROBOT, cs))
    p = plan_ricochet(*nxt, cs.state(), robot=ROBOT, seed=seed, search=False)
    f = p.fields()
    th1, th2, dth1, dth2 = cs.state()
    # the table passes through the catch's posture with its rate ratio (the arm goes on as it moves)
    y, m = np.array(f["to_theta2"]), np.array(f["to_slope"])
    phi, dphi, _ = leapsim.hermite_array(f["theta1_to"], f["theta10"], y, m, np.array([th1 + ON_TABLE]))
    assert phi[0] == pytest.approx(th2, abs=1e-5) and dphi[0] == pytest.approx(dth2 / dth1, abs=1e-4)
    # from that state, ideal tracking of the float32 tables: caught within 1 mm, within the limits
    sim = leapsim.simulate(ROBOT, f, release="exact", start=(th1 + ON_TABLE, dth1))
    assert sim["caught"] and sim["within_limits"], sim
    # and much sooner than from a back extreme
    assert p.takeoff_time_s < 0.6 < seed.takeoff_time_s
    # the fallback's rest start (e_pump) flies too, and the container says which kind of plan it is
    assert math.isfinite(p.e_pump) and 0 < p.e_pump < 0.97 * 37.0
    blob = encode_container(f, plan_id=7)
    assert container.decode(blob)["flags"] == container.FLAG_C1 | container.FLAG_ON_THE_WAY
    assert container.decode(encode_container(seed.fields(), plan_id=8))["flags"] == container.FLAG_C1


@pytest.mark.parametrize("first,nxt", [((2.5, 0.5), (3.5, 0.0)), ((2.5, -0.5), (3.0, 0.5)), ((3.0, 0.0), (2.7, -0.3))])
def test_its_fallback_is_the_same_table_from_a_back_extreme_on_the_pump_constraint(first, nxt):
    # seeded from the warm-start table (the traverse's way), the plan's rest start lies on the pump constraint below
    # the transition: the firmware pumps on theta2 = k theta1 + b to e_pump and takes off at that back extreme, to
    # the same release (so the next leap's plan stands); the pump stops within 0.15 J of its target
    _, cs = _after(*first)
    p = plan_ricochet(*nxt, cs.state(), robot=ROBOT, search=False)
    f = p.fields()
    m = leapsim.Model(ROBOT)
    A = m.pump_amplitude(p.e_pump, p.k, p.b)
    y, sl = np.array(f["to_theta2"]), np.array(f["to_slope"])
    phi, dphi, _ = leapsim.hermite_array(f["theta1_to"], f["theta10"], y, sl, np.array([-A]))
    assert phi[0] == pytest.approx(p.k * -A + p.b, abs=1e-4) and dphi[0] == pytest.approx(p.k, abs=1e-4)
    for de in (-0.15, 0.15):
        sim = leapsim.simulate(ROBOT, dict(f, e_pump=p.e_pump + de), release="tick", correct=True)
        assert sim["caught"] and sim["within_limits"], (de, sim)
    # from rest at e_pump it releases where the plan does: theta1' within 0.5 % (a 0.1 ms step: RK4 at 1 ms loses
    # 0.5 % over the jump of phi'' at the catch angle)
    sim = leapsim.simulate(ROBOT, f, release="exact", dt=1e-4)
    assert sim["caught"] and sim["release"][2] == pytest.approx(p.dtheta10, rel=5e-3), sim


def test_a_plan_whose_fallback_sits_near_a_fold_of_the_catch_is_refused():
    # the default course's leap 2 (4 m, +0.5 m) after leap 1's catch: its plan on the way from the table's seed, from
    # a back extreme, needed an in-flight correction of -0.39 rad with the pump 0.3 J short and had no catch 0.45 J
    # short; under the realistic profile it missed by 25 mm (docs/control.md). Whatever is planned, from each seed
    # and with the take-off planner's seeds, keeps its fallback's correction within the margin, or is refused
    from ricochet.plan.ricochet import FALLBACK_PUMP_ERROR
    _, cs = _after(2.5, -0.5)
    seed = plan_takeoff(4.0, 0.5, robot=ROBOT, e_start=catch.pump_start_level(ROBOT, cs))
    for sd, search in ((None, False), (seed, False), (None, True)):
        try:
            p = plan_ricochet(4.0, 0.5, cs.state(), robot=ROBOT, seed=sd, search=search)
        except InfeasibleCourse as e:
            assert "no take-off on the way" in str(e)
            continue
        for sg in (-1, 1):   # whatever is planned keeps its fallback's correction within the margin
            sim = leapsim.simulate(ROBOT, dict(p.fields(), e_pump=p.e_pump + sg * FALLBACK_PUMP_ERROR),
                                   release="tick", correct=True)
            assert sim["caught"] and abs(sim["correction"]["dtheta2f"]) <= 0.3, sim


def test_starts_it_cannot_take_off_from_are_refused_with_a_reason():
    seed = plan_takeoff(2.5, 0.5, robot=ROBOT)
    with pytest.raises(InfeasibleCourse, match="finite"):
        plan_ricochet(2.5, 0.5, (0.0, float("nan"), 2.0, 0.0), robot=ROBOT, seed=seed)
    with pytest.raises(InfeasibleCourse, match="forwards"):
        plan_ricochet(2.5, 0.5, (-0.5, -0.3, 0.4, 0.0), robot=ROBOT, seed=seed)
    with pytest.raises(InfeasibleCourse, match="forwards"):
        plan_ricochet(2.5, 0.5, (-0.5, -0.3, -2.0, 0.0), robot=ROBOT, seed=seed)
    with pytest.raises(InfeasibleCourse, match="arm"):
        plan_ricochet(2.5, 0.5, (-0.5, -0.3, 2.0, 9.0), robot=ROBOT, seed=seed)


def test_the_course_chain_takes_off_on_the_way_after_catches_below_the_wrap():
    course = Course("ricochet", [(0.0, 0.0), (2.5, 0.5), (5.0, 1.0), (8.0, 1.0)])
    plans, blobs, failure = plan_course(course, 1, lambda s: None)
    assert failure is None and len(plans) == 3
    assert plans[0].get("start") is None   # from rest
    ew = catch.wrap_energy(ROBOT)
    on_the_way = 0
    for prev, p, blob in zip(plans, plans[1:], blobs[1:]):
        cs = catch.after_plan(ROBOT, prev)
        flags = container.decode(blob)["flags"]
        if p.get("start") is not None:
            on_the_way += 1
            assert cs.energy < ew and p["start"] == pytest.approx(list(cs.state()))
            assert flags & container.FLAG_ON_THE_WAY
        else:
            assert not flags & container.FLAG_ON_THE_WAY
    assert on_the_way >= 1
    # --no-ricochet: every leap from a back extreme
    plans2, blobs2, _ = plan_course(course, 1, lambda s: None, ricochet=False)
    assert all(p.get("start") is None for p in plans2)


def test_the_course_chain_with_the_catch_band_leaves_no_landing_before_the_next_leap():
    # a 5 m leap from rest, then 3 m: without the band its catch leaves more than e_wrap (landed first, no take-off
    # on the way); with it the catch keeps the band, and the next leap is planned from its swing
    course = Course("band", [(0.0, 0.0), (5.0, 0.0), (8.0, 0.0)])
    free, _, _ = plan_course(course, 1, lambda s: None, catch_band=False)
    plans, blobs, failure = plan_course(course, 1, lambda s: None, catch_band=True)
    assert failure is None and len(plans) == 2
    band = catch.band_before(ROBOT)
    assert catch.after_plan(ROBOT, free[0]).energy > catch.wrap_energy(ROBOT)
    cs = catch.after_plan(ROBOT, plans[0])
    assert plans[0]["catch_band"] == pytest.approx(list(band)) and cs.energy <= band[1] + 0.01
    assert plans[1]["catch_band"] is None   # the last leap has no next to keep anything for
    assert plans[1]["e_start"] == pytest.approx(cs.energy)
    assert all(container.decode(b)["plan_id"] for b in blobs)


def test_the_takeoff_command_plans_on_the_way_after_a_plan(tmp_path):
    import subprocess
    import sys
    first, second = tmp_path / "a.bin", tmp_path / "b.bin"
    run = lambda *a: subprocess.run([sys.executable, "-m", "ricochet", "takeoff", *a], capture_output=True, text=True)
    assert run("--d", "2.6", "--h", "0", "--out", str(first)).returncode == 0
    p = run("--d", "2.6", "--h", "0", "--plan-id", "27", "--after", str(first), "--out", str(second))
    assert p.returncode == 0, p.stderr
    assert "on the way from the catch's theta1" in p.stdout
    d = container.decode(second.read_bytes())
    assert d["plan_id"] == 27 and d["flags"] == container.FLAG_C1 | container.FLAG_ON_THE_WAY
    bad = run("--d", "2.6", "--h", "0", "--after", str(tmp_path / "none.bin"))
    assert bad.returncode == 2 and "none.bin" in bad.stderr


def test_the_default_course_takes_off_on_the_way_at_leap_2():
    # the default course's leap 2 (4 m, +0.5 m) after leap 1's catch, planned as the traverse plans it: stage 1 on
    # the rows near active ends where stage 2 finds no robust plan, stage 1 on every row (STAGE1_SCREENS) where it
    # does. The demo's take-off on the way
    from ricochet.cli.traverse import _chained
    from ricochet.sim.sil import load_course
    gaps = load_course(Path(__file__).resolve().parents[2] / "sil" / "courses" / "default.json").gaps()[:2]
    plans = [p for _, p, _, _, _ in _chained(gaps)]
    assert plans[1] is not None and plans[1]["start"] is not None and plans[1]["search"] == "ricochet"
