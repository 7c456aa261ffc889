"""ricochet.params.from_identified / swapped: the robot an identification's base parameters stand for, on the host
(the traverse plans for it), as the firmware's rc_ident_robot builds it (tests/sil/test_estimates.py checks the two
agree on the SIL's summary)."""
import dataclasses

import pytest

from ricochet.params import from_identified, load, swapped

R = load()


def base(r):
    C = r.I2 + r.m2 * r.lc2 ** 2
    return r.I1 + r.m1 * r.lc1 ** 2 + r.m2 * r.l1 ** 2 + C, C, r.P, r.Q


def test_the_beliefs_own_base_parameters_give_the_belief():
    r = from_identified(R, *base(R))
    for f in ("m1", "m2", "lc1", "lc2", "I1", "I2"):
        assert getattr(r, f) == pytest.approx(getattr(R, f), rel=1e-12)


def test_a_plant_off_the_belief_keeps_its_base_parameters():
    # link a heavier towards the shoulder, link b's inertia off: the hanging dynamics (A, C, P, Q) are what the
    # identification sees; the robot built from them (with the belief's m2) has the same ones
    plant = dataclasses.replace(R, m1=1.04, m2=0.97, lc1=0.53, lc2=0.48, I1=0.09, I2=0.075)
    r = from_identified(R, *base(plant))
    assert base(r) == pytest.approx(base(plant), rel=1e-12)
    assert r.m2 == R.m2 and r.M == pytest.approx(R.M)


def test_swapped_hangs_from_the_other_gripper():
    plant = from_identified(R, *base(dataclasses.replace(R, lc1=0.53, I1=0.09)))
    s = swapped(plant)
    assert (s.m1, s.m2, s.I1, s.I2) == (plant.m2, plant.m1, plant.I2, plant.I1)
    assert s.lc1 == pytest.approx(plant.l2 - plant.lc2) and s.lc2 == pytest.approx(plant.l1 - plant.lc1)
    assert dataclasses.astuple(swapped(s)) == pytest.approx(dataclasses.astuple(plant))
    # the CoM's place along the robot does not depend on which gripper holds: its distance from gripper 2 is the
    # robot.s length less its distance from gripper 1
    com1 = (plant.P + plant.Q) / plant.M   # straight: m1 lc1 + m2 (l1 + lc2) over M
    com2 = (s.P + s.Q) / s.M
    assert com1 + com2 == pytest.approx(plant.l1 + plant.l2)


def test_a_non_physical_estimate_is_refused():
    A, C, P, Q = base(R)
    with pytest.raises(ValueError, match="not a physical robot"):
        from_identified(R, A, 10.0, P, Q)   # C > A: a negative link-1 inertia
