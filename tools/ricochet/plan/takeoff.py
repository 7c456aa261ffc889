"""The take-off planner: a leap the firmware can reach and fly (docs/takeoff.md).

The firmware pumps on theta2 = k theta1 + b to an energy e_pump, then at the back extreme (theta1 = -A, at rest)
switches to the take-off constraint theta2 = phi(theta1), releases when theta1 crosses theta10, and flies the C1
flight profile to the catch. Along phi the swing is a 1-DOF system, so the release state is what that system
reaches at theta10, not a free choice; the planner therefore chooses the shape, not the state:

  phi(theta1) = k theta1 + b + sum_{j=2..N} c_j B_{j,N}(s),   s = (theta1 + A) / (theta10 + A)

(Bernstein polynomials; the missing j = 0, 1 keep phi and phi' continuous with the pump constraint at -A) and
the flight's end (theta2f, tf), over x = (A, theta10, c_2..c_N, theta2f, tf), minimising the peak shoulder torque
(an epigraph variable z) plus a small weight on the pumped energy, subject to: gripper 2 on bar B at tf (two
equalities), |tau|, |theta2'|, |theta2| within the limits (with margins) along the take-off and the flight, the
swing never stalling before release, the constrained dynamics staying regular, and room for the in-flight
correction (for a late release, 1 % rate and shoulder errors the re-plan of (theta2f, tf) stays small and one
Newton step of it lands near the bar). NLopt's SLSQP solves it from a few seeds (natural release, backward whips,
forward bends for a somersault, folded releases) whose flights are found by a scan over tf, first without the
correction rows, then with them; the catch is then polished by Newton to 1e-12 m and the plan is flown once in
the reduced model from its own float32 tables (leapsim.simulate) before it is returned.
"""
import math
import time
from dataclasses import dataclass, field, asdict
from math import comb

import nlopt
import numpy as np

from ricochet.plan import leapsim, profiles
from ricochet.plan.leapsim import Model, Release
from ricochet.params import load


class InfeasibleCourse(ValueError):
    """No reachable take-off and catch within the limits for this course; the message says why."""


@dataclass
class Margins:
    """Headroom kept below the robot's limits so tracking error and the in-flight correction have room."""
    torque: float = 0.90        # plan |tau| <= torque * tau_max
    rate: float = 0.85          # plan |theta2'| <= rate * rate_max
    angle: float = 0.087        # plan |theta2| <= theta2_max - angle (rad, 5 deg)
    min_rate: float = 0.5       # theta1' >= this (rad/s) beyond the first 10 % of the take-off
    energy_frac: float = 0.95   # e_pump <= energy_frac * (energy of the highest swing on theta2 = k theta1 + b
    #                             below the bar: 35.9 J for TABLE I, k = 0.5); the firmware refuses above
    #                             0.95 of standing straight on the bar (phase.c E_CAP_FRAC: 37.3 J)
    tick_dtheta1: float = 0.015  # release later along the swing than planned by this (rad): a tick plus timing
    corr_theta2f: float = 0.3   # largest first-order in-flight correction of theta2f for those errors (rad)
    corr_tf: float = 0.05       # and of tf (s)
    corr_step_miss: float = 0.01  # one Newton step of the correction for those errors lands within this (m)
    pump_error: float = 0.15    # the pump may stop this far from its target energy (J): the plan must still be
    #                             caught with the in-flight correction (checked in the reduced model)
    catch_bend: float = 0.35    # |theta2f| >= this (rad): a catch at full stretch (theta2f = 0) is a fold of the
    #                             catch equations, where a small release error leaves no catch at all


@dataclass
class TakeoffPlan:
    d: float
    h: float
    k: float
    b: float
    e_pump: float
    A: float                 # back extreme of the pumped swing, theta1 = -A
    theta1_to: float
    theta10: float
    theta20: float
    dtheta10: float
    dtheta20: float
    theta1f: float
    theta2f: float
    tf: float
    v0: float
    beta0: float
    H0: float
    coeffs: list             # Bernstein c_2..c_N of phi on top of the pump constraint
    to_theta2: list
    to_slope: list
    fl_theta2: list
    fl_dtheta2: list
    peak_torque_takeoff: float
    peak_torque_flight: float
    max_rate: float
    max_abs_theta2: float
    takeoff_time_s: float
    body_turns: int          # whole extra turns of link 1 in flight (somersaults)
    strategy: str            # the seed family the optimum came from
    catch_speed: float       # gripper 2 speed at the catch, m/s (the bar is at rest)
    catch_energy: float      # energy above hanging at rest on bar B just after the catch (plastic impact), J
    plan_time_s: float
    verify: dict = field(default_factory=dict)
    robust: bool = True      # the in-flight correction margins (Margins.tick_dtheta1 .. corr_step_miss) hold

    def fields(self):
        """The plan container's fields (docs/plan-container.md)."""
        keys = ("d", "h", "k", "b", "e_pump", "theta1_to", "theta10", "theta20", "dtheta10", "dtheta20",
                "theta1f", "theta2f", "tf", "v0", "beta0", "H0", "to_theta2", "to_slope", "fl_theta2",
                "fl_dtheta2")
        return {k: getattr(self, k) for k in keys}

    def to_json(self):
        out = asdict(self)
        out["peak_torque"] = max(self.peak_torque_takeoff, self.peak_torque_flight)
        return out


