"""The reduced model of one leap as the firmware flies it, in numpy: the hanging dynamics (1)-(2) on a
take-off constraint theta2 = phi(theta1) with ideal tracking, release when theta1 crosses theta10, the free
flight with a theta2(t) profile and angular momentum conserved (6), and the gripper-2-to-bar distance.

Two ways to the same numbers, so each checks the other:
- planning maths (vectorised, used by the take-off planner): the constrained swing solved in theta1 as the
  independent variable, where w = theta1'^2 / 2 obeys a LINEAR first-order ODE (exact integrating factor),
  and the flight rotation by Gauss-Legendre quadrature;
- `simulate`: a time-stepped RK4 of the same reduced model driven by the plan's float32 tables, interpolated
  the way the firmware does (cubic Hermite on values and slopes), releasing at the crossing (or at the first
  control tick past it) and optionally re-planning the flight from the reached release state.

Frame: bar A at the origin, x towards bar B = (d, h), y up; angles from the downward vertical, CCW positive;
theta1 absolute angle of link 1 (gripper 1 -> shoulder), theta2 relative shoulder angle.
"""
import math
from dataclasses import dataclass

import numpy as np

from ricochet.plan import model as rmodel, profiles


class Model:
    """Coefficients of (1)-(2), of the free-flight momentum (4)-(5) and of the CoM, for any link parameters."""

    def __init__(self, robot):
        r = robot
        self.robot = r
        self.g = r.g
        self.w1 = r.I1 + r.m1 * r.lc1 ** 2 + r.m2 * r.l1 ** 2
        self.w2 = r.I2 + r.m2 * r.lc2 ** 2
        self.w3 = r.m2 * r.l1 * r.lc2
        self.w4 = r.m1 * r.lc1 + r.m2 * r.l1          # = P
        self.w5 = r.m2 * r.lc2                          # = Q
        self.M = r.m1 + r.m2
        self.P, self.Q = self.w4, self.w5
        # free chain about its CoM: relative inertia M_f(theta2) (kinetic energy of the motion about the CoM)
        self.mu = r.m1 * r.m2 / self.M
        self.a = r.l1 - r.lc1
        self.k0 = r.I1 + r.I2 + self.mu * (self.a ** 2 + r.lc2 ** 2)   # M11 = k0 + 2 kc cos theta2
        self.kc = self.mu * self.a * r.lc2
        self.m22 = r.I2 + self.mu * r.lc2 ** 2                          # M12 = m22 + kc cos theta2
        # tip of gripper 2 from the CoM: alpha u(theta1) + beta u(theta1 + theta2)
        self.alpha = r.l1 - self.P / self.M
        self.beta = r.l2 - self.Q / self.M
        self.e_rest = -r.g * (self.P + self.Q)   # potential of hanging straight down (the minimum)

    # ---- hanging on bar A (geometry, momentum and energy come from ricochet.plan.model) ----
    def potential(self, th1, th2):
        """Potential energy above hanging straight down at rest, J."""
        return rmodel.energy(self.robot, th1, th2, 0.0, 0.0) - rmodel.energy_rest(self.robot)

    def energy(self, th1, th2, dth1, dth2):
        """Total energy above hanging at rest, J (what the firmware's pump regulates: e_pump)."""
        return rmodel.energy(self.robot, th1, th2, dth1, dth2) - rmodel.energy_rest(self.robot)

    def hang_accel(self, th1, th2, dth1, dth2, tau):
        """(theta1'', theta2'') from (1)-(2) for a shoulder torque tau."""
        c2, s2 = math.cos(th2), math.sin(th2)
        d11 = self.w1 + self.w2 + 2 * self.w3 * c2
        d12 = self.w2 + self.w3 * c2
        d22 = self.w2
        h1 = -self.w3 * dth2 * s2 * (2 * dth1 + dth2)
        h2 = self.w3 * dth1 ** 2 * s2
        p1 = self.g * (self.w4 * math.sin(th1) + self.w5 * math.sin(th1 + th2))
        p2 = self.g * self.w5 * math.sin(th1 + th2)
        det = d11 * d22 - d12 * d12
        a1 = (-(h1 + p1) * d22 + d12 * (h2 + p2 - tau)) / det
        a2 = (d11 * (tau - h2 - p2) + d12 * (h1 + p1)) / det
        return a1, a2

    def com(self, th1, th2):
        """CoM position relative to gripper 1."""
        c = rmodel.com(self.robot, th1, th2)
        return float(c[0]), float(c[1])

    def com_velocity(self, th1, th2, dth1, dth2):
        """CoM velocity while gripper 1 is pinned (the CoM Jacobian (25)-(26) applied to the rates)."""
        v = rmodel.com_velocity(self.robot, th1, th2, dth1, dth2)
        return float(v[0]), float(v[1])

    def momentum(self, th2, dth1, dth2):
        """Angular momentum about the CoM (eq. 4 with the corrected c2)."""
        return rmodel.angular_momentum(self.robot, th2, dth1, dth2)

    def tip2(self, xc, yc, th1, th2):
        return (xc + self.alpha * np.sin(th1) + self.beta * np.sin(th1 + th2),
                yc - self.alpha * np.cos(th1) - self.beta * np.cos(th1 + th2))

    # ---- free flight: relative motion about the CoM (gravity drops out) ----
    def flight_rates(self, H, th2, dth2, ddth2):
        """theta1', theta1'' and the shoulder torque in free flight for a commanded theta2(t)."""
        c2, s2 = np.cos(th2), np.sin(th2)
        m11 = self.k0 + 2 * self.kc * c2
        m12 = self.m22 + self.kc * c2
        dth1 = (H - m12 * dth2) / m11
        ddth1 = (self.kc * s2 * dth2 * (2 * dth1 + dth2) - m12 * ddth2) / m11
        tau = m12 * ddth1 + self.m22 * ddth2 + self.kc * s2 * dth1 ** 2
        return dth1, ddth1, tau

    def pump_amplitude(self, e, k, b):
        """Back extreme A (theta1 = -A, at rest) of a swing on theta2 = k theta1 + b holding energy e.
        From the swing's rest point the potential at -A grows monotonically up to A_top; beyond it the swing
        goes over the bar."""
        a_rest, a_top = self.pump_range(k, b)
        f = lambda A: float(self.potential(-A, b - k * A)) - e
        if f(a_rest) > 0 or f(a_top) < 0:
            raise ValueError(f"pump energy {e:.2f} J is outside what a swing on theta2 = {k:g} theta1 + {b:g} "
                             f"holds below the bar ({f(a_rest) + e:.2f}..{f(a_top) + e:.2f} J)")
        lo, hi = a_rest, a_top
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if f(mid) < 0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def pump_range(self, k, b):
        """(A at the swing's rest point, largest A whose potential still grows with A) on theta2 = k theta1 + b."""
        A = np.linspace(-0.5 * math.pi, math.pi, 4713)
        v = self.potential(-A, b - k * A)
        i0 = int(np.argmin(v))
        dv = np.diff(v[i0:])
        i1 = i0 + (int(np.argmax(dv <= 0)) if np.any(dv <= 0) else len(dv))
        return float(A[i0]), float(A[i1])

    def pump_top(self, k, b):
        return self.pump_range(k, b)[1]


