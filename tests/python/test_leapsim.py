"""The reduced leap model (tools/ricochet/plan/leapsim.py) against independent checks: energy and work balances,
a time-stepped integration of (1)-(2), the project model (ricochet.plan.model), and misses reported as misses."""
import math

import numpy as np
import pytest

from ricochet.plan import leapsim, model
from ricochet.params import load

R = load()
M = leapsim.Model(R)


def rk4(f, y, dt, n):
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_passive_swing_conserves_energy():
    # (1)-(2) with tau = 0: hang_accel must conserve the energy of ricochet.plan.model (independent formula)
    def f(y):
        a1, a2 = M.hang_accel(*y, 0.0)
        return np.array([y[2], y[3], a1, a2])
    y0 = np.array([0.9, -0.4, 0.3, 1.2])
    y1 = rk4(f, y0, 1e-4, 20000)
    assert abs(M.energy(*y1) - M.energy(*y0)) < 1e-7
    assert abs(M.energy(*y0) - (model.energy(R, *y0) - model.energy_rest(R))) < 1e-12


def test_momentum_and_tip_agree_with_the_project_model():
    rng = np.random.default_rng(1)
    for _ in range(20):
        th1, th2, w1, w2 = rng.uniform(-3, 3, 4)
        assert M.momentum(th2, w1, w2) == pytest.approx(model.angular_momentum_direct(R, th1, th2, w1, w2), abs=1e-12)
        H = (M.k0 + 2 * M.kc * math.cos(th2)) * w1 + (M.m22 + M.kc * math.cos(th2)) * w2
        assert H == pytest.approx(float(M.momentum(th2, w1, w2)), abs=1e-12)
        xc, yc = M.com(th1, th2)
        tx, ty = M.tip2(xc, yc, th1, th2)
        g2 = model.points(R, th1, th2)["g2"]
        assert (tx, ty) == pytest.approx((g2[0], g2[1]), abs=1e-12)


def test_pump_amplitude_holds_the_energy_at_the_back_extreme():
    for k, b in ((0.5, 0.0), (0.3, 0.1), (0.8, -0.2)):
        for e in (2.0, 15.0, 30.0):
            A = M.pump_amplitude(e, k, b)
            assert float(M.energy(-A, b - k * A, 0.0, 0.0)) == pytest.approx(e, abs=1e-9)
    with pytest.raises(ValueError, match="over|holds"):
        M.pump_amplitude(80.0, 0.5, 0.0)


def shaped(th, A):
    """A take-off shape with a whip before release, for the checks below."""
    s = (th + A) / (th[-1] + A)
    phi = 0.5 * th + 1.2 * s ** 2 - 1.9 * s ** 3
    dphi = 0.5 + (2.4 * s - 5.7 * s ** 2) / (th[-1] + A)
    ddphi = (2.4 - 11.4 * s) / (th[-1] + A) ** 2
    return phi, dphi, ddphi


def test_constrained_takeoff_matches_a_time_integration_and_the_work_balance():
    A, th10 = 2.0, 0.8
    th = np.linspace(-A, th10, 4001)
    phi, dphi, ddphi = shaped(th, A)
    w, ddth1, tau, D = leapsim.takeoff_exact(M, th, phi, dphi, ddphi)
    # work of the shoulder torque along theta2 = phi equals the energy gained
    e0 = float(M.energy(-A, phi[0], 0.0, 0.0))
    v = np.sqrt(2 * w)
    e1 = float(M.energy(th10, phi[-1], v[-1], dphi[-1] * v[-1]))
    work = float(np.sum(0.5 * (tau[1:] * dphi[1:] + tau[:-1] * dphi[:-1]) * np.diff(th)))
    assert work == pytest.approx(e1 - e0, rel=1e-4, abs=1e-4)

    # the full (1)-(2) driven by that torque (interpolated in theta1) follows the same swing
    def f(y):
        tq = float(np.interp(y[0], th, tau))
        a1, a2 = M.hang_accel(*y, tq)
        return np.array([y[2], y[3], a1, a2])
    y = np.array([-A, phi[0], 0.0, 0.0])
    dt = 2e-4
    while True:
        yn = rk4(f, y, dt, 1)
        if yn[0] >= th10:
            break
        y = yn
    frac = (th10 - y[0]) / (yn[0] - y[0])
    yr = y + frac * (yn - y)
    assert yr[1] == pytest.approx(phi[-1], abs=2e-3)
    assert yr[2] == pytest.approx(v[-1], rel=2e-3)