def bernstein(n, s):
    """B_{j,n}(s) and its first two derivatives in s, each of shape (len(s), n + 1)."""
    s = np.asarray(s, float)

    def basis(deg):
        if deg < 0:
            return np.zeros((len(s), 0))
        return np.stack([comb(deg, j) * s ** j * (1 - s) ** (deg - j) for j in range(deg + 1)], axis=1)

    B = basis(n)
    B1 = basis(n - 1)
    dB = np.zeros_like(B)
    for j in range(n + 1):
        dB[:, j] = n * ((B1[:, j - 1] if j >= 1 else 0) - (B1[:, j] if j <= n - 1 else 0))
    B2 = basis(n - 2)
    ddB = np.zeros_like(B)
    for j in range(n + 1):
        acc = 0
        for i, cf in ((j - 2, 1), (j - 1, -2), (j, 1)):
            if 0 <= i <= n - 2:
                acc = acc + cf * B2[:, i]
        ddB[:, j] = n * (n - 1) * acc
    return B, dB, ddB


class _Problem:
    """The optimisation problem for one course; x = (A, theta10, c_2..c_N, theta2f, tf, z)."""

    def __init__(self, robot, d, h, k, b, degree, margins, n_grid=801, n_check=30, n_flight_check=24):
        self.robot, self.m = robot, Model(robot)
        self.d, self.h, self.k, self.b = d, h, k, b
        self.N = degree
        self.mg = margins
        self.s = np.linspace(0.0, 1.0, n_grid)
        B, dB, ddB = bernstein(degree, self.s)
        self.B, self.dB, self.ddB = B[:, 2:], dB[:, 2:], ddB[:, 2:]
        self.ic = np.unique(np.linspace(0, n_grid - 1, n_check + 1).astype(int))
        self.iprog = self.ic[self.s[self.ic] >= 0.1]
        self.nfc = n_flight_check
        self.nc = degree - 1
        self.nx = 2 + self.nc + 3
        self.a_top = self.m.pump_top(k, b)
        self.e_top = float(self.m.potential(-self.a_top, b - k * self.a_top))
        self.e_max = margins.energy_frac * self.e_top
        self.A_max = self.m.pump_amplitude(self.e_max, k, b)
        self.A_min = 0.25
        self.theta_lim = robot.theta2_max - margins.angle
        self.rate_lim = margins.rate * robot.rate_max
        self.tau_scale = robot.tau_max
        self._cache_key, self._cache_val = None, None
        self.robust = True
        # the optimiser keeps every row but the peak-torque epigraph this far inside its limit; the verdict
        # (accept) judges the nominal rows, so an optimum that SLSQP leaves a hair outside its own constraints
        # still passes, and a 1e-9 m change of the course (or another CPU's last bit) cannot flip it
        self.backoff = 0.0
        self.ntau = 2 * (len(self.ic) + n_flight_check + 1)

    # -- the shape and its take-off swing --
    def shape(self, A, th10, c):
        L = th10 + A
        th = -A + L * self.s
        phi = self.k * th + self.b + self.B @ c
        dphi = self.k + (self.dB @ c) / L
        ddphi = (self.ddB @ c) / L ** 2
        return th, phi, dphi, ddphi

    def takeoff(self, A, th10, c):
        th, phi, dphi, ddphi = self.shape(A, th10, c)
        w, ddth1, tau, D = leapsim.takeoff_exact(self.m, th, phi, dphi, ddphi)
        return th, phi, dphi, ddphi, w, tau, D

    def release(self, A, th10, c):
        th, phi, dphi, _, w, _, _ = self.takeoff(A, th10, c)
        v = math.sqrt(max(2 * w[-1], 0.0))
        return Release(float(th[-1]), float(phi[-1]), v, float(dphi[-1]) * v)

    def unpack(self, x):
        return x[0], x[1], np.asarray(x[2:2 + self.nc]), x[2 + self.nc], x[3 + self.nc], x[4 + self.nc]

    # -- constraints: equalities (the catch) and inequalities (<= 0), both scaled to O(1); batched over rows of X --
    def constraints_batch(self, X):
        with np.errstate(all="ignore"):
            return self._constraints_batch(np.atleast_2d(X))

    def _constraints_batch(self, X):
        A, th10 = X[:, 0:1], X[:, 1:2]
        c = X[:, 2:2 + self.nc]
        th2f, tf, z = X[:, 2 + self.nc], X[:, 3 + self.nc], X[:, 4 + self.nc:5 + self.nc]
        L = th10 + A
        th = -A + L * self.s
        phi = self.k * th + self.b + c @ self.B.T
        dphi = self.k + (c @ self.dB.T) / L
        ddphi = (c @ self.ddB.T) / L ** 2
        w, _, tau, D = leapsim.takeoff_exact(self.m, th, phi, dphi, ddphi)
        v = np.sqrt(np.maximum(2 * w, 0.0))
        r1, r2, r3, r4 = th[:, -1], phi[:, -1], v[:, -1], dphi[:, -1] * v[:, -1]
        rx, ry, _, _ = leapsim.flight_end_arrays(self.m, r1, r2, r3, r4, self.d, self.h, th2f, tf)
        corr = (self.correction_size(r1, r2, r3, r4, th2f, tf, w, dphi, ddphi, th) if self.robust
                else np.zeros((len(r1), 0)))
        f2, fr, ftau = leapsim.flight_profile_stats(self.m, Release(r1, r2, r3, r4), th2f, tf, self.nfc)
        i = self.ic
        T = self.tau_scale
        rate_to = dphi[:, i] * v[:, i]
        vm2 = self.mg.min_rate ** 2
        ineq = np.concatenate([
            tau[:, i] / T - z, -tau[:, i] / T - z, ftau / T - z, -ftau / T - z,
            rate_to / self.rate_lim - 1, -rate_to / self.rate_lim - 1, fr / self.rate_lim - 1, -fr / self.rate_lim - 1,
            phi[:, i] / self.theta_lim - 1, -phi[:, i] / self.theta_lim - 1,
            f2 / self.theta_lim - 1, -f2 / self.theta_lim - 1,
            (vm2 - 2 * w[:, self.iprog]) / vm2,
            (0.3 - D[:, i]) / 0.3,
            corr - 1.0,
        ], axis=1)
        ineq[:, self.ntau:] += self.backoff
        eq = np.stack([rx, ry], axis=1)
        # a shape whose constrained swing breaks down (D -> 0, overflow) reads as a large violation, not NaN
        bad = ~(np.all(np.isfinite(ineq), axis=1) & np.all(np.isfinite(eq), axis=1))
        if np.any(bad):
            ineq[bad] = np.where(np.isfinite(ineq[bad]), ineq[bad], 1e3)
            eq[bad] = np.where(np.isfinite(eq[bad]), eq[bad], 1e3)
        return eq, ineq

    def correction_size(self, r1, r2, r3, r4, th2f, tf, w, dphi, ddphi, th):
        """How far the in-flight correction must move (theta2f, tf) for the release errors the firmware will
        meet, to first order: dy = -J^-1 R p, with J = d(catch)/d(theta2f, tf), R = d(catch)/d(release) and p
        one of: a later release along the swing (a control tick plus timing), a 1 % error in the release rates,
        a shoulder offset with a rate error. Returns, per row and error, (dtheta2f / 0.3 rad)^2 + (dtf / 0.05 s)^2,
        then (the miss after one such Newton step / corr_step_miss)^2;
        near a fold of the catch equations (no catch for a slightly weaker throw) J is singular and this blows up.
        """
        mg = self.mg
        base = np.stack([r1, r2, r3, r4, th2f, tf], axis=1)
        eps = np.array([1e-6, 1e-6, 1e-5, 1e-5, 1e-6, 1e-6])
        X = np.repeat(base[:, None, :], 7, axis=1)
        X[:, 1:, :] += np.diag(eps)[None, :, :]
        rx, ry, _, _ = leapsim.flight_end_arrays(self.m, *(X[..., j] for j in range(4)), self.d, self.h,
                                                 X[..., 4], X[..., 5])
        R = np.stack([rx, ry], axis=-1)                       # (nb, 7, 2)
        D = (R[:, 1:, :] - R[:, :1, :]) / eps[None, :, None]  # (nb, 6, 2): d(catch)/d(each variable)
        Jr = np.transpose(D[:, :4, :], (0, 2, 1))             # (nb, 2, 4)
        Jy = np.transpose(D[:, 4:, :], (0, 2, 1))             # (nb, 2, 2)
        # release errors: along the swing (a later release by tick_dtheta1), the rates x (1 +- 1 %), the shoulder
        # off by +-(0.01 rad, 0.2 rad/s)
        v = np.maximum(r3, 1e-3)
        th1dd = self._release_accel(w, dphi, ddphi, th)
        z = np.zeros_like(v)
        along = np.stack([np.ones_like(v), dphi[:, -1], th1dd / v,
                          (ddphi[:, -1] * v * v + dphi[:, -1] * th1dd) / v], axis=1) * mg.tick_dtheta1
        rates = np.stack([z, z, 0.01 * r3, 0.01 * r4], axis=1)
        shoulder = np.stack([z, 0.01 + z, z, 0.2 + z], axis=1)
        # J^-1 by its adjugate: a singular J (a fold of the catch equations) gives inf rows, read as violations
        det = Jy[:, 0, 0] * Jy[:, 1, 1] - Jy[:, 0, 1] * Jy[:, 1, 0]
        adj = np.stack([np.stack([Jy[:, 1, 1], -Jy[:, 0, 1]], -1), np.stack([-Jy[:, 1, 0], Jy[:, 0, 0]], -1)], 1)
        Jinv = adj / det[:, None, None]
        out, rel1, y1 = [], [], []
        for p in (along, rates, -rates, shoulder, -shoulder):
            dy = -np.einsum("bij,bjk,bk->bi", Jinv, Jr, p)
            out.append((dy[:, 0] / mg.corr_theta2f) ** 2 + (dy[:, 1] / mg.corr_tf) ** 2)
            rel1.append(base[:, :4] + p)
            y1.append(base[:, 4:] + dy)
        # ... and one Newton step of the correction from the plan must land near the bar (it does not when a
        # fold of the catch equations, where the catch disappears, is close)
        rel1, y1 = np.stack(rel1, axis=1), np.stack(y1, axis=1)
        ex, ey, _, _ = leapsim.flight_end_arrays(self.m, *(rel1[..., j] for j in range(4)), self.d, self.h,
                                                 y1[..., 0], y1[..., 1])
        out.append((ex ** 2 + ey ** 2) / mg.corr_step_miss ** 2)
        return np.concatenate([np.stack(out[:5], axis=1), out[5]], axis=1)

    def _release_accel(self, w, dphi, ddphi, th):
        """theta1'' at the release from the last two grid points of w (dw/dtheta1 = theta1'')."""
        return (w[:, -1] - w[:, -2]) / (th[:, -1] - th[:, -2])

    def constraints(self, x):
        eq, ineq = self.constraints_batch(np.asarray(x, float)[None, :])
        return eq[0], ineq[0]

    def objective(self, x):
        A, z = x[0], x[-1]
        e = float(self.m.potential(-A, self.b - self.k * A))
        return z + 0.02 * e / self.e_top

    def _jac(self, x):
        """Constraint values and forward-difference Jacobians, all nx + 1 points in one batched evaluation."""
        key = (x.tobytes(), self.robust, self.backoff)
        if key == self._cache_key:
            return self._cache_val
        hs = 1e-7 * np.maximum(1.0, np.abs(x))
        X = np.vstack([x, x + np.diag(hs)])
        eq, ineq = self.constraints_batch(X)
        Je = ((eq[1:] - eq[0]) / hs[:, None]).T
        Ji = ((ineq[1:] - ineq[0]) / hs[:, None]).T
        self._cache_key, self._cache_val = key, (eq[0], ineq[0], Je, Ji)
        return self._cache_val

    def bounds(self):
        lo = [self.A_min, -0.3] + [-6.0] * self.nc + [-self.theta_lim, 0.1, 0.0]
        hi = [self.A_max, 2.6] + [6.0] * self.nc + [self.theta_lim, 2.5, self.mg.torque]
        return np.array(lo), np.array(hi)

    def violation(self, x):
        """(largest catch residual, largest inequality row) of the nominal rows (no back-off): feasible when both
        are ~0 or below."""
        backoff, self.backoff = self.backoff, 0.0
        try:
            eq, ineq = self.constraints(x)
        finally:
            self.backoff = backoff
        return float(np.max(np.abs(eq))), float(np.max(ineq))

    def accept(self, x, tol=1e-4):
        """The verdict on an optimiser's point: the catch polished by Newton on (theta2f, tf) (as _finish does),
        the epigraph variable set to the polished peak torque, then every nominal row within tol. Returns the
        polished x, or None."""
        A, th10, c, th2f, tf, _ = self.unpack(x)
        sol = leapsim.solve_flight(self.m, self.release(A, th10, c), self.d, self.h, th2f, tf)
        if sol is None:
            return None
        xp = np.array(x, float)
        xp[2 + self.nc], xp[3 + self.nc] = sol[0], sol[1]
        xp[-1] = 0.0
        _, ineq = self.constraints(xp)
        xp[-1] = float(np.max(ineq[:self.ntau]))    # with z = 0 the epigraph rows read |tau| / tau_max
        ev, iv = self.violation(xp)
        return xp if ev <= 1e-9 and iv <= tol and xp[-1] <= self.mg.torque + tol else None

    def solve(self, x0, maxeval=400):
        lo, hi = self.bounds()
        j = 2 + self.nc                       # theta2f keeps its start's sign, at least catch_bend from 0
        if x0[j] >= 0:
            lo[j] = self.mg.catch_bend
        else:
            hi[j] = -self.mg.catch_bend
        x0 = np.clip(np.asarray(x0, float), lo, hi)
        opt = nlopt.opt(nlopt.LD_SLSQP, self.nx)
        opt.set_lower_bounds(lo)
        opt.set_upper_bounds(hi)

        last = [x0]

        def fobj(x, grad):
            last[0] = x.copy()
            f0 = self.objective(x)
            if grad.size:
                for j in range(len(x)):
                    hs = 1e-7 * max(1.0, abs(x[j]))
                    xp = x.copy()
                    xp[j] += hs
                    grad[j] = (self.objective(xp) - f0) / hs
            return f0

        def feq(result, x, grad):
            eq0, _, Je, _ = self._jac(x)
            result[:] = eq0 * 10.0
            if grad.size:
                grad[:] = Je * 10.0

        def fin(result, x, grad):
            _, in0, _, Ji = self._jac(x)
            result[:] = in0
            if grad.size:
                grad[:] = Ji

        neq = 2
        nin = len(self.constraints(x0)[1])
        opt.set_min_objective(fobj)
        opt.add_equality_mconstraint(feq, [1e-10] * neq)
        opt.add_inequality_mconstraint(fin, [1e-8] * nin)
        opt.set_xtol_rel(1e-7)
        opt.set_ftol_abs(1e-7)
        opt.set_maxeval(maxeval)
        try:
            x = opt.optimize(x0)
        except (nlopt.RoundoffLimited, RuntimeError, ValueError):
            x = last[0]   # SLSQP stopped on round-off: its last iterate is judged by the caller's feasibility check
        return np.asarray(x)