def c1_profile(t, tf, th20, th2f, dth20):
    """theta2(t), theta2'(t), theta2''(t) of the C1 flight profile (ricochet.plan.profiles, kind "c1")."""
    return profiles.evaluate("c1", np.asarray(t, float) / tf, tf, th20, th2f, dth20)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)
# a lighter rule for the planner's first-order correction rows: theta1 at the catch within 5e-11 rad of the 64-node
# rule over the warm-start table's plans
GL_24 = np.polynomial.legendre.leggauss(24)


@dataclass
class Release:
    th1: float
    th2: float
    dth1: float
    dth2: float

    def as_tuple(self):
        return (self.th1, self.th2, self.dth1, self.dth2)


def _c1_nodes(gl):
    """The C1 profile's factors at the nodes s = (x + 1) / 2 of a Gauss-Legendre rule (nodes x, weights):
    (s, 1 - cos(pi s), sin(pi s), (1 - s)^2, 1 - s, 1 - 3 s, weights), computed once per rule (the planner
    evaluates them thousands of times a leap: profiles.evaluate's formulas, term for term)."""
    key = gl[0].tobytes()
    got = _C1_NODES.get(key)
    if got is None:
        s = 0.5 * (gl[0] + 1)
        got = _C1_NODES[key] = (s, 1.0 - np.cos(math.pi * s), np.sin(math.pi * s), (1.0 - s) ** 2, 1.0 - s,
                                1.0 - 3.0 * s, gl[1])
    return got


_C1_NODES = {}


