"""Shoulder profiles theta2(t) for the free flight, their rotation integral, and the sampled tables the firmware flies.

Two profiles, both from theta20 at release (t = 0) to theta2f at the catch (t = tf), with s = t / tf:

  half_sine (paper eq. 7):  theta2(s) = theta20 + (theta2f - theta20) (1 - cos(pi s)) / 2
      rate 0 at both ends. The pinned release rate dtheta20 of eq. (25) is in general not 0, so flying it needs an
      (instantaneous) shoulder impulse at release; H0 and the CoM velocity survive it (internal impulse), theta1'
      jumps. See docs/ncp.md, "the hidden impulse".

  c1 (this project):        theta2(s) = theta20 + (theta2f - theta20) (1 - cos(pi s)) / 2 + dtheta20 tf s (1 - s)^2
      starts at the release rate dtheta20 (so no impulse), ends at rate 0; the added term vanishes with its first
      derivative at s = 1 and at s = 0 contributes exactly dtheta20. Others (firmware, SIL) rely on this exact form.

Table format (also the flight tables of the plan container, docs/plan-container.md, flag bit 0 = c1): n samples on
the uniform grid t_i = i tf / (n - 1), i = 0..n-1, of theta2(t_i) (rad) and dtheta2/dt(t_i) (rad/s).
Version 1 of the table = the two formulas above; a new formula is a new kind and a new container flag.
"""
import math

import numpy as np

KINDS = ("c1", "half_sine")
TABLE_VERSION = 1

# Quadrature for int_0^1 ds / (c2 + c3 cos theta2(s)). The half-sine integrand is an even, 2-periodic, analytic
# function of s, so the midpoint rule converges geometrically (16 nodes: machine precision). The C1 term breaks the
# periodicity; Gauss-Legendre on [0, 1] converges geometrically for any analytic integrand (64 nodes: 1e-12 even for
# a release rate of 30 rad/s over a 1 s flight).
_MID_N = 16
_MID_S = (np.arange(_MID_N) + 0.5) / _MID_N
_MID_W = np.full(_MID_N, 1.0 / _MID_N)
_GL_N = 64
_gx, _gw = np.polynomial.legendre.leggauss(_GL_N)
_GL_S = 0.5 * (_gx + 1.0)
_GL_W = 0.5 * _gw


def _check_kind(kind):
    if kind not in KINDS:
        raise ValueError(f"profile kind {kind!r}: expected one of {KINDS}")


def evaluate(kind, s, tf, th20, th2f, dth20=0.0):
    """theta2, dtheta2/dt, d2theta2/dt2 at phase s = t / tf (broadcasts). dth20 is ignored by half_sine."""
    _check_kind(kind)
    s = np.asarray(s, float)
    amp = 0.5 * (np.asarray(th2f, float) - th20)
    cs, sn = np.cos(math.pi * s), np.sin(math.pi * s)
    th2 = th20 + amp * (1.0 - cs)
    dth2 = amp * math.pi * sn / tf
    ddth2 = amp * math.pi ** 2 * cs / tf ** 2
    if kind == "c1":
        w = np.asarray(dth20, float)
        th2 = th2 + w * tf * s * (1.0 - s) ** 2
        dth2 = dth2 + w * (1.0 - s) * (1.0 - 3.0 * s)
        ddth2 = ddth2 + w * (6.0 * s - 4.0) / tf
    return th2, dth2, ddth2


_cx, _cw = np.polynomial.legendre.leggauss(10)
_COARSE = {"half_sine": ((np.arange(10) + 0.5) / 10, np.full(10, 1.0 / 10)), "c1": (0.5 * (_cx + 1.0), 0.5 * _cw)}


def nodes(kind, coarse=False):
    """Quadrature nodes and weights on s in [0, 1] suited to the profile kind. coarse: 10 nodes (1e-6 relative
    on feasible plans), only for locating sign changes on a search grid; every reported number uses the full rule."""
    _check_kind(kind)
    if coarse:
        return _COARSE[kind]
    return (_MID_S, _MID_W) if kind == "half_sine" else (_GL_S, _GL_W)