# Seed families by the release posture they aim at: theta20 and the shoulder/link rate ratio theta2'/theta1'.
# natural: stay on the swing constraint; whip: shoulder swung backwards fast just before release (lowers H);
# bend: bent forwards (spins the body: somersault); fold: tucked hard (folding against the centrifugal load adds
# energy and spins up the swing: the long leaps).
SEED_FAMILIES = (
    ("natural", None, None),
    ("whip", -0.3, -1.2), ("whip", 0.5, -1.2), ("whip", 1.0, -1.8), ("whip", 0.0, -2.0),
    ("bend", 1.3, 0.5), ("bend", 2.0, 0.5),
    ("fold", -1.6, -0.5), ("fold", -2.2, -0.5), ("fold", -2.6, 0.0), ("fold", -2.2, 0.0),
)
SEED_RELEASE_ANGLES = (0.4, 0.7, 1.0, 1.3)


def _seed_shapes(prob):
    """Seed take-off shapes (family, A, theta10, c) at the highest pumped swing: for each family and release
    angle, the cubic in s with the family's release angle and rate ratio, projected on the Bernstein basis."""
    s = prob.s
    P = np.linalg.pinv(prob.B)
    seeds = []
    A = prob.A_max
    for th10 in SEED_RELEASE_ANGLES:
        L = th10 + A
        for name, th20, ratio in SEED_FAMILIES:
            if th20 is None:
                E, W = 0.0, 0.0
            else:
                E, W = th20 - (prob.k * th10 + prob.b), (ratio - prob.k) * L
            g = (3 * E - W) * s ** 2 + (W - 2 * E) * s ** 3   # g(0) = g'(0) = 0, g(1) = E, dg/ds(1) = W
            seeds.append((name, A, th10, P @ g))
    return seeds


