"""The planner: fminsearch faithfulness, the paper's example, e = 0 across courses, the default criterion and
limits, infeasible courses, and an independent rigid-body flight of every kind of plan onto bar B."""
import math
from dataclasses import replace

import numpy as np
import pytest

from ricochet.plan import ncp, profiles
from ricochet.plan.fminsearch import fminsearch
from rigid_flight import Chain, fly

COURSES = [(d, h) for d in (2.5, 3.0, 4.0, 5.5, 7.0, 8.0) for h in (-0.5, 0.0, 0.5)]


def rosen(x):
    return 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2


@pytest.mark.parametrize("opts,iters,evals", [({}, 85, 159), ({"tol_x": 1e-2}, 70, 130),
                                              ({"tol_fun": 1e-10}, 90, 168), ({"max_iter": 10}, 10, 21),
                                              ({"max_fun_evals": 10}, 5, 11)])
def test_fminsearch_matches_matlab_counts(opts, iters, evals):
    """Counts MATLAB's fminsearch reports on Rosenbrock from [-1.2, 1] (also recorded in Scilab's test suite for
    its MATLAB-compatible fminsearch)."""
    res = fminsearch(rosen, [-1.2, 1.0], **opts)
    assert (res.iterations, res.func_count) == (iters, evals)
    assert res.exitflag == (0 if "max_iter" in opts or "max_fun_evals" in opts else 1)
    if not opts:
        assert np.allclose(res.x, [1.000022021783570, 1.000042219751772], atol=1e-12)
        assert res.fval == pytest.approx(8.1777e-10, rel=1e-4)


def test_fminsearch_banana_demo_and_zero_start():
    res = fminsearch(rosen, [-1.9, 2.0])           # MATLAB's banana demo: 114 iterations, 210 evaluations
    assert (res.iterations, res.func_count) == (114, 210)
    res = fminsearch(lambda x: (x[0] - 1) ** 2 + (x[1] + 2) ** 2, [0.0, 0.0], record=True)
    assert res.path[0][2] == "initial simplex" and np.allclose(res.x, [1, -2], atol=1e-3)


def test_section_iva_example_in_fold_mode(robot):
    p = ncp.plan(2.5, -0.5, beta0=math.pi / 4, k=0.5, b=0.0, mode="fold", robot=robot)
    assert abs(p.theta_c0 - 0.7823) < 2e-3 and abs(p.theta_cf - 0.8393) < 2e-3
    assert abs(p.v0 - 2.7087) < 2e-3 and abs(p.tf - 0.5579) < 2e-3
    assert abs(p.e) < 1e-12
    # the printed point itself is 4.4 mrad off the family (ncp-math.md)
    o = ncp.residual(2.5, -0.5, 0.7823, 0.8393, math.pi / 4, 0.5, 0.0, "half_sine", robot=robot)
    assert float(o["e"]) == pytest.approx(0.0044, abs=2e-4)
    # at the fold, e is stationary in theta_cf: neighbours on both sides have the same sign
    for dcf in (-0.02, 0.02):
        q = ncp.residual(2.5, -0.5, p.theta_c0, p.theta_cf + dcf, math.pi / 4, 0.5, 0.0, "half_sine", robot=robot)
        assert abs(float(q["e"])) < 1e-3


def test_residual_does_not_depend_on_h(robot):
    a = ncp.residual(4.0, -0.5, 0.95, 0.7, robot=robot)["e"]
    b = ncp.residual(4.0, 0.5, 0.95, 0.7, robot=robot)["e"]
    assert float(a) == pytest.approx(float(b), abs=1e-14)


@pytest.mark.parametrize("d,h", COURSES)
def test_paper_mode_reaches_the_family(d, h, robot):
    p = ncp.plan(d, h, mode="paper", robot=robot)
    assert abs(p.e) < 1e-4 and p.profile == "half_sine" and p.turns == 0
    assert p.to_dict()["theta_c0"] == p.theta_c0


@pytest.mark.parametrize("d,h", COURSES)
def test_default_mode_is_exact_and_within_limits(d, h, robot):
    p = ncp.plan(d, h, robot=robot)
    assert abs(p.e) < 1e-9 and p.profile == "c1"
    lo, hi, rate_s = profiles.extrema("c1", p.theta20, p.theta2f, p.dtheta20 * p.tf, n=2001)
    assert max(-lo, hi) <= robot.theta2_max + 1e-9
    assert rate_s / p.tf <= robot.rate_max + 1e-6 and abs(p.dtheta20) <= robot.rate_max
    assert all(math.isfinite(v) for v in p.to_dict().values() if isinstance(v, float))


