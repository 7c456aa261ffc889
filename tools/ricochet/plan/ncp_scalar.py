"""The NCP's reduced problem at a handful of points, on Python floats: the fast path of the default mode for one
course (ncp._default_one).

The formulas are those of model.py and of ncp._takeoff / _landing / _combine / _kinematics / _limits_ok, written
with the math module because numpy costs about a microsecond a call on arrays of a few elements, more than the
arithmetic itself. The robot-derived constants are computed once per robot (consts). Only the work that runs over
many nodes stays in numpy, batched over all points of a step: the 64-node rotation quadrature and the 65-sample
limit check. Results agree with the vectorised path to rounding; tests/python/test_ncp.py compares them.
"""
import functools
import math
from math import atan, atan2, cos, pi, sin, sqrt, tan

import numpy as np

from ricochet.plan import model, profiles


class Consts:
    """Robot-derived constants: the CoM geometry of both ends, H's c1..c5, the path term's closed form, energy."""

    def __init__(self, r):
        self.P, self.Q, self.M = r.P, r.Q, r.M
        rs = r.swapped()
        self.Ps, self.Qs, self.Ms = rs.P, rs.Q, rs.M
        self.c1, self.c2, self.c3, self.c4, self.c5 = model.momentum_coeffs(r)
        c2, c3, c4, c5 = self.c2, self.c3, self.c4, self.c5
        if c3 != 0.0:
            self.pw = 2.0 / math.sqrt(c2 * c2 - c3 * c3)         # G(x) = pw atan(pt tan(x / 2))
            self.pt = math.sqrt((c2 - c3) / (c2 + c3))
            self.ratio = c5 / c3
            self.pg = c4 - self.ratio * c2
        self.w1 = r.I1 + r.m1 * r.lc1 ** 2 + r.m2 * r.l1 ** 2
        self.w2 = r.I2 + r.m2 * r.lc2 ** 2
        self.w3 = r.m2 * r.l1 * r.lc2
        self.g = r.g
        self.e_rest = model.energy_rest(r)
        self.theta2_max, self.rate_max = r.theta2_max, r.rate_max


@functools.lru_cache(maxsize=16)
def consts(r):
    return Consts(r)


def _natural_theta1(P, Q, thc, k, b):
    """model.natural_theta1 for one CoM angle: (th1, ok)."""
    t2 = k * thc + b
    th1 = thc - atan2(Q * sin(t2), P + Q * cos(t2))
    dg = 0.0
    for _ in range(30):
        t2 = k * th1 + b
        c = cos(t2)
        g = th1 + atan2(Q * sin(t2), P + Q * c) - thc
        dg = 1.0 + k * Q * (Q + P * c) / (P * P + Q * Q + 2 * P * Q * c)
        th1 = th1 - g / dg
        if not abs(g) > 1e-15:
            break
    t2 = k * th1 + b
    res = th1 + atan2(Q * sin(t2), P + Q * cos(t2)) - thc
    return th1, (dg > 0.05) and abs(res) < 1e-10


def landing(C, thcf, k, b):
    """model.landing_posture for one theta_cf: (th1f, th2f, lcf, okf, sf = lcf sin theta_cf, theta_cf, G(th2f))."""
    P, Q, M = C.Ps, C.Qs, C.Ms
    th1, ok = _natural_theta1(P, Q, thcf, k, b)
    s = k * th1 + b
    lcf = sqrt(P ** 2 + Q ** 2 + 2.0 * P * Q * cos(s)) / M
    th2f = -s
    th1f = pi - thcf - th2f + atan2(Q * sin(th2f), P + Q * cos(th2f))
    return land(C, th1f, th2f, lcf, ok, lcf * sin(thcf), thcf)


def land(C, th1f, th2f, lcf, okf, sf, thcf):
    """A landing tuple, with the catch end's part of the path term (fixed while theta10 is searched)."""
    return th1f, th2f, lcf, okf, sf, thcf, _G(C, th2f)


def takeoff(C, x, k, b, cb, sb):
    """ncp._takeoff at theta10 = x (rates per unit CoM speed): (th20, thc0, lc0, x0, y0, a1, a2, eta, x)."""
    P, Q, M = C.P, C.Q, C.M
    th20 = k * x + b
    c, s = cos(th20), sin(th20)
    thc0 = x + atan2(Q * s, P + Q * c)
    lc0 = sqrt(P ** 2 + Q ** 2 + 2.0 * P * Q * c) / M
    x12 = x + th20
    C1, S1, C12, S12 = cos(x), sin(x), cos(x12), sin(x12)
    a, bb = P * C1 + Q * C12, Q * C12
    cc, dd = P * S1 + Q * S12, Q * S12
    det = (a * dd - bb * cc) / M
    a1 = (dd * cb - bb * sb) / det
    a2 = (-cc * cb + a * sb) / det
    eta = C.c1 * ((C.c2 + C.c3 * c) * a1 + (C.c4 + C.c5 * c) * a2)
    return th20, thc0, lc0, lc0 * sin(thc0), -lc0 * cos(thc0), a1, a2, eta, x