def flight_candidates(m, rel, d, h, n_tf=160):
    """All flights (theta2f, tf) from a release that bring gripper 2 onto bar B, by a scan over tf.

    At each tf the CoM is on the release parabola; its distance rho to the bar fixes |theta2f| (law of
    cosines on the tip offset alpha u(theta1) + beta u(theta1 + theta2)); the direction then fixes the theta1 the
    catch needs, and the rotation integral (6) gives the theta1 the flight reaches. Sign changes of the
    difference (modulo 2 pi) are refined by Newton (leapsim.solve_flight)."""
    xc0, yc0 = m.com(rel.th1, rel.th2)
    vx, vy = m.com_velocity(*rel.as_tuple())
    H = float(m.momentum(rel.th2, rel.dth1, rel.dth2))
    tf = np.linspace(0.12, 2.5, n_tf)
    xc = xc0 + vx * tf
    yc = yc0 + vy * tf - 0.5 * m.g * tf ** 2
    dx, dy = d - xc, h - yc
    rho = np.hypot(dx, dy)
    al, be = m.alpha, m.beta
    cosq = (rho ** 2 - al ** 2 - be ** 2) / (2 * al * be)
    ok = np.abs(cosq) <= 1
    out = []
    if not np.any(ok):
        return out
    ang = np.arctan2(dx, -dy)              # direction of the bar from the CoM, from the downward vertical
    gx, gw = leapsim._GL_X, leapsim._GL_W
    for sign in (1.0, -1.0):
        q = sign * np.arccos(np.clip(cosq, -1, 1))
        need = ang - np.arctan2(be * np.sin(q), al + be * np.cos(q))
        t = 0.5 * tf[:, None] * (gx[None, :] + 1)
        th2, dth2, _ = leapsim.c1_profile(t, tf[:, None], rel.th2, q[:, None], rel.dth2)
        dth1, _, _ = m.flight_rates(H, th2, dth2, 0.0)
        reach = rel.th1 + 0.5 * tf * (dth1 @ gw)
        e = np.angle(np.exp(1j * (need - reach)))
        for j in range(n_tf - 1):
            if ok[j] and ok[j + 1] and e[j] * e[j + 1] <= 0 and abs(e[j] - e[j + 1]) < 1.0:
                f = e[j] / (e[j] - e[j + 1])
                g0 = (q[j] + f * (q[j + 1] - q[j]), tf[j] + f * (tf[j + 1] - tf[j]))
                sol = leapsim.solve_flight(m, rel, d, h, g0[0], g0[1])
                if sol is not None and abs(sol[0]) < math.pi:
                    out.append((sol[0], sol[1]))
    uniq = []
    for c in out:
        if all(abs(c[0] - u[0]) + abs(c[1] - u[1]) > 1e-6 for u in uniq):
            uniq.append(c)
    return uniq