def shape_integral(kind, c2, c3, th20, th2f, w=0.0, coarse=False):
    """int_0^1 ds / (c2 + c3 cos theta2(s)) for the profile in phase s = t / tf, where w = dtheta20 * tf (the
    C1 term in phase units; ignored by half_sine). Multiply by tf for the time integral of paper eq. (20).
    Broadcasts over th20, th2f, w (the quadrature axis is added last)."""
    s, wq = nodes(kind, coarse)
    a, bb, ww = (np.asarray(x, float)[..., None] for x in (th20, th2f, w))
    th2 = a + 0.5 * (bb - a) * (1.0 - np.cos(math.pi * s))
    if kind == "c1":
        th2 = th2 + ww * s * (1.0 - s) ** 2
    return np.sum(wq / (c2 + c3 * np.cos(th2)), axis=-1)


def time_integral(kind, c2, c3, tf, th20, th2f, dth20=0.0):
    """int_0^tf dt / (c2 + c3 cos theta2(t)), the momentum part of the free-flight rotation (paper eq. 20)."""
    return np.asarray(tf, float) * shape_integral(kind, c2, c3, th20, th2f, np.asarray(dth20, float) * tf)


def extrema(kind, th20, th2f, w=0.0, n=65):
    """(min theta2, max theta2, max |dtheta2/ds|) over the flight in phase s = t / tf (w = dtheta20 * tf), sampled
    on n points, vectorised. Divide the last by tf for the largest shoulder rate. For limit checks."""
    s = np.linspace(0.0, 1.0, n)
    a, bb, ww = (np.asarray(x, float)[..., None] for x in (th20, th2f, w))
    th2, dth2, _ = evaluate(kind, s, 1.0, a, bb, ww)
    return th2.min(-1), th2.max(-1), np.abs(dth2).max(-1)


def _field(p, name):
    return float(p[name]) if isinstance(p, dict) else float(getattr(p, name))


def table(plan_or_fields, n, kind=None):
    """The flight table: (t, theta2, dtheta2), n samples on the uniform grid 0..tf.

    plan_or_fields: a ricochet.plan.ncp.Plan or a dict with tf, theta20, theta2f, dtheta20 (and optionally profile).
    kind: "c1" or "half_sine"; None takes the plan's own profile (a plan closes, e = 0, only for the profile it was
    solved with)."""
    if kind is None:
        kind = (plan_or_fields.get("profile") if isinstance(plan_or_fields, dict)
                else getattr(plan_or_fields, "profile", None)) or "c1"
    _check_kind(kind)
    n = int(n)
    if n < 2:
        raise ValueError("a table needs at least 2 samples")
    tf = _field(plan_or_fields, "tf")
    t = np.linspace(0.0, tf, n)
    th2, dth2, _ = evaluate(kind, t / tf, tf, _field(plan_or_fields, "theta20"), _field(plan_or_fields, "theta2f"),
                            _field(plan_or_fields, "dtheta20"))
    return t, th2, dth2


def takeoff_table(plan_or_fields, n, theta1_to=None):
    """The take-off constraint theta2 = phi(theta1) for the final swing, sampled on the uniform grid
    theta1_to..theta10: (theta1, phi, dphi/dtheta1).

    phi is the natural constraint k theta1 + b plus a cubic Hermite blend that leaves it with value and slope
    unchanged at theta1_to and arrives at theta10 with the release slope sigma = dtheta20 / dtheta10 (so the swing
    reaches the planned release rates, not only the planned posture):
        u = (theta1 - theta1_to) / (theta10 - theta1_to),  phi = k theta1 + b + (sigma - k) (theta10 - theta1_to) (u^3 - u^2).
    theta1_to defaults to the bottom of the swing, 0, or theta10 - 0.5 if the release is less than 0.5 rad past it."""
    f = lambda name: _field(plan_or_fields, name)
    th10, k, b = f("theta10"), f("k"), f("b")
    if theta1_to is None:
        theta1_to = 0.0 if th10 >= 0.5 else th10 - 0.5
    if not th10 > theta1_to:
        raise ValueError("the take-off table needs theta10 > theta1_to")
    sigma = f("dtheta20") / f("dtheta10")
    span = th10 - theta1_to
    th1 = np.linspace(theta1_to, th10, int(n))
    u = (th1 - theta1_to) / span
    phi = k * th1 + b + (sigma - k) * span * (u ** 3 - u ** 2)
    slope = k + (sigma - k) * (3 * u ** 2 - 2 * u)
    return th1, phi, slope
