"""The catch impact (tools/ricochet/plan/catch.py): the state and swing energy on bar B just after gripper 2 grips
it, checked against the plastic-impact projection of leapsim, the two momentum balances through model.py, the
firmware's energy formula in the swapped frame, and a real plan's flight end. (The comparison with the ODE SIL is
tests/sil/test_catch_sil.py.)"""
import dataclasses
import math

import numpy as np
import pytest

from ricochet.params import load
from ricochet.plan import catch, leapsim, model as rmodel

R = load()
RNG = np.random.default_rng(13)
STATES = [tuple(v) for v in np.column_stack([RNG.uniform(-math.pi, math.pi, 12), RNG.uniform(-2.6, 2.6, 12),
                                             RNG.uniform(-12, 12, 12), RNG.uniform(-20, 20, 12),
                                             RNG.uniform(-8, 8, 12), RNG.uniform(-8, 8, 12)])]
UNEQUAL = dataclasses.replace(R, **rmodel.GOLDEN_UNEQUAL)


def _cross(a, b):
    return float(a[0] * b[1] - a[1] * b[0])


@pytest.mark.parametrize("robot", [R, UNEQUAL], ids=["table1", "unequal"])
def test_the_impact_is_the_plastic_projection_and_keeps_both_momenta(robot):
    m = leapsim.Model(robot)
    rs = robot.swapped()
    for th1, th2, w1, w2, vx, vy in STATES:
        c = catch.impact(robot, th1, th2, w1, w2, vx, vy)
        e, speed = leapsim.catch_impact(m, th1, th2, w1, w2, vx, vy)
        assert c.energy == pytest.approx(e, rel=1e-9, abs=1e-9)
        assert c.tip_speed == pytest.approx(speed, rel=1e-12)
        # momentum about bar B (gripper 2), before (free chain, via model.py) and after (pinned, swapped frame)
        p = rmodel.points(robot, th1, th2)
        com_b = p["com"] - p["g2"]
        L_before = float(rmodel.angular_momentum(robot, th2, w1, w2)) + robot.M * (com_b[0] * vy - com_b[1] * vx)
        com_a = rmodel.com(rs, c.theta1, c.theta2)
        v_a = rmodel.com_velocity(rs, *c.state())
        L_after = float(rmodel.angular_momentum(rs, c.theta2, c.dtheta1, c.dtheta2)) + \
            robot.M * (com_a[0] * v_a[1] - com_a[1] * v_a[0])
        assert L_after == pytest.approx(L_before, rel=1e-9, abs=1e-9)
        # the posture does not move in the impact: gripper 1 seen from bar B is where it was
        g1_after = rmodel.points(rs, c.theta1, c.theta2)["g2"]
        assert np.allclose(g1_after, p["g1"] - p["g2"], atol=1e-12)
        # the link that does not hold the bar (link 1) keeps its momentum about the shoulder's point: its CoM
        # velocity by differentiating model.py's positions along the rates, before (plus gripper 1's velocity,
        # which gives the CoM its velocity) and after (gripper 2 pinned; link 1 is the swapped frame's link 2)
        def velocities(rb, q1, q2, r1, r2, eps=1e-6):
            a, b = rmodel.points(rb, q1 + eps * r1, q2 + eps * r2), rmodel.points(rb, q1 - eps * r1, q2 - eps * r2)
            return {k: (a[k] - b[k]) / (2 * eps) for k in a}
        vb = velocities(robot, th1, th2, w1, w2)
        vg1 = np.array([vx, vy]) - vb["com"]
        L_sh_before = robot.I1 * w1 + robot.m1 * _cross(p["c1"] - p["shoulder"], vb["c1"] + vg1)
        pa = rmodel.points(rs, c.theta1, c.theta2)
        va = velocities(rs, *c.state())
        L_sh_after = rs.I2 * (c.dtheta1 + c.dtheta2) + rs.m2 * _cross(pa["c2"] - pa["shoulder"], va["c2"])
        assert L_sh_after == pytest.approx(L_sh_before, rel=1e-6, abs=1e-7)
        # a plastic impact only takes energy
        assert c.energy_lost >= -1e-9


def test_the_state_is_in_the_firmware_frame_with_its_energy():
    # phase.c takes the rates after a catch in the new holding frame: theta1_B = theta1 + theta2 + pi,
    # theta2_B = -theta2 (to_model/calibrate_imu); its swing energy is rc_model_energy of the swapped model:
    # ke + g (P (1 - cos th1) + Q (1 - cos(th1 + th2))) with P, Q of the swapped links
    rs = R.swapped()
    for th1, th2, w1, w2, vx, vy in STATES[:5]:
        c = catch.impact(R, th1, th2, w1, w2, vx, vy)
        assert math.cos(c.theta1) == pytest.approx(math.cos(th1 + th2 + math.pi), abs=1e-12)
        assert math.sin(c.theta1) == pytest.approx(math.sin(th1 + th2 + math.pi), abs=1e-12)
        assert c.theta2 == pytest.approx(math.atan2(math.sin(-th2), math.cos(-th2)), abs=1e-12)
        w1_, w2_ = c.dtheta1, c.dtheta2
        d11 = rs.I1 + rs.m1 * rs.lc1 ** 2 + rs.m2 * rs.l1 ** 2 + rs.I2 + rs.m2 * rs.lc2 ** 2 + \
            2 * rs.m2 * rs.l1 * rs.lc2 * math.cos(c.theta2)
        d12 = rs.I2 + rs.m2 * rs.lc2 ** 2 + rs.m2 * rs.l1 * rs.lc2 * math.cos(c.theta2)
        d22 = rs.I2 + rs.m2 * rs.lc2 ** 2
        P, Q = rs.m1 * rs.lc1 + rs.m2 * rs.l1, rs.m2 * rs.lc2
        e = 0.5 * (d11 * w1_ ** 2 + 2 * d12 * w1_ * w2_ + d22 * w2_ ** 2) + \
            rs.g * (P * (1 - math.cos(c.theta1)) + Q * (1 - math.cos(c.theta1 + c.theta2)))
        assert c.energy == pytest.approx(e, rel=1e-9)