def test_flight_torque_does_the_work_of_the_relative_motion():
    # in free flight the shoulder's work equals the change of kinetic energy about the CoM
    tf, th20, th2f, w20, H = 0.9, -1.2, 0.8, -4.0, 2.5
    t = np.linspace(0, tf, 20001)
    th2, dth2, ddth2 = leapsim.c1_profile(t, tf, th20, th2f, w20)
    dth1, _, tau = M.flight_rates(H, th2, dth2, ddth2)
    c = np.cos(th2)
    ke = 0.5 * ((M.k0 + 2 * M.kc * c) * dth1 ** 2 + 2 * (M.m22 + M.kc * c) * dth1 * dth2 + M.m22 * dth2 ** 2)
    p = tau * dth2
    work = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))
    assert work == pytest.approx(ke[-1] - ke[0], abs=1e-6)
    # and H is what flight_rates conserves
    assert np.allclose(M.momentum(th2, dth1, dth2), H, atol=1e-12)


def test_hermite_is_exact_on_cubics():
    x0, x1, n = -1.0, 2.0, 7
    xs = np.linspace(x0, x1, n)
    f = lambda x: 0.3 * x ** 3 - x ** 2 + 2 * x - 1
    df = lambda x: 0.9 * x ** 2 - 2 * x + 2
    for x in (-1.0, -0.37, 0.5, 1.99, 2.0):
        v, dv, ddv = leapsim.hermite(x0, x1, f(xs), df(xs), x)
        assert (v, dv, ddv) == pytest.approx((f(x), df(x), 1.8 * x - 2), abs=1e-12)


def test_solve_flight_lands_gripper_2_on_the_bar_in_an_independent_flight():
    rel = leapsim.Release(0.62, -0.07, 8.25, -10.94)   # a whip release that reaches about 4 m
    d, h = 3.6, 0.0   # three catches: both elbow branches
    from ricochet.plan.takeoff import flight_candidates
    cands = flight_candidates(M, rel, d, h)
    assert len(cands) >= 2, "this release reaches bar B"
    for th2f, tf in cands:
        # RK4 of (6) in time with the CoM parabola, not the planner's quadrature
        H = float(M.momentum(rel.th2, rel.dth1, rel.dth2))
        n = 4000
        dt = tf / n
        th1 = rel.th1
        for i in range(n):
            def r(t):
                a, da, _ = leapsim.c1_profile(t, tf, rel.th2, th2f, rel.dth2)
                return float(M.flight_rates(H, a, da, 0.0)[0])
            t = i * dt
            th1 += dt / 6 * (r(t) + 4 * r(t + dt / 2) + r(t + dt))
        xc0, yc0 = M.com(rel.th1, rel.th2)
        vx, vy = M.com_velocity(*rel.as_tuple())
        x, y = M.tip2(xc0 + vx * tf, yc0 + vy * tf - 0.5 * R.g * tf * tf, th1, th2f)
        assert math.hypot(x - d, y - h) < 1e-6


def _plan(d=4.0, h=0.0):
    from ricochet.plan.takeoff import plan_takeoff
    return plan_takeoff(d, h).fields()


@pytest.fixture(scope="module")
def plan4():
    return _plan()


def test_a_plan_flies_and_reaches_its_planned_release(plan4):
    sim = leapsim.simulate(R, plan4)
    assert sim["caught"] and sim["miss_m"] < 1e-3 and sim["within_limits"]
    rel = np.array(sim["release"])
    planned = np.array([plan4[k] for k in ("theta10", "theta20", "dtheta10", "dtheta20")])
    assert np.max(np.abs(rel - planned)) < 5e-4


def test_a_miss_is_reported_as_a_miss(plan4):
    bad = dict(plan4, tf=plan4["tf"] * 1.05)          # flight table stretched: the tip arrives elsewhere
    sim = leapsim.simulate(R, bad)
    assert not sim["caught"] and sim["miss_m"] > 1e-2 and "misses" in sim["reason"]
    # releasing at the first 1 kHz tick past theta10 without the in-flight correction misses by millimetres..
    late = leapsim.simulate(R, plan4, release="tick")
    assert late["miss_m"] > 1e-3 and not late["caught"]
    # .. and the correction from the reached release state brings it back
    fixed = leapsim.simulate(R, plan4, release="tick", correct=True)
    assert fixed["caught"] and fixed["miss_m"] < 1e-6 and "correction" in fixed