def _score(prob, x):
    """Quick rank of a start point: the peak torque, plus heavy weight on any limit violation."""
    eq, ineq = prob.constraints(np.concatenate([x[:-1], [0.0]]))
    # with z = 0 the torque rows read |tau| / tau_max; the other rows are violations when > 0
    peak = float(np.max(ineq[:prob.ntau]))
    other = float(np.max(np.maximum(ineq[prob.ntau:], 0.0)))
    return peak + 10.0 * other, peak


def plan_takeoff(d, h, robot=None, k=0.5, b=0.0, degree=8, n_takeoff=64, n_flight=64, margins=None,
                 n_starts=3, n_solutions=1, max_starts=10, enough_starts=4, give_up_starts=10, stage2_rounds=4,
                 stage2_backoff=0.02, verify=True):
    """Plan one leap from bar A to bar B = (d, h): returns a TakeoffPlan or raises InfeasibleCourse."""
    t_start = time.perf_counter()
    robot = robot or load()
    margins = margins or Margins()
    for name, v in (("d", d), ("h", h), ("k", k), ("b", b)):
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InfeasibleCourse(f"{name} = {v!r} is not a finite number")
    if not 0.5 <= d <= 10:
        raise InfeasibleCourse(f"d = {d} m is outside the plan container's range 0.5..10 m")
    if not -2 <= h <= 2:
        raise InfeasibleCourse(f"h = {h} m is outside the plan container's range -2..2 m")
    if not -2 <= k <= 2 or not -1 <= b <= 1:
        raise InfeasibleCourse(f"swing constraint k = {k}, b = {b} outside -2..2, -1..1")
    gap = math.hypot(d, h)
    reach = robot.l1 + robot.l2
    if gap <= reach:
        raise InfeasibleCourse(f"bar B is {gap:.2f} m away, within the robot's reach {reach:.2f} m: "
                               f"no flight is needed (or possible without hitting it)")
    prob = _Problem(robot, d, h, k, b, degree, margins)

    # starts: every seed whose release has an exact flight to bar B (ranked by peak torque and violations),
    # and seeds whose CoM parabola passes near the bar (the flight's end set at the closest approach)
    exact, near = [], []
    tfs = np.linspace(0.12, 2.5, 400)
    for name, A, th10, c in _seed_shapes(prob):
        th, phi, dphi, _, w, _, D = prob.takeoff(A, th10, c)
        if np.any(w[prob.iprog] <= 0) or np.any(D < 0.3):
            continue
        v = math.sqrt(2 * w[-1])
        rel = Release(float(th[-1]), float(phi[-1]), v, float(dphi[-1]) * v)
        cands = flight_candidates(prob.m, rel, d, h)
        for th2f, tf in cands:
            x = np.concatenate([[A, th10], c, [th2f, tf, 1.0]])
            exact.append((_score(prob, x)[0], name, x))
        if not cands:
            xc0, yc0 = prob.m.com(rel.th1, rel.th2)
            vx, vy = prob.m.com_velocity(*rel.as_tuple())
            rho = np.hypot(d - xc0 - vx * tfs, h - yc0 - vy * tfs + 0.5 * prob.m.g * tfs ** 2)
            j = int(np.argmin(rho))
            if rho[j] < 2.0:
                for q in (-1.0, 1.0):
                    x = np.concatenate([[A, th10], c, [q, tfs[j], 1.0]])
                    near.append((_score(prob, x)[0] + rho[j], name, x))
    if not exact and not near:
        raise InfeasibleCourse(f"no seed take-off throws the CoM within reach of bar B at d = {d}, h = {h} "
                               f"(highest swing below the bar {prob.e_max:.1f} J)")
    exact.sort(key=lambda s_: s_[0])
    near.sort(key=lambda s_: s_[0])
    starts = exact[:n_starts] + near[:max(n_starts - len(exact[:n_starts]), 2)] + \
        exact[n_starts:max_starts] + near[max(n_starts - len(exact[:n_starts]), 2):max_starts]
    # per start, stage 1: the leap without the robustness rows (a smooth landscape, fast); stage 2: from its
    # optimum, the same problem with the in-flight-correction rows (Margins.tick_dtheta1 .. corr_step_miss).
    # Starts are taken in rank order until n_solutions robust plans are found (one once enough_starts are
    # tried), or max_starts are spent, or give_up_starts are tried with a reachable (not robust) plan in hand.
    stage1, best, found = [], None, 0
    for tried, (sc, name, x0) in enumerate(starts[:max_starts]):
        # counted, not timed, so the same course always gets the same plan
        if found >= n_solutions or (found and tried >= enough_starts) or (stage1 and tried >= give_up_starts):
            break
        x0 = x0.copy()
        x0[-1] = margins.torque
        prob.robust = False
        x1 = prob.solve(x0)
        ev, iv = prob.violation(x1)
        if ev > 1e-6 or iv > 1e-4:
            continue
        stage1.append((prob.objective(x1), name, x1))
        # stage 2 aims inside the rows by stage2_backoff and is judged on the nominal rows (prob.accept); SLSQP
        # can stall a hair short of its own constraints (its quasi-Newton model worn out by the max-type rows),
        # so a round that ends outside is restarted from where it stopped while it keeps halving the violation
        # (issue 9: without both, d = 8, h = 0.5 flipped with 1e-9 m of input)
        prob.robust, prob.backoff = True, stage2_backoff
        x, prev, xa = x1, math.inf, None
        for _ in range(stage2_rounds):
            x = prob.solve(x, maxeval=200)
            xa = prob.accept(x)
            viol = max(prob.violation(x))
            if xa is not None or viol > 0.5 * prev:
                break
            prev = viol
        prob.backoff = 0.0
        if xa is not None and _corrects(prob, xa, name, n_takeoff, n_flight):
            x = xa
            found += 1
            f = prob.objective(x)
            if best is None or f < best[0]:
                best = (f, name, x)
    robust = best is not None
    if best is None and stage1:
        # reachable, but no start kept the correction margins: fly the least-torque reachable plan and say so
        # (plan.robust = False); the in-flight correction may still cope, the figures tell how well
        best = min(stage1, key=lambda s_: s_[0])
    if best is None:
        raise InfeasibleCourse(
            f"no take-off within the limits reaches bar B at d = {d}, h = {h}: from {len(starts)} starts the "
            f"optimiser found no point meeting the catch with |tau| <= {margins.torque * robot.tau_max:.1f} N m, "
            f"|theta2'| <= {prob.rate_lim:.1f} rad/s, |theta2| <= {math.degrees(prob.theta_lim):.0f} deg and "
            f"e_pump <= {prob.e_max:.1f} J")
    _, strategy, x = best
    plan = _finish(prob, x, strategy, n_takeoff, n_flight)
    plan.robust = robust
    plan.plan_time_s = time.perf_counter() - t_start
    if verify:
        sim = leapsim.simulate(robot, plan.fields(), dt=1e-3, release="exact")
        plan.verify = {k: sim[k] for k in ("miss_m", "caught", "release_error", "peak_torque", "within_limits")
                       if k in sim}
        if not sim["caught"] or not sim["within_limits"]:
            raise InfeasibleCourse(f"the planned leap d = {d}, h = {h} does not fly in the reduced model: "
                                   f"{sim.get('reason') or 'outside the limits'}")
    plan.plan_time_s = time.perf_counter() - t_start
    return plan