def flight_end_arrays(m, th1, th2, dth1, dth2, d, h, th2f, tf, gl=None):
    """Vectorised over leading axes: catch residuals (rx, ry) of gripper 2 minus bar B at tf for the C1 profile
    from release states (th1, th2, dth1, dth2), the theta1 reached at tf and H. gl: the Gauss-Legendre (nodes,
    weights) of the rotation integral (default 64 nodes)."""
    th1, th2, dth1, dth2, th2f, tf = (np.asarray(v, float) for v in (th1, th2, dth1, dth2, th2f, tf))
    P, Q, M = m.P, m.Q, m.M
    s1, s12 = np.sin(th1), np.sin(th1 + th2)
    k1, k12 = np.cos(th1), np.cos(th1 + th2)
    xc0 = (P * s1 + Q * s12) / M
    yc0 = -(P * k1 + Q * k12) / M
    w12 = dth1 + dth2
    vx = (P * k1 * dth1 + Q * k12 * w12) / M
    vy = (P * s1 * dth1 + Q * s12 * w12) / M
    c0 = np.cos(th2)
    H = (m.k0 + 2 * m.kc * c0) * dth1 + (m.m22 + m.kc * c0) * dth2
    s, one_cos, sn, q2, q1, q3, gw = _c1_nodes(gl if gl is not None else (_GL_X, _GL_W))
    # theta2(t), theta2'(t) of the C1 profile (profiles.evaluate) and theta1' = (H - M12 theta2') / M11 along it
    a, w, tf_ = th2[..., None], dth2[..., None], tf[..., None]
    amp = 0.5 * (th2f[..., None] - a)
    th2t = a + amp * one_cos + w * tf_ * s * q2
    dth2t = amp * math.pi * sn / tf_ + w * q1 * q3
    c2 = np.cos(th2t)
    rate = (H[..., None] - (m.m22 + m.kc * c2) * dth2t) / (m.k0 + 2 * m.kc * c2)
    th1f = th1 + 0.5 * tf * (rate @ gw)
    xc = xc0 + vx * tf
    yc = yc0 + vy * tf - 0.5 * m.g * tf ** 2
    x, y = m.tip2(xc, yc, th1f, th2f)
    return x - d, y - h, th1f, H


def flight_end(model, rel, d, h, th2f, tf):
    """Catch residual (tip of gripper 2 minus bar B) at tf for the C1 profile, theta1 at tf and H."""
    rx, ry, th1f, H = flight_end_arrays(model, rel.th1, rel.th2, rel.dth1, rel.dth2, d, h, th2f, tf)
    return np.array([float(rx), float(ry)]), float(th1f), float(H)


def flight_profile_stats(model, rel, th2f, tf, n=48):
    """Shoulder angle, rate and torque along the flight at n+1 points (for the limits); broadcasts when the
    release fields, th2f and tf are arrays (points on the last axis)."""
    th2, dth2, th2f, tf = (np.asarray(v, float)[..., None] for v in (rel.th2, rel.dth2, th2f, tf))
    dth1 = np.asarray(rel.dth1, float)[..., None]
    c0 = np.cos(th2)
    H = (model.k0 + 2 * model.kc * c0) * dth1 + (model.m22 + model.kc * c0) * dth2
    s = np.linspace(0.0, 1.0, n + 1)
    th2t, dth2t, ddth2t = profiles.evaluate("c1", s, tf, th2, th2f, dth2)
    _, _, tau = model.flight_rates(H, th2t, dth2t, ddth2t)
    return th2t, dth2t, tau


def solve_flight(model, rel, d, h, th2f, tf, iters=30, tol=1e-12):
    """Newton on (theta2f, tf) so that gripper 2 meets bar B from a given release: the in-flight re-plan.
    Returns (th2f, tf, residual norm) or None when it does not converge to a positive tf."""
    x = np.array([th2f, tf], float)
    for _ in range(iters):
        r, _, _ = flight_end(model, rel, d, h, x[0], x[1])
        n = float(np.hypot(*r))
        if n < tol:
            return float(x[0]), float(x[1]), n
        J = np.empty((2, 2))
        for j, eps in enumerate((1e-7, 1e-7)):
            xp = x.copy()
            xp[j] += eps
            J[:, j] = (flight_end(model, rel, d, h, xp[0], xp[1])[0] - r) / eps
        try:
            step = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return None
        lim = 0.3
        sc = min(1.0, lim / max(1e-12, float(np.max(np.abs(step)))))
        x = x + sc * step
        if not (0.05 < x[1] < 3.0) or not np.all(np.isfinite(x)):
            return None
    r, _, _ = flight_end(model, rel, d, h, x[0], x[1])
    n = float(np.hypot(*r))
    return (float(x[0]), float(x[1]), n) if n < 1e-9 else None