def test_a_stalled_takeoff_is_reported(plan4):
    # the swing starts far too low to reach theta10 (5 % of the pumped energy: at 20 % the whip plan of this course
    # still reaches it, the shoulder's work on the take-off shape adding the rest, and misses bar B instead)
    weak = dict(plan4, e_pump=plan4["e_pump"] * 0.05)
    sim = leapsim.simulate(R, weak)
    assert not sim["caught"] and sim["phase_at_end"] == "takeoff" and "stall" in sim["reason"]


def test_catch_impact_keeps_the_angular_momentum_about_bar_b():
    # Independent of catch_impact's projection: a plastic impact at gripper 2 keeps the momentum about the
    # bar (the impulse acts there) and that of link 1 about the shoulder (no impulsive shoulder torque).
    r = R
    th1, th2, w1, w2, vx, vy = 2.3, -0.8, 4.0, 1.5, 5.0, -2.0
    u = lambda p: np.array([math.sin(p), -math.cos(p)])
    perp = lambda v: np.array([-v[1], v[0]])
    cr = lambda p, v: p[0] * v[1] - p[1] * v[0]
    c1, sh = r.lc1 * u(th1), r.l1 * u(th1)
    c2, tip = sh + r.lc2 * u(th1 + th2), sh + r.l2 * u(th1 + th2)
    # pre-impact velocities: relative to gripper 1, then shifted so the CoM moves at (vx, vy)
    v1r, vshr = w1 * perp(c1), w1 * perp(sh)
    v2r = vshr + (w1 + w2) * perp(c2 - sh)
    vg1 = np.array([vx, vy]) - (r.m1 * v1r + r.m2 * v2r) / r.M
    v1, vsh, v2 = vg1 + v1r, vg1 + vshr, vg1 + v2r
    L_tip = r.I1 * w1 + r.I2 * (w1 + w2) + r.m1 * cr(c1 - tip, v1) + r.m2 * cr(c2 - tip, v2)
    L_sh = r.I1 * w1 + r.m1 * cr(c1 - sh, v1)   # about the point where the shoulder is at the impact

    def post(wa, wb):   # tip at rest, link 2 turning at wa about it, link 1 at wb
        vsh_ = wa * perp(sh - tip)
        v2_ = wa * perp(c2 - tip)
        v1_ = vsh_ + wb * perp(c1 - sh)
        return (r.I2 * wa + r.I1 * wb + r.m2 * cr(c2 - tip, v2_) + r.m1 * cr(c1 - tip, v1_),
                r.I1 * wb + r.m1 * cr(c1 - sh, v1_),
                0.5 * (r.I2 * wa ** 2 + r.I1 * wb ** 2 + r.m2 * v2_ @ v2_ + r.m1 * v1_ @ v1_))
    Amat = np.array([post(1.0, 0.0)[:2], post(0.0, 1.0)[:2]]).T
    wa, wb = np.linalg.solve(Amat, [L_tip, L_sh])
    ke_post = post(wa, wb)[2]
    e_after, speed = leapsim.catch_impact(M, th1, th2, w1, w2, vx, vy)
    pe = leapsim.catch_impact(M, th1, th2, 0.0, 0.0, 0.0, 0.0)[0]
    assert e_after - pe == pytest.approx(ke_post, rel=1e-9)
    assert speed == pytest.approx(float(np.hypot(*(vg1 + w1 * perp(sh) + (w1 + w2) * perp(tip - sh)))), rel=1e-12)
    ke_pre = 0.5 * (r.m1 * v1 @ v1 + r.m2 * v2 @ v2 + r.I1 * w1 ** 2 + r.I2 * (w1 + w2) ** 2)
    assert ke_post < ke_pre
    # hanging straight down from bar B at rest is the zero of the energy on bar B
    assert leapsim.catch_impact(M, math.pi, 0.0, 0.0, 0.0, 0.0, 0.0)[0] == pytest.approx(0.0, abs=1e-12)