def _corrects(prob, x, strategy, n_takeoff, n_flight):
    """The margins' first-order check, confirmed the way the firmware flies: from the plan's own tables, a pump
    Margins.pump_error off its target either way and the release at the first 1 kHz tick past theta10, the
    in-flight re-plan still catches within the limits in the reduced model. (The first-order rows can pass near a
    fold of the catch equations where a slightly weaker throw has no catch at all.)"""
    f = _finish(prob, x, strategy, n_takeoff, n_flight).fields()
    for de in (-prob.mg.pump_error, prob.mg.pump_error):
        sim = leapsim.simulate(prob.robot, dict(f, e_pump=f["e_pump"] + de), release="tick", correct=True)
        if not (sim["caught"] and sim["within_limits"]):
            return False
    return True


def _finish(prob, x, strategy, n_takeoff, n_flight):
    """Polish the catch, sample the tables and collect the figures."""
    m, robot = prob.m, prob.robot
    A, th10, c, th2f, tf, _ = prob.unpack(x)
    rel = prob.release(A, th10, c)
    sol = leapsim.solve_flight(m, rel, prob.d, prob.h, th2f, tf)
    if sol is None:
        raise InfeasibleCourse("the optimiser's catch did not polish (Newton on theta2f, tf failed)")
    th2f, tf = sol[0], sol[1]
    # take-off table: -A on a node, two nodes of the pump constraint below it
    below = 2
    hstep = (th10 + A) / (n_takeoff - 1 - below)
    th1_to = -A - below * hstep
    grid = th1_to + hstep * np.arange(n_takeoff)
    grid[-1] = th10
    s = np.clip((grid + A) / (th10 + A), 0.0, None)
    Bt, dBt, _ = bernstein(prob.N, s)
    extra = Bt[:, 2:] @ c
    dextra = (dBt[:, 2:] @ c) / (th10 + A)
    extra[s <= 0] = 0.0
    dextra[s <= 0] = 0.0
    to_y = prob.k * grid + prob.b + extra
    to_m = prob.k + dextra
    _, fy, fdy = profiles.table({"tf": tf, "theta20": rel.th2, "theta2f": th2f, "dtheta20": rel.dth2}, n_flight, "c1")
    # figures
    th, phi, dphi, ddphi, w, tau, D = prob.takeoff(A, th10, c)
    f2, fr, ftau = leapsim.flight_profile_stats(m, rel, th2f, tf, 400)
    res, th1f, H0 = leapsim.flight_end(m, rel, prob.d, prob.h, th2f, tf)
    vx, vy = m.com_velocity(*rel.as_tuple())
    v = np.sqrt(np.maximum(2 * w, 0))
    # gripper-2 velocity at the catch (theta2' = 0 there)
    _, _, H = leapsim.flight_end(m, rel, prob.d, prob.h, th2f, tf)
    dth1f, _, _ = m.flight_rates(H, th2f, 0.0, 0.0)
    vxf, vyf = vx, vy - m.g * tf
    vtx = vxf + m.alpha * math.cos(th1f) * dth1f + m.beta * math.cos(th1f + th2f) * dth1f
    vty = vyf + m.alpha * math.sin(th1f) * dth1f + m.beta * math.sin(th1f + th2f) * dth1f
    e_pump = float(m.potential(-A, prob.b - prob.k * A))
    return TakeoffPlan(
        d=prob.d, h=prob.h, k=prob.k, b=prob.b, e_pump=e_pump, A=float(A), theta1_to=float(th1_to),
        theta10=float(th10), theta20=rel.th2, dtheta10=rel.dth1, dtheta20=rel.dth2, theta1f=float(th1f),
        theta2f=float(th2f), tf=float(tf), v0=math.hypot(vx, vy), beta0=math.atan2(vy, vx), H0=float(H0),
        coeffs=[float(v_) for v_ in c], to_theta2=[float(v_) for v_ in to_y], to_slope=[float(v_) for v_ in to_m],
        fl_theta2=[float(v_) for v_ in fy], fl_dtheta2=[float(v_) for v_ in fdy],
        peak_torque_takeoff=float(np.max(np.abs(tau))), peak_torque_flight=float(np.max(np.abs(ftau))),
        max_rate=float(max(np.max(np.abs(dphi * v)), np.max(np.abs(fr)))),
        max_abs_theta2=float(max(np.max(np.abs(phi)), np.max(np.abs(f2)))),
        takeoff_time_s=float(leapsim.takeoff_time(th, w)[-1]),
        body_turns=_turns(th10, th1f),
        strategy=strategy, catch_speed=math.hypot(vtx, vty),
        catch_energy=leapsim.catch_impact(m, th1f, th2f, float(dth1f), 0.0, vxf, vyf)[0], plan_time_s=0.0)


def _turns(th10, th1f):
    """Whole turns of link 1 in flight (somersaults): floor of its rotation over 2 pi, never negative."""
    return max(0, int(math.floor((th1f - th10) / (2 * math.pi))))


# ---- the plan container (docs/plan-container.md; the encoder is ricochet.can.container) ----
def encode_container(fields, plan_id=1, robot=None):
    """The plan container bytes for a plan's fields, flagged as the C1 flight profile."""
    from ricochet.can import container
    return container.encode(dict(fields, plan_id=plan_id, flags=container.FLAG_C1), robot=robot)