def _G(C, v):
    """The antiderivative in model.path_term (0 when c3 = 0: that case uses _path_c3_zero)."""
    return C.pw * atan(C.pt * tan(v / 2.0)) if C.c3 != 0.0 else 0.0


def path_term(C, th2a, L):
    """model.path_term from th2a to the landing L's theta2f."""
    th2b = L[1]
    if C.c3 == 0.0:
        return (C.c4 * (th2b - th2a) + C.c5 * (sin(th2b) - sin(th2a))) / C.c2
    return C.ratio * (th2b - th2a) + C.pg * (L[6] - C.pw * atan(C.pt * tan(th2a / 2.0)))


class Quadrature:
    """profiles.shape_integral's full rule. theta2 at the nodes is linear in (theta20, theta2f, w), so one matrix
    product gives every node of every point."""

    def __init__(self, kind):
        s, w = profiles.nodes(kind)
        hs = 0.5 * (1.0 - np.cos(math.pi * s))
        bump = s * (1.0 - s) ** 2 if kind == "c1" else np.zeros_like(s)
        self.m = np.stack([1.0 - hs, hs, bump])            # theta2(s) = th20 (1 - hs) + th2f hs + w bump
        self.w = w

    def __call__(self, C, th20, th2f, ww):
        """int_0^1 ds / (c2 + c3 cos theta2(s)) for lists of (th20, th2f, w = dtheta20 tf)."""
        th2 = np.array((th20, th2f, ww)).T @ self.m
        return ((1.0 / (C.c2 + C.c3 * np.cos(th2))) @ self.w).tolist()


@functools.lru_cache(maxsize=4)
def quadrature(kind):
    return Quadrature(kind)


def residuals(C, quad, d, cb, k, b, sb, xs, lands):
    """e(theta10, theta_cf) (before the 2 pi n shift) at the points xs, each with its landing tuple; returns
    (list of e, list of (takeoff tuple, dx, D)) as ncp._combine computes them."""
    parts, th20s, th2fs, ws = [], [], [], []
    for x, L in zip(xs, lands):
        T = takeoff(C, x, k, b, cb, sb)
        dx = d - L[4] - T[3]
        D = dx / cb
        parts.append((T, dx, D))
        th20s.append(T[0])
        th2fs.append(L[1])
        ws.append(D * T[6])
    tau = quad(C, th20s, th2fs, ws)
    c1 = C.c1
    es = [x + D * T[7] * ta / c1 - path_term(C, T[0], L) - L[0]
          for x, L, (T, dx, D), ta in zip(xs, lands, parts, tau)]
    return es, parts


def kinematics(C, h, tb, T, L, dx, D):
    """ncp._kinematics for one point: (tf, v0, dth10, dth20, H0, E) or None where no parabola exists (q <= 0)."""
    th20, y0, a1, a2, eta = T[0], T[4], T[5], T[6], T[7]
    lcf, thcf = L[2], L[5]
    dy = h - lcf * cos(thcf) - y0
    q = dx * tb - dy
    if not q > 0:
        return None
    tf = sqrt(2.0 * q / C.g)
    v0 = D / tf
    dth10, dth20 = v0 * a1, v0 * a2
    x = T[8]
    cs = cos(th20)
    d11 = C.w1 + C.w2 + 2 * C.w3 * cs
    d12 = C.w2 + C.w3 * cs
    kin = 0.5 * (d11 * dth10 * dth10 + 2 * d12 * dth10 * dth20 + C.w2 * dth20 * dth20)
    pot = -C.g * (C.P * cos(x) + C.Q * cos(x + th20))
    return tf, v0, dth10, dth20, v0 * eta, kin + pot - C.e_rest


_EXT_S = np.linspace(0.0, 1.0, 65)                       # profiles.extrema's default sampling
_EXT_1C, _EXT_PS = 1.0 - np.cos(math.pi * _EXT_S), math.pi * np.sin(math.pi * _EXT_S)
_EXT_B, _EXT_DB = _EXT_S * (1.0 - _EXT_S) ** 2, (1.0 - _EXT_S) * (1.0 - 3.0 * _EXT_S)


def extrema_arrays(kind, th20, th2f, w):
    """profiles.extrema's (max |theta2|, max |dtheta2/ds|) over the flight, for broadcastable arrays."""
    a = np.asarray(th20)[..., None]
    amp = 0.5 * (np.asarray(th2f)[..., None] - a)
    th2 = a + amp * _EXT_1C
    dth2 = amp * _EXT_PS
    if kind == "c1":
        ww = np.asarray(w)[..., None]
        th2 = th2 + ww * _EXT_B
        dth2 = dth2 + ww * _EXT_DB
    return np.maximum(-th2.min(-1), th2.max(-1)), np.abs(dth2).max(-1)


def extrema(kind, th20, th2f, w):
    """extrema_arrays for lists: (list of max |theta2|, list of max |dtheta2/ds|)."""
    mx, rate = extrema_arrays(kind, th20, th2f, w)
    return mx.tolist(), rate.tolist()
