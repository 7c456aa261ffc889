"""Flight profiles: the exact documented formulas, end conditions, rates, quadrature; the take-off table."""
import math

import numpy as np
import pytest

from ricochet.plan import profiles

TF, A, B, W = 0.83, 0.41, -0.37, -6.5


def test_c1_is_exactly_the_documented_formula():
    s = np.linspace(0, 1, 101)
    th2, dth2, _ = profiles.evaluate("c1", s, TF, A, B, W)
    want = A + (B - A) * (1 - np.cos(np.pi * s)) / 2 + W * TF * s * (1 - s) ** 2
    assert np.allclose(th2, want, atol=1e-15)
    assert th2[0] == pytest.approx(A) and th2[-1] == pytest.approx(B)
    assert dth2[0] == pytest.approx(W) and dth2[-1] == pytest.approx(0, abs=1e-12)


def test_half_sine_is_paper_eq7():
    t = np.linspace(0, TF, 77)
    th2, dth2, _ = profiles.evaluate("half_sine", t / TF, TF, A, B, W)
    assert np.allclose(th2, -(B - A) / 2 * np.cos(np.pi * t / TF) + (B + A) / 2)
    assert np.allclose(dth2, np.pi / TF * (B - A) / 2 * np.sin(np.pi * t / TF))
    assert dth2[0] == 0 and abs(dth2[-1]) < 1e-12


@pytest.mark.parametrize("kind", profiles.KINDS)
def test_rates_are_derivatives(kind):
    s = np.linspace(0.01, 0.99, 50)
    h = 1e-6
    th, dth, ddth = profiles.evaluate(kind, s, TF, A, B, W)
    thp, dthp, _ = profiles.evaluate(kind, s + h / TF, TF, A, B, W)
    thm, dthm, _ = profiles.evaluate(kind, s - h / TF, TF, A, B, W)
    assert np.allclose((thp - thm) / (2 * h), dth, atol=1e-7)
    assert np.allclose((dthp - dthm) / (2 * h), ddth, atol=1e-5)


@pytest.mark.parametrize("kind", profiles.KINDS)
def test_time_integral_quadrature(kind):
    c2, c3 = 0.8333, 0.5
    t = np.linspace(0, TF, 400001)
    th, _, _ = profiles.evaluate(kind, t / TF, TF, A, B, W)
    ref = np.trapezoid(1 / (c2 + c3 * np.cos(th)), t)
    assert profiles.time_integral(kind, c2, c3, TF, A, B, W) == pytest.approx(ref, rel=1e-10)


def test_table_grid_and_default_kind():
    plan = {"tf": TF, "theta20": A, "theta2f": B, "dtheta20": W, "profile": "c1"}
    t, th2, dth2 = profiles.table(plan, 33)
    assert t.size == 33 and np.allclose(np.diff(t), TF / 32) and t[-1] == pytest.approx(TF)
    assert dth2[0] == pytest.approx(W)
    _, _, d_hs = profiles.table(plan, 33, "half_sine")
    assert d_hs[0] == 0
    with pytest.raises(ValueError):
        profiles.table(plan, 1)
    with pytest.raises(ValueError):
        profiles.table(plan, 5, "cubic")


def test_takeoff_table_blends_to_the_release_slope():
    plan = {"theta10": 0.9, "k": 0.5, "b": 0.05, "dtheta10": 8.0, "dtheta20": -12.0}
    th1, phi, slope = profiles.takeoff_table(plan, 41)
    assert th1[0] == 0.0 and th1[-1] == pytest.approx(0.9)
    assert phi[0] == pytest.approx(0.05) and slope[0] == pytest.approx(0.5)
    assert phi[-1] == pytest.approx(0.5 * 0.9 + 0.05) and slope[-1] == pytest.approx(-1.5)
    assert np.allclose(np.gradient(phi, th1)[2:-2], slope[2:-2], atol=2e-3)
