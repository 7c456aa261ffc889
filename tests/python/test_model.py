"""The model against direct sums over the links and finite differences, for TABLE I and an unequal-link robot."""
import json
import math

import numpy as np
import pytest

from ricochet.plan import model
from conftest import REPO

rng = np.random.default_rng(7)
N = 200
TH1, TH2 = rng.uniform(-3, 3, N), rng.uniform(-2.7, 2.7, N)
W1, W2 = rng.uniform(-15, 15, N), rng.uniform(-25, 25, N)


def robots(robot, unequal):
    return [robot, unequal]


def test_table1_coefficients(robot):
    c = model.momentum_coeffs(robot)
    assert np.allclose(c, [0.5, 0.8333333333, 0.5, 0.4166666667, 0.25], atol=1e-9)
    assert robot.P == 1.5 and robot.Q == 0.5 and robot.M == 2.0


@pytest.mark.parametrize("which", ["robot", "unequal"])
def test_angular_momentum_formula_equals_direct_sum(which, request):
    r = request.getfixturevalue(which)
    direct = model.angular_momentum_direct(r, TH1, TH2, W1, W2)
    # about the CoM it does not matter whether gripper 1 is pinned or moving
    moving = model.angular_momentum_direct(r, TH1, TH2, W1, W2, base_vel=(3.0, -1.5))
    formula = model.angular_momentum(r, TH2, W1, W2)
    assert np.allclose(formula, direct, rtol=1e-12, atol=1e-12)
    assert np.allclose(moving, direct, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("which", ["robot", "unequal"])
def test_com_geometry(which, request):
    r = request.getfixturevalue(which)
    p = model.points(r, TH1, TH2)
    c = model.com(r, TH1, TH2)
    assert np.allclose(c, p["com"], atol=1e-14)
    assert np.allclose(np.hypot(c[:, 0], c[:, 1]), model.lc_of(r, TH2), atol=1e-14)
    ang = np.arctan2(c[:, 0], -c[:, 1])  # from the downward vertical, CCW
    assert np.allclose(np.angle(np.exp(1j * (model.theta_c(r, TH1, TH2) - ang))), 0, atol=1e-12)
    assert np.allclose(model.th2_of_lc(r, model.lc_of(r, TH2)), np.abs(TH2), atol=1e-7)
    assert np.allclose(np.hypot(*(p["g2"] - p["shoulder"]).T), r.l2)


@pytest.mark.parametrize("which", ["robot", "unequal"])
def test_jacobian_and_release_rates(which, request):
    r = request.getfixturevalue(which)
    h = 1e-6
    J = model.com_jacobian(r, TH1, TH2)
    fd1 = (model.com(r, TH1 + h, TH2) - model.com(r, TH1 - h, TH2)) / (2 * h)
    fd2 = (model.com(r, TH1, TH2 + h) - model.com(r, TH1, TH2 - h)) / (2 * h)
    assert np.allclose(J[..., 0], fd1, atol=1e-8) and np.allclose(J[..., 1], fd2, atol=1e-8)
    v = model.com_velocity(r, TH1, TH2, W1, W2)
    speed, beta = np.hypot(v[:, 0], v[:, 1]), np.arctan2(v[:, 1], v[:, 0])
    d1, d2 = model.release_rates(r, TH1, TH2, speed, beta)
    ok = np.abs(np.sin(TH2)) > 0.05
    assert np.allclose(d1[ok], W1[ok], rtol=1e-8, atol=1e-8) and np.allclose(d2[ok], W2[ok], rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("which", ["robot", "unequal"])
def test_energy_formula_equals_direct_sum(which, request):
    r = request.getfixturevalue(which)
    assert np.allclose(model.energy(r, TH1, TH2, W1, W2), model.energy_direct(r, TH1, TH2, W1, W2), rtol=1e-12)
    assert model.energy(r, 0, 0, 0, 0) == pytest.approx(model.energy_rest(r))


@pytest.mark.parametrize("which", ["robot", "unequal"])
def test_free_flight_rate_conserves_momentum_and_path_term(which, request):
    r = request.getfixturevalue(which)
    w1 = model.flight_dtheta1(r, 1.7, TH2, W2)
    assert np.allclose(model.angular_momentum(r, TH2, w1, W2), 1.7, atol=1e-12)
    _, c2, c3, c4, c5 = model.momentum_coeffs(r)
    x = np.linspace(-0.4, 2.1, 200001)
    num = np.trapezoid((c4 + c5 * np.cos(x)) / (c2 + c3 * np.cos(x)), x)
    assert model.path_term(r, -0.4, 2.1) == pytest.approx(num, abs=1e-9)


@pytest.mark.parametrize("which", ["robot", "unequal"])
def test_landing_posture_puts_gripper2_on_the_bar_line(which, request):
    """Gripper 2 -> CoM has length l_cf and direction u(-theta_cf); the shoulder angle is mirrored (theta2f < 0)."""
    r = request.getfixturevalue(which)
    thcf = np.linspace(-1.2, 1.4, 27)
    th1f, th2f, lcf, ok = model.landing_posture(r, thcf, 0.5, 0.0)
    assert ok.all()
    p = model.points(r, th1f, th2f)
    v = p["com"] - p["g2"]
    assert np.allclose(np.hypot(v[:, 0], v[:, 1]), lcf, atol=1e-12)
    assert np.allclose(v / lcf[:, None], np.stack([-np.sin(thcf), -np.cos(thcf)], -1), atol=1e-12)
    assert np.all(th2f * thcf <= 1e-15)


def test_natural_posture_inverts_theta_c(unequal):
    thc = np.linspace(-1.4, 1.5, 50)
    th1, th2, lc, ok = model.natural_posture(unequal, thc, 0.5, 0.1)
    assert ok.all() and np.allclose(model.theta_c(unequal, th1, th2), thc, atol=1e-13)
    assert np.allclose(th2, 0.5 * th1 + 0.1)


def test_golden_model_file_matches_the_model(robot):
    doc = json.loads((REPO / "tests/golden/model_v1.json").read_text())
    assert "_doc" in doc and doc["version"] == 1
    fresh = model.golden_doc(robot)
    assert set(doc["robots"]) == {"table1", "unequal"}
    for name, entry in doc["robots"].items():
        assert len(entry["states"]) >= 10
        assert np.allclose(entry["c"], fresh["robots"][name]["c"], rtol=1e-14)
        for got, want in zip(entry["states"], fresh["robots"][name]["states"]):
            for key in ("com", "l_c", "theta_c", "H", "v_com", "energy"):
                assert np.allclose(got[key], want[key], rtol=1e-13, atol=1e-13), (name, key)
    u = doc["robots"]["unequal"]["robot"]
    assert u["m1"] != u["m2"] and u["l1"] != u["l2"]