@pytest.mark.parametrize("d,h", [(2.5, -0.5), (4.0, 0.0), (6.0, 0.3), (8.0, 0.5)])
def test_default_mode_picks_the_least_energy_member(d, h, robot):
    """Brute force: every family member on a fine theta_cf grid (all turns), feasible ones only."""
    p = ncp.plan(d, h, robot=robot)
    th10 = np.linspace(-1.45, 1.55, 3001)
    xs, cfs, ns = [], [], []
    for thcf in np.linspace(-1.5, 1.5, 121):
        e0 = ncp.residual(d, h, None, thcf, robot=robot, profile="c1", theta10=th10)["e"]
        for n in ncp.TURNS:
            e = e0 - 2 * math.pi * n
            i = np.nonzero(np.isfinite(e[:-1]) & np.isfinite(e[1:]) & (np.sign(e[:-1]) != np.sign(e[1:]))
                           & (np.abs(e[:-1]) < 0.5))[0]
            xs.append(th10[i] - e[i] * (th10[i + 1] - th10[i]) / (e[i + 1] - e[i]))
            cfs.append(np.full(i.size, thcf))
            ns.append(np.full(i.size, n))
    x, cf, n = np.concatenate(xs), np.concatenate(cfs), np.concatenate(ns)
    s = ncp._shape(robot, d, x, cf, math.pi / 4, 0.5, 0.0, "c1")
    kin = ncp._kinematics(robot, s, h, math.pi / 4)
    ok = ncp._limits_ok(robot, "c1", s, kin, n)
    assert ok.any()
    best = float(np.min(kin["E"][ok]))
    assert p.e_pump <= best + 0.02 * abs(best)


def test_plan_grid_matches_plan(robot):
    ds, hs = np.linspace(2.5, 8, 4), np.linspace(-0.5, 0.5, 3)
    g = ncp.plan_grid(ds, hs, robot=robot)
    assert g.shape == (4, 3)
    for i, d in enumerate(ds):
        for j, h in enumerate(hs):
            p = ncp.plan(float(d), float(h), robot=robot)
            assert g[i, j].theta_c0 == pytest.approx(p.theta_c0, abs=1e-12)


@pytest.mark.parametrize("kw,words", [
    (dict(d=9.9, h=0.0), "joint limit"),
    (dict(d=5.0, h=0.0, mode="fold"), "no fold"),
    (dict(d=3.0, h=0.0, beta0=1.7), "beta0"),
    (dict(d=-1.0, h=0.0), "ahead"),
    (dict(d=float("nan"), h=0.0), "finite"),
    (dict(d=3.0, h=0.0, mode="magic"), "mode"),
    (dict(d=0.4, h=3.0, mode="paper"), "paper mode"),
])
def test_infeasible_courses_say_why(kw, words, robot):
    with pytest.raises(ncp.Infeasible) as ei:
        ncp.plan(robot=robot, **kw)
    assert words in ei.value.reason and "\n" not in ei.value.reason


def _fly_plans(robot, plans, steps=3000):
    """Fly every plan from its pinned release state with its own profile in the rigid-body model; return the
    distance of gripper 2 from bar B at tf, and the drift of H and of the CoM velocity."""
    ch = Chain(robot)
    cols = lambda name: np.array([getattr(p, name) for p in plans])
    th10, th20, d1, d2, tf, th2f = (cols(n) for n in ("theta10", "theta20", "dtheta10", "dtheta20", "tf", "theta2f"))
    c1 = np.array([p.profile == "c1" for p in plans])
    x0 = ch.release_state(th10, th20, d1, d2)
    start_rate = np.where(c1, d2, 0.0)
    x0 = ch.impulse(x0, th20, d2, start_rate)        # half-sine: the hidden impulse at release
    P0, H0 = ch.momentum(x0, th20, start_rate)

    def prof(s):
        a = profiles.evaluate("c1", s, tf, th20, th2f, d2)
        b = profiles.evaluate("half_sine", s, tf, th20, th2f, d2)
        return tuple(np.where(c1, u, v) for u, v in zip(a, b))

    x, th2 = fly(robot, prof, tf, x0, steps)
    _, _, g2, _ = ch.points(x, th2)
    P1, H1 = ch.momentum(x, th2, prof(1.0)[1])
    miss = np.hypot(g2[:, 0] - cols("d"), g2[:, 1] - cols("h"))
    return miss, H0, H1, P0, P1