# ---- the constrained take-off swing, theta1 as the independent variable ----
def constraint_terms(model, th1, phi, dphi, ddphi, cos=np.cos, sin=np.sin):
    """The coefficients of (1) on the constraint theta2 = phi(theta1): D theta1'' + C theta1'^2 + G = 0 with
    D = d11 + d12 phi', C = d12 phi'' - w3 sin(phi) phi' (2 + phi'), G = phi1. Returns (D, C, G, d12, sin phi).
    numpy arrays by default; pass math.cos / math.sin for one scalar state (the per-tick simulation)."""
    return _constraint_terms(model, th1, phi, dphi, ddphi, cos, sin)[:5]


def _constraint_terms(model, th1, phi, dphi, ddphi, cos=np.cos, sin=np.sin):
    """constraint_terms and sin(theta1 + phi) (the torque's gravity term reuses it)."""
    c2, s2 = cos(phi), sin(phi)
    s12 = sin(th1 + phi)
    d11 = model.w1 + model.w2 + 2 * model.w3 * c2
    d12 = model.w2 + model.w3 * c2
    D = d11 + d12 * dphi
    C = d12 * ddphi - model.w3 * s2 * dphi * (2 + dphi)
    G = model.g * (model.w4 * sin(th1) + model.w5 * s12)
    return D, C, G, d12, s2, s12


