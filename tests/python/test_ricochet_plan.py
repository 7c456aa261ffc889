"""The take-off on the way (ricochet.plan.ricochet, issue 13): a leap planned from the swing the previous catch
leaves starts its table at the catch, flies from that state in the reduced model, carries a fallback that flies from
a back extreme, is flagged in its container, and refuses starts it cannot take off from with a reason."""
import math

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
                                       ((2.5, -0.5), (4.0, 0.5)), ((3.0, 0.5), (2.5, -0.5))])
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
    plans, blobs, failure, fallbacks = plan_course(course, 1, lambda s: None)
    assert failure is None and len(plans) == 3
    assert plans[0].get("start") is None and fallbacks[0] is None   # from rest
    ew = catch.wrap_energy(ROBOT)
    on_the_way = 0
    for prev, p, blob, fb in zip(plans, plans[1:], blobs[1:], fallbacks[1:]):
        cs = catch.after_plan(ROBOT, prev)
        flags = container.decode(blob)["flags"]
        if p.get("start") is not None:
            on_the_way += 1
            assert cs.energy < ew and p["start"] == pytest.approx(list(cs.state()))
            assert flags & container.FLAG_ON_THE_WAY and fb is not None
            assert container.decode(fb[1])["flags"] == container.FLAG_C1   # its fallback: from a back extreme
        else:
            assert not flags & container.FLAG_ON_THE_WAY and fb is None
    assert on_the_way >= 1
    # --no-ricochet: every leap from a back extreme
    plans2, blobs2, _, fbs2 = plan_course(course, 1, lambda s: None, ricochet=False)
    assert all(p.get("start") is None for p in plans2) and fbs2 == [None] * 3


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