def test_rigid_body_flights_land_on_bar_b(robot):
    plans = [ncp.plan(2.5, -0.5, mode="fold", robot=robot), ncp.plan(3.0, 0.2, mode="fold", robot=robot), ncp.plan(3.2, -0.4, mode="fold", robot=robot),
             ncp.plan(2.5, -0.5, mode="fold", robot=robot, profile="c1")]
    plans += [ncp.plan(d, h, robot=robot) for d, h in COURSES[::2]]
    plans += [ncp.plan(d, h, mode="paper", robot=robot) for d, h in COURSES[1::4]]
    plans += [ncp.plan(4.0, 0.1, robot=robot, profile="half_sine")]
    miss, H0, H1, P0, P1 = _fly_plans(robot, plans)
    assert np.all(miss < 1e-4), [(p.mode, p.d, p.h, m) for p, m in zip(plans, miss)]
    # the integration conserves H about the CoM and the planner's H0 is the physical one (through the impulse)
    assert np.allclose(H0, [p.H0 for p in plans], atol=1e-10) and np.allclose(H1, H0, atol=1e-8)
    vx = np.array([p.v0 * math.cos(p.beta0) for p in plans])
    assert np.allclose(P0[:, 0] / robot.M, vx, atol=1e-10) and np.allclose(P1[:, 0], P0[:, 0], atol=1e-8)


def test_half_sine_without_the_impulse_misses(robot):
    """Taking H0 with theta2' = 0 at release instead (no impulse, rigid release rates) misses bar B by cm."""
    p = ncp.plan(2.5, -0.5, mode="fold", robot=robot)
    q = replace(p, dtheta20=0.0)
    miss, *_ = _fly_plans(robot, [q], steps=1500)
    assert miss[0] > 0.01


def test_unequal_link_robot_plans_and_flies(unequal):
    plans = [ncp.plan(3.0, 0.0, robot=unequal), ncp.plan(5.0, -0.3, robot=unequal),
             ncp.plan(3.0, 0.0, mode="paper", robot=unequal)]
    assert all(abs(p.e) < 1e-4 for p in plans)
    miss, *_ = _fly_plans(unequal, plans)
    assert np.all(miss < 1e-4), miss


@pytest.mark.parametrize("rob,kw", [("robot", {}), ("robot", {"profile": "half_sine"}), ("unequal", {}),
                                    ("robot", {"beta0": 0.9, "k": 0.35, "b": 0.1})])
def test_one_course_fast_path_matches_plan_grid(rob, kw, request, monkeypatch):
    """plan() solves one course on floats (ncp._default_one); plan_grid is the vectorised path. On random courses
    (feasible and not) both give the same member: every field to rounding, the same turns, the same reasons."""
    r = request.getfixturevalue(rob)
    rng = np.random.default_rng(11)
    ds, hs = rng.uniform(1.5, 10.0, 7), rng.uniform(-0.8, 0.8, 5)
    g = ncp.plan_grid(ds, hs, robot=r, **kw)
    slow = []
    real_row = ncp._default_row
    monkeypatch.setattr(ncp, "_default_row", lambda *a, **k: slow.append(a[2]) or real_row(*a, **k))
    found = 0
    for i, d in enumerate(ds):
        for j, h in enumerate(hs):
            try:
                p = ncp.plan(float(d), float(h), robot=r, **kw)
            except ncp.Infeasible as ex:
                assert isinstance(g[i, j], ncp.Infeasible) and g[i, j].reason == ex.reason
                continue
            q = g[i, j]
            assert isinstance(q, ncp.Plan), q
            a, b = p.to_dict(), q.to_dict()
            assert {k: v for k, v in a.items() if not isinstance(v, float)} == \
                   {k: v for k, v in b.items() if not isinstance(v, float)}
            for k, v in a.items():
                if isinstance(v, float):
                    assert v == pytest.approx(b[k], rel=1e-11, abs=1e-12), k
            assert abs(p.e) < 1e-9
            found += 1
    assert found >= 10
    # the fast path really ran: the vectorised row is only its fallback for courses without a plan
    assert len(slow) < len(ds) * len(hs) - found + 1


def test_windowed_grid_keeps_every_cell_that_can_bracket(robot, unequal):
    """_grid_e(window) skips rows whose e provably lies outside the window (tau's bounds): the cells inside the
    window, and their e, are those of the full grid."""
    lo, hi = -3 * math.pi - 1e-6, 5 * math.pi + 1e-6
    for r, (beta0, k, b) in ((robot, (math.pi / 4, 0.5, 0.0)), (unequal, (0.6, 0.3, 0.2)), (robot, (1.1, 0.8, -0.2))):
        for d in np.linspace(0.8, 11.0, 40):
            e1, ok1 = ncp._grid_e(r, d, beta0, k, b, "c1")
            e2, ok2 = ncp._grid_e(r, d, beta0, k, b, "c1", (lo, hi))
            m1, m2 = ok1 & (e1 > lo) & (e1 < hi), ok2 & (e2 > lo) & (e2 < hi)
            assert np.array_equal(m1, m2) and np.array_equal(e1[m1], e2[m1])
            assert (~np.isfinite(e2)).sum() >= (~np.isfinite(e1)).sum()