def _cumulative_integral(f, h):
    """Integral of f from the first node to each node of a uniform grid (spacing h, one per leading row; the grid
    on the last axis), fourth order: Simpson's rule up to each even node, the three-point half-panel rule
    h/12 (5 f0 + 8 f1 - f2) to each odd one (and its mirror image for the last node of an even count)."""
    n = f.shape[-1]
    h = np.asarray(h, float)[..., None]
    out = np.zeros_like(f)
    if n < 3:
        out[..., 1:] = 0.5 * h * (f[..., 1:] + f[..., :-1])
        return out
    f0, f1, f2 = f[..., 0:n - 2:2], f[..., 1:n - 1:2], f[..., 2:n:2]
    cs = np.cumsum((f0 + 4 * f1 + f2) * (h / 3), axis=-1)
    out[..., 2:n:2] = cs
    out[..., 3:n - 1:2] = cs[..., :(n - 3) // 2] + (5 * f[..., 2:n - 2:2] + 8 * f[..., 3:n - 1:2] + f[..., 4:n:2] * -1) * (h / 12)
    out[..., 1] = (5 * f[..., 0] + 8 * f[..., 1] - f[..., 2]) * (h[..., 0] / 12)
    if n % 2 == 0:   # the last node is odd: from the even node before it, the half-panel read backwards
        out[..., n - 1] = out[..., n - 2] + (-f[..., n - 3] + 8 * f[..., n - 2] + 5 * f[..., n - 1]) * (h[..., 0] / 12)
    return out


def takeoff_exact(model, th, phi, dphi, ddphi, w0=0.0):
    """Ideal tracking of theta2 = phi(theta1) from rest at th[0] (the pump's back extreme), or with
    w = theta1'^2 / 2 = w0 there (a take-off entered on the way: the swing a catch leaves); the grid is the
    last axis (uniform), leading axes batch independent swings.

    On the constraint, (1) reads D theta1'' + C theta1'^2 + G = 0 with D = d11 + d12 phi',
    C = d12 phi'' - w3 sin(phi) phi' (2 + phi'), G = phi1. With w = theta1'^2/2 (theta1'' = dw/dtheta1):
    dw/dtheta1 = -(2C/D) w - G/D, linear in w; solved by its integrating factor on the grid th, both integrals
    to fourth order (_cumulative_integral: 241 nodes are about 100 times closer to the exact release rate than
    801 by the trapezoidal rule).
    Returns w, theta1'', the torque (2) and D along th.
    """
    D, C, G, d12, s2, s12 = _constraint_terms(model, th, phi, dphi, ddphi)
    a = 2 * C / D
    bb = G / D
    hstep = th[..., 1] - th[..., 0]
    F = _cumulative_integral(a, hstep)
    eF = np.exp(F)
    Gi = _cumulative_integral(bb * eF, hstep)
    w = (w0 - Gi) / eF
    ddth1 = -a * w - bb
    dd2 = ddphi * 2 * w + dphi * ddth1
    tau = (d12 * ddth1 + model.w2 * dd2 + model.w3 * s2 * 2 * np.maximum(w, 0) +
           model.g * model.w5 * s12)
    return w, ddth1, tau, D


def takeoff_time(th, w):
    """Time from th[0] to each grid point: integral of dtheta1/theta1' (from rest the first interval, where
    theta1' ~ sqrt(theta1 - th[0]), is integrated in closed form)."""
    v = np.sqrt(np.maximum(2 * w, 1e-300))
    t = np.empty_like(th)
    t[0] = 0.0
    t[1] = 2 * (th[1] - th[0]) / (v[1] if w[0] <= 0 else v[0] + v[1])
    t[2:] = t[1] + np.cumsum(0.5 * (1 / v[2:] + 1 / v[1:-1]) * np.diff(th[1:]))
    return t


# ---- the firmware's view of the plan tables ----
def _hermite_segment(t, y0, y1, m0, m1, hstep):
    """The cubic Hermite segment at t in [0, 1] (floats or arrays alike): value, first and second derivative."""
    t2, t3 = t * t, t * t * t
    v = (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * m1
    dv = ((6 * t2 - 6 * t) * y0 + (3 * t2 - 4 * t + 1) * m0 + (-6 * t2 + 6 * t) * y1 + (3 * t2 - 2 * t) * m1) / hstep
    ddv = ((12 * t - 6) * y0 + (6 * t - 4) * m0 + (-12 * t + 6) * y1 + (6 * t - 2) * m1) / hstep ** 2
    return v, dv, ddv


def hermite(x0, x1, y, m, x):
    """Cubic Hermite interpolation of values y and slopes m on the uniform grid x0..x1 (len(y) nodes).
    Returns value, first and second derivative; beyond the ends the end segments extend."""
    n = len(y)
    hstep = (x1 - x0) / (n - 1)
    u = (x - x0) / hstep
    i = min(max(int(math.floor(u)), 0), n - 2)
    return _hermite_segment(u - i, y[i], y[i + 1], m[i] * hstep, m[i + 1] * hstep, hstep)


def hermite_array(x0, x1, y, m, x):
    """hermite() at an array of points x (vectorised; the same segments and end extension)."""
    y, m, x = np.asarray(y, float), np.asarray(m, float), np.asarray(x, float)
    n = len(y)
    hstep = (x1 - x0) / (n - 1)
    u = (x - x0) / hstep
    i = np.clip(np.floor(u).astype(int), 0, n - 2)
    return _hermite_segment(u - i, y[i], y[i + 1], m[i] * hstep, m[i + 1] * hstep, hstep)


def _segment_cubics(x0, x1, y, m):
    """Per segment of hermite()'s table, the cubic in the local coordinate t in [0, 1] as Python floats
    (c0, c1, c2, c3): value = c0 + t (c1 + t (c2 + t c3)); the per-tick loop of simulate() evaluates these."""
    n = len(y)
    hs = (x1 - x0) / (n - 1)
    out = []
    for i in range(n - 1):
        y0, y1, m0, m1 = float(y[i]), float(y[i + 1]), float(m[i]) * hs, float(m[i + 1]) * hs
        out.append((y0, m0, -3 * y0 - 2 * m0 + 3 * y1 - m1, 2 * y0 + m0 - 2 * y1 + m1))
    return hs, out


JUMP_DDPHI = 1.0      # rad^-2: a jump of the take-off table's phi'' at a node that simulate() steps across finely
JUMP_SUBSTEPS = 10


def _jump_nodes(x0, hs, segs):
    """The table's nodes where phi'' jumps by more than JUMP_DDPHI, ascending."""
    out = []
    for i in range(len(segs) - 1):
        left = (2 * segs[i][2] + 6 * segs[i][3]) / (hs * hs)
        right = 2 * segs[i + 1][2] / (hs * hs)
        if abs(left - right) > JUMP_DDPHI:
            out.append(x0 + (i + 1) * hs)
    return out


def simulate(robot, plan, dt=1e-3, release="exact", correct=False, tol=1e-3, flight_dt=None, start=None):
    """Fly one plan in the reduced model the way the firmware does.

    Take-off: from rest at the pump's back extreme theta1 = -A (A from plan['e_pump']), or from start =
    (theta1, theta1') on the table (a take-off entered on the way, after a catch), on the take-off table
    (Hermite), ideal tracking, RK4 with step dt, in JUMP_SUBSTEPS steps where a step crosses a node at which phi''
    jumps by more than JUMP_DDPHI (a take-off on the way's catch angle and transition: one RK4 step across such a
    jump put the release rate 0.5 % off). release='exact': at theta1 = theta10 (located inside the step);
    release='tick': at the first step ending past it (a firmware ticking every dt).
    Flight: theta2(t) from the flight table (or, with correct=True, the C1 profile re-planned by Newton from the
    reached release state, as the firmware's in-flight correction does), theta1 by RK4 of (6) (Simpson's rule on
    each step: theta1' depends on time only through the profile, so all steps are one vectorised evaluation),
    CoM parabola.
    Returns a dict with the reached release state, its error against the plan, the closest approach of
    gripper 2 to bar B ('miss_m'), 'caught' (miss <= tol), peak torques, rates and angles against the limits.
    """
    m = Model(robot)
    k, b = plan["k"], plan["b"]
    A = m.pump_amplitude(plan["e_pump"], k, b)
    to_y = np.asarray(plan["to_theta2"], float)
    to_m = np.asarray(plan["to_slope"], float)
    x0, x1 = plan["theta1_to"], plan["theta10"]
    hs, segs = _segment_cubics(x0, x1, to_y, to_m)
    jumps = _jump_nodes(x0, hs, segs)
    last = len(segs) - 1
    w1, w2, w3, g = m.w1, m.w2, m.w3, m.g
    gw4, gw5, w12 = m.g * m.w4, m.g * m.w5, m.w1 + m.w2
    cos, sin, floor = math.cos, math.sin, math.floor

    def constrained(th1, dth1):
        # hermite() on the take-off table and constraint_terms() for one state, written out for the tick loop
        u = (th1 - x0) / hs
        i = int(floor(u))
        i = 0 if i < 0 else (last if i > last else i)
        t = u - i
        c0, c1, c2, c3 = segs[i]
        phi = c0 + t * (c1 + t * (c2 + t * c3))
        dphi = (c1 + t * (2 * c2 + 3 * t * c3)) / hs
        ddphi = (2 * c2 + 6 * t * c3) / (hs * hs)
        c2_, s2 = cos(phi), sin(phi)
        d12 = w2 + w3 * c2_
        D = w12 + 2 * w3 * c2_ + d12 * dphi
        C = d12 * ddphi - w3 * s2 * dphi * (2 + dphi)
        g12 = gw5 * sin(th1 + phi)
        G = gw4 * sin(th1) + g12
        v2 = dth1 * dth1
        dd1 = -(C * v2 + G) / D
        dd2 = ddphi * v2 + dphi * dd1
        tau = d12 * dd1 + w2 * dd2 + w3 * s2 * v2 + g12
        return dd1, phi, dphi, tau

    def rk4(th1, dth1, h_, a1=None):
        if a1 is None:
            a1 = constrained(th1, dth1)[0]
        v2 = dth1 + 0.5 * h_ * a1
        a2 = constrained(th1 + 0.5 * h_ * dth1, v2)[0]
        v3 = dth1 + 0.5 * h_ * a2
        a3 = constrained(th1 + 0.5 * h_ * v2, v3)[0]
        v4 = dth1 + h_ * a3
        a4 = constrained(th1 + h_ * v3, v4)[0]
        return (th1 + h_ / 6 * (dth1 + 2 * v2 + 2 * v3 + v4),
                dth1 + h_ / 6 * (a1 + 2 * a2 + 2 * a3 + a4))

    th1, dth1, t = (-A, 0.0, 0.0) if start is None else (float(start[0]), float(start[1]), 0.0)
    peak_to, max_rate_to, max_th2 = 0.0, 0.0, abs(b - k * A)
    result = {"A": A, "e_pump": plan["e_pump"]}
    while True:
        dd1, phi, dphi, tau = constrained(th1, dth1)
        peak_to = max(peak_to, abs(tau))
        max_rate_to = max(max_rate_to, abs(dphi * dth1))
        max_th2 = max(max_th2, abs(phi))
        n1, nd1 = rk4(th1, dth1, dt, dd1)
        if jumps and any(min(th1, n1) - 1e-9 <= x <= max(th1, n1) + 1e-9 for x in jumps):
            n1, nd1 = th1, dth1
            for _ in range(JUMP_SUBSTEPS):
                n1, nd1 = rk4(n1, nd1, dt / JUMP_SUBSTEPS)
        if nd1 <= 0 and n1 < x1:
            result.update(caught=False, reason="the take-off swing stalls before the release angle",
                          phase_at_end="takeoff", miss_m=float("inf"))
            return result
        if n1 >= x1:
            if release == "tick":
                th1, dth1, t = n1, nd1, t + dt
            else:
                # locate the crossing with a Hermite in time, then step there exactly
                lo, hi = 0.0, dt
                for _ in range(50):
                    mid = 0.5 * (lo + hi)
                    if rk4(th1, dth1, mid)[0] < x1:
                        lo = mid
                    else:
                        hi = mid
                th1, dth1 = rk4(th1, dth1, 0.5 * (lo + hi))
                t += 0.5 * (lo + hi)
            break
        th1, dth1, t = n1, nd1, t + dt
        if t > 20:
            result.update(caught=False, reason="take-off did not reach the release angle in 20 s",
                          phase_at_end="takeoff", miss_m=float("inf"))
            return result
    _, phi, dphi, _ = constrained(th1, dth1)
    rel = Release(th1, phi, dth1, dphi * dth1)
    planned = np.array([plan["theta10"], plan["theta20"], plan["dtheta10"], plan["dtheta20"]])
    result["takeoff_time_s"] = t
    result["release"] = rel.as_tuple()
    result["release_error"] = tuple(float(v) for v in np.array(rel.as_tuple()) - planned)

    # flight
    d, h = plan["d"], plan["h"]
    if correct:
        sol = solve_flight(m, rel, d, h, plan["theta2f"], plan["tf"])
        if sol is None:
            result.update(caught=False, reason="the in-flight re-plan found no catch from this release",
                          phase_at_end="flight", miss_m=float("inf"))
            return result
        th2f, tf = sol[0], sol[1]
        result["correction"] = {"dtheta2f": th2f - plan["theta2f"], "dtf": tf - plan["tf"]}
        prof = lambda tt: c1_profile(tt, tf, rel.th2, th2f, rel.dth2)
    else:
        tf = plan["tf"]
        fy = np.asarray(plan["fl_theta2"], float)
        fm = np.asarray(plan["fl_dtheta2"], float)
        prof = lambda tt: hermite_array(0.0, tf, fy, fm, np.minimum(tt, tf))
    H = float(m.momentum(rel.th2, rel.dth1, rel.dth2))
    xc0, yc0 = m.com(rel.th1, rel.th2)
    vx, vy = m.com_velocity(*rel.as_tuple())
    fdt = flight_dt or dt
    nsteps = int(math.ceil(tf / fdt))
    ts = np.linspace(0.0, tf, nsteps + 1)
    # the step ends and midpoints in one evaluation: theta1' = (H - M12 theta2') / M11 along the profile
    tt = np.empty(2 * nsteps + 1)
    tt[0::2] = ts
    tt[1::2] = 0.5 * (ts[:-1] + ts[1:])
    th2t, dth2t, ddth2t = prof(tt)
    rate, _, tau_t = m.flight_rates(H, th2t, dth2t, ddth2t)
    th1f = rel.th1 + float(np.sum(np.diff(ts) / 6 * (rate[0:-1:2] + 4 * rate[1::2] + rate[2::2])))
    peak_fl = float(np.max(np.abs(tau_t[1:])))
    max_rate_fl = float(np.max(np.abs(dth2t[1:])))
    max_th2 = max(max_th2, float(np.max(np.abs(th2t[1:]))))
    xc = xc0 + vx * tf
    yc = yc0 + vy * tf - 0.5 * m.g * tf ** 2
    th2_end = float(th2t[-1])
    xt, yt = m.tip2(xc, yc, th1f, th2_end)
    miss = math.hypot(xt - d, yt - h)
    lim = robot
    within = (max(peak_to, peak_fl) <= lim.tau_max and max(max_rate_to, max_rate_fl) <= lim.rate_max
              and max_th2 <= lim.theta2_max)
    result.update(miss_m=miss, caught=bool(miss <= tol), phase_at_end="catch" if miss <= tol else "flight",
                  reason="" if miss <= tol else f"gripper 2 misses bar B by {miss * 1e3:.1f} mm",
                  theta1f=th1f, tf=tf, peak_torque_takeoff=peak_to, peak_torque_flight=peak_fl,
                  peak_torque=max(peak_to, peak_fl), max_rate=max(max_rate_to, max_rate_fl),
                  max_abs_theta2=max_th2, within_limits=bool(within))
    return result


def catch_impact(m, th1, th2, dth1, dth2, vcx, vcy):
    """The catch as a plastic impact at gripper 2 (its velocity set to zero, no impulsive shoulder torque):
    returns (energy above hanging at rest on bar B just after the catch, J; gripper-2 speed before it, m/s).

    Coordinates q = (gripper-2 position, a = theta1 + theta2, b = theta1) of the free chain; the impact is
    the M-orthogonal projection of q' onto gripper 2 at rest, q'+ = q' - M^-1 J^T (J M^-1 J^T)^-1 J q'."""
    r = m.robot
    ua = np.array([math.cos(th1 + th2), math.sin(th1 + th2)])    # d u(a) / da
    ub = np.array([math.cos(th1), math.sin(th1)])
    # CoM velocities as linear maps of q' = (gx', gy', a', b')
    Jc2 = np.zeros((2, 4)); Jc2[:, :2] = np.eye(2); Jc2[:, 2] = -(r.l2 - r.lc2) * ua
    Jsh = np.zeros((2, 4)); Jsh[:, :2] = np.eye(2); Jsh[:, 2] = -r.l2 * ua
    Jc1 = Jsh.copy(); Jc1[:, 3] = -(r.l1 - r.lc1) * ub
    Mq = r.m2 * Jc2.T @ Jc2 + r.m1 * Jc1.T @ Jc1
    Mq[2, 2] += r.I2
    Mq[3, 3] += r.I1
    # gripper-2 velocity from the CoM velocity and the rates (tip = CoM + alpha u(theta1) + beta u(theta1+theta2))
    g2 = np.array([vcx, vcy]) + m.alpha * ub * dth1 + m.beta * ua * (dth1 + dth2)
    qd = np.array([g2[0], g2[1], dth1 + dth2, dth1])
    J = np.zeros((2, 4)); J[:, :2] = np.eye(2)
    Mi = np.linalg.inv(Mq)
    qp = qd - Mi @ J.T @ np.linalg.solve(J @ Mi @ J.T, J @ qd)
    ke = 0.5 * qp @ Mq @ qp
    # potential relative to bar B, above hanging straight down from it
    yc2 = -(r.l2 - r.lc2) * (-math.cos(th1 + th2))
    ysh = -r.l2 * (-math.cos(th1 + th2))
    yc1 = ysh - (r.l1 - r.lc1) * (-math.cos(th1))
    pe = r.g * (r.m2 * yc2 + r.m1 * yc1) + r.g * (r.m2 * (r.l2 - r.lc2) + r.m1 * (r.l2 + r.l1 - r.lc1))
    return float(ke + pe), float(np.hypot(*g2))


def catch_arrays(m, th1, th2, dth1, dth2, vcx, vcy):
    """Vectorised catch (the same plastic impact as catch_impact), in bar B's frame just after it
    (ricochet.plan.catch): (energy on bar B, J; theta1' and theta2', rad/s)."""
    r = m.robot
    th1, th2, dth1, dth2, vcx, vcy = np.broadcast_arrays(*(np.asarray(v, float) for v in
                                                          (th1, th2, dth1, dth2, vcx, vcy)))
    a = th1 + th2
    ua = np.stack([np.cos(a), np.sin(a)], -1)
    ub = np.stack([np.cos(th1), np.sin(th1)], -1)
    n = th1.shape
    eye = np.broadcast_to(np.eye(2), n + (2, 2))
    Jc2 = np.zeros(n + (2, 4)); Jc2[..., :2] = eye; Jc2[..., 2] = -(r.l2 - r.lc2) * ua
    Jsh = np.zeros(n + (2, 4)); Jsh[..., :2] = eye; Jsh[..., 2] = -r.l2 * ua
    Jc1 = Jsh.copy(); Jc1[..., 3] = -(r.l1 - r.lc1) * ub
    T = lambda x: np.swapaxes(x, -1, -2)
    Mq = r.m2 * T(Jc2) @ Jc2 + r.m1 * T(Jc1) @ Jc1
    Mq[..., 2, 2] += r.I2
    Mq[..., 3, 3] += r.I1
    g2 = np.stack([vcx, vcy], -1) + m.alpha * ub * dth1[..., None] + m.beta * ua * (dth1 + dth2)[..., None]
    qd = np.concatenate([g2, (dth1 + dth2)[..., None], dth1[..., None]], -1)
    Mi = np.linalg.inv(Mq)
    lam = np.linalg.solve(Mi[..., :2, :2], g2[..., None])[..., 0]
    qp = qd - (Mi[..., :, :2] @ lam[..., None])[..., 0]
    ke = 0.5 * np.einsum("...i,...ij,...j->...", qp, Mq, qp)
    yc2 = (r.l2 - r.lc2) * np.cos(a)
    yc1 = r.l2 * np.cos(a) + (r.l1 - r.lc1) * np.cos(th1)
    pe = r.g * (r.m2 * yc2 + r.m1 * yc1) + r.g * (r.m2 * (r.l2 - r.lc2) + r.m1 * (r.l2 + r.l1 - r.lc1))
    return ke + pe, qp[..., 2], qp[..., 3] - qp[..., 2]