def test_a_tip_at_rest_loses_nothing():
    # a state of the robot swinging from bar B, seen from bar A's frame as a free chain whose gripper 2 is still:
    # the impact changes nothing
    rs = R.swapped()
    for t1, t2, d1, d2 in [(0.4, -0.7, 2.0, -3.0), (-1.2, 1.9, -4.0, 6.0), (2.9, 0.3, 0.5, 0.0)]:
        th1, th2, w1, w2 = t1 + t2 + math.pi, -t2, d1 + d2, -d2   # the inverse of the swap (an involution)
        vcx, vcy = rmodel.com_velocity(rs, t1, t2, d1, d2)
        c = catch.impact(R, th1, th2, w1, w2, float(vcx), float(vcy))
        assert c.tip_speed == pytest.approx(0.0, abs=1e-12)
        assert c.state() == pytest.approx((math.atan2(math.sin(t1), math.cos(t1)), t2, d1, d2), abs=1e-9)
        assert c.energy_lost == pytest.approx(0.0, abs=1e-9)


def test_a_plans_catch_from_its_flight_end():
    from ricochet.plan.takeoff import plan_takeoff
    p = plan_takeoff(4.0, 0.0, robot=R)
    c = catch.after_plan(R, p)
    assert c.energy == pytest.approx(p.catch_energy, rel=1e-9)     # the plan's own figure is this one
    assert c.tip_speed == pytest.approx(p.catch_speed, rel=1e-9)
    # the flight end it starts from: H0 kept, theta2' = 0, gripper 2 on bar B at tf on the release's CoM parabola,
    # and the same impact by leapsim's projection
    th1f, th2f, w1, w2, vx, vy = catch.flight_end_state(R, p)
    assert float(rmodel.angular_momentum(R, th2f, w1, w2)) == pytest.approx(p.H0, rel=1e-12) and w2 == 0.0
    m = leapsim.Model(R)
    xc0, yc0 = m.com(p.theta10, p.theta20)
    vx0, vy0 = m.com_velocity(p.theta10, p.theta20, p.dtheta10, p.dtheta20)
    assert (vx, vy) == pytest.approx((vx0, vy0 - R.g * p.tf), abs=1e-12)
    tip = m.tip2(xc0 + vx0 * p.tf, yc0 + vy0 * p.tf - 0.5 * R.g * p.tf ** 2, th1f, th2f)
    assert tip == pytest.approx((p.d, p.h), abs=1e-9)
    assert c.energy == pytest.approx(leapsim.catch_impact(m, th1f, th2f, w1, w2, vx, vy)[0], rel=1e-9)
    # the catch takes a part of the flying robot's energy
    assert 0 < c.energy < c.energy_before
    with pytest.raises(ValueError, match="finished plan"):
        catch.after_plan(R, dict(p.fields(), tf=float("nan")))
    with pytest.raises(ValueError, match="finite"):
        catch.impact(R, 0.0, 0.0, float("inf"), 0.0, 0.0, 0.0)


@pytest.mark.parametrize("robot", [R, UNEQUAL], ids=["table1", "unequal"])
def test_the_planners_vectorised_catch_is_the_impact(robot):
    # leapsim.catch_arrays is what the planner's catch-band rows evaluate, batched: the same state as catch.impact
    m = leapsim.Model(robot)
    S = np.array(STATES)
    e, w1, w2 = leapsim.catch_arrays(m, *S.T)
    for j, st in enumerate(STATES):
        c = catch.impact(robot, *st)
        assert (e[j], w1[j], w2[j]) == pytest.approx((c.energy, c.dtheta1, c.dtheta2), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("band, why", [((1.0, 2.0), "three numbers"), (("a", 2.0, 1.0), "three numbers"),
                                       ((0.0, float("nan"), 1.0), "finite"), ((5.0, 4.0, 1.0), "e_lo < e_hi"),
                                       ((-1.0, 4.0, 1.0), "e_lo < e_hi"), ((0.0, 4.0, 0.0), "w_min")])
def test_a_bad_catch_band_is_refused_with_its_reason(band, why):
    with pytest.raises(ValueError, match=why):
        catch.check_band(band)


def test_the_band_before_a_leap_is_below_going_over_the_bar():
    e_lo, e_hi, w_min = catch.band_before(R)
    assert e_lo == 0.0 and e_hi == pytest.approx(catch.CATCH_WRAP_FRAC * catch.wrap_energy(R))
    assert e_hi < catch.wrap_energy(R) and w_min > 1.0
