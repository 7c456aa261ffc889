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

from ricochet.plan import catch, leapsim, profiles
from ricochet.plan.leapsim import Model, Release
from ricochet.params import load


class InfeasibleCourse(ValueError):
    """No reachable take-off and catch within the limits for this course; the message says why."""


# With a given start level e_start the objective is z + START_WEIGHT |e_pump - e_start| / e_top (docs/takeoff.md,
# 'From a given swing'): one e_top of pumping is worth START_WEIGHT of tau_max in peak torque
START_WEIGHT = 0.5
# stage 2's stopping rule: SLSQP stops once its iterate is feasible to these (catch rows x 10 in m, other rows
# scaled to O(1)) and f settles to STAGE2_FTOL. Stage 2 aims 2 % inside every row and the verdict polishes the
# catch by Newton and judges the nominal rows to 1e-4, so tighter stops only add iterations: (1e-10, 1e-8) took
# 2.2 times the CPU time of these over 16 random courses from the warm-start table, for the same plans within
# 0.05 N m of peak torque
STAGE2_CTOL = (1e-6, 1e-4)
STAGE2_FTOL = 1e-5
# the catch band (keep_band): other starts tried with its rows, nearest the band first, before the full search.
# One: over 128 chained leaps of 24 courses the nearest kept the band in 43 of the 44 leaps three starts kept it in,
# and the leaps that keep none took 1.1-2.5 s to try three
BAND_SEEDS = 1
# SLSQP's rows (_Problem.solve): those within SCREEN of active at the start (rows are scaled to O(1), <= 0 when
# met); again with those a result brings within SCREEN_NEAR, at most SCREEN_ROUNDS runs in all
SCREEN = 1.0
SCREEN_NEAR = 0.05
SCREEN_ROUNDS = 4
# a pinned pump energy (plan_takeoff(e_pump=...)) keeps A within this of its value (rad; SLSQP fails on equal
# bounds): e_pump within about 1e-5 J
PIN_WIDTH = 1e-6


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
    objective: float = 0.0   # the optimiser's objective at the plan (z + the energy term)
    e_start: float = None    # the swing level the plan was asked to start from (None: not given)
    search: str = "full"     # "table": stage 2 from the warm-start table; "full": the multi-start search;
    #                          "ricochet": a take-off on the way (ricochet.plan.ricochet)
    start: list = None       # the moving state on the bar the take-off starts from (a take-off on the way)
    catch_band: list = None  # (e_lo, e_hi, w_min) its catch was asked to keep for the next leap (catch.band_before)

    def fields(self):
        """The plan container's fields (docs/plan-container.md)."""
        keys = ("d", "h", "k", "b", "e_pump", "theta1_to", "theta10", "theta20", "dtheta10", "dtheta20",
                "theta1f", "theta2f", "tf", "v0", "beta0", "H0", "to_theta2", "to_slope", "fl_theta2",
                "fl_dtheta2")
        out = {k: getattr(self, k) for k in keys}
        if self.start is not None:
            out["on_the_way"] = True   # (the container's flag bit 1)
        return out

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


# the steps of correction_size's forward differences in (release state, theta2f, tf): the point, then each stepped
_CORR_EPS = np.array([1e-6, 1e-6, 1e-5, 1e-5, 1e-6, 1e-6])
_CORR_STEPS = np.vstack([np.zeros(6), np.diag(_CORR_EPS)])


class _Problem:
    """The optimisation problem for one course; x = (A, theta10, c_2..c_N, theta2f, tf, z)."""

    def __init__(self, robot, d, h, k, b, degree, margins, n_grid=241, n_check=30, n_flight_check=24, n_fine=801):
        self.robot, self.m = robot, Model(robot)
        self.d, self.h, self.k, self.b = d, h, k, b
        # the take-off shape's base line and its start's theta1'^2 / 2: the pump constraint from rest, or (a take-off
        # entered on the way, plan_ricochet) the line through the state a catch leaves, moving
        self.k_line, self.b_line, self.w0 = k, b, 0.0
        self.N = degree
        self.mg = margins
        self.s = np.linspace(0.0, 1.0, n_grid)
        B, dB, ddB = bernstein(degree, self.s)
        self.B, self.dB, self.ddB = B[:, 2:], dB[:, 2:], ddB[:, 2:]
        self.n_fine = n_fine   # the finished plan's figures (peak torque, rate, angle) on a finer grid
        self.ic = np.unique(np.linspace(0, n_grid - 1, n_check + 1).astype(int))
        self.iprog = self.ic[self.s[self.ic] >= 0.1]
        self.nfc = n_flight_check
        self.nc = degree - 1
        self.nx = 2 + self.nc + 3
        self.pin_A = None    # a fixed pump amplitude (a fixed e_pump): bounds() pins A there
        self.ns = 0          # 1 with a start level: x then has the slack s >= |e_pump - e_start| / e_top before z
        self.a_top = self.m.pump_top(k, b)
        self.e_top = float(self.m.potential(-self.a_top, b - k * self.a_top))
        self.e_max = margins.energy_frac * self.e_top
        self.A_max = self.m.pump_amplitude(self.e_max, k, b)
        self.A_min = 0.25
        self.theta_lim = robot.theta2_max - margins.angle
        self.rate_lim = margins.rate * robot.rate_max
        self.tau_scale = robot.tau_max
        self._cache_key, self._cache_val = None, None
        self.e_start, self.start_weight = None, START_WEIGHT
        self.robust = True
        # the optimiser keeps every row but the peak-torque epigraph this far inside its limit; the verdict
        # (accept) judges the nominal rows, so an optimum that SLSQP leaves a hair outside its own constraints
        # still passes, and a 1e-9 m change of the course (or another CPU's last bit) cannot flip it
        self.backoff = 0.0
        self.ntau = 2 * (len(self.ic) + n_flight_check + 1)
        self.catch_band = None   # (e_lo, e_hi, w_min): set_catch_band
        self.screen = True       # solve() on the rows near active (False: on every row, the table's generator)
        from ricochet.can import container
        self.th1f_range = container.field_range(robot, "theta1f")   # what the plan container can hold

    # -- the shape and its take-off swing --
    def shape(self, A, th10, c, fine=False):
        if fine:
            if not hasattr(self, "_fine"):
                s = np.linspace(0.0, 1.0, self.n_fine)
                self._fine = (s,) + tuple(b_[:, 2:] for b_ in bernstein(self.N, s))
            s, B, dB, ddB = self._fine
        else:
            s, B, dB, ddB = self.s, self.B, self.dB, self.ddB
        L = th10 + A
        th = -A + L * s
        phi = self.k_line * th + self.b_line + B @ c
        dphi = self.k_line + (dB @ c) / L
        ddphi = (ddB @ c) / L ** 2
        return th, phi, dphi, ddphi

    def takeoff(self, A, th10, c, fine=False):
        th, phi, dphi, ddphi = self.shape(A, th10, c, fine)
        w, ddth1, tau, D = leapsim.takeoff_exact(self.m, th, phi, dphi, ddphi, self.w0)
        return th, phi, dphi, ddphi, w, tau, D

    def release(self, A, th10, c):
        th, phi, dphi, _, w, _, _ = self.takeoff(A, th10, c)
        v = math.sqrt(max(2 * w[-1], 0.0))
        return Release(float(th[-1]), float(phi[-1]), v, float(dphi[-1]) * v)

    def unpack(self, x):
        return x[0], x[1], np.asarray(x[2:2 + self.nc]), x[2 + self.nc], x[3 + self.nc], x[-1]

    def set_start(self, e_start, weight):
        """Plan from a given swing level: the objective becomes z + weight s with the slack s >= |e_pump - e_start|
        / e_top (two rows, an epigraph like z's: smooth, where |.| itself has a kink at the optimum whenever the
        plan can start right at e_start)."""
        self.e_start, self.start_weight = float(e_start), float(weight)
        if not self.ns:
            self.ns, self.nx = 1, self.nx + 1

    def start_gap(self, A):
        """(e_pump - e_start) / e_top for pump amplitudes A (any shape)."""
        return (self.m.potential(-A, self.b - self.k * A) - self.e_start) / self.e_top

    def with_slack(self, x):
        """A point of the problem without the slack (a seed, a table entry) made a point of this one: s = the gap."""
        x = np.asarray(x, float)
        if not self.ns or len(x) == self.nx:
            return x
        return np.concatenate([x[:-1], [abs(float(self.start_gap(x[0])))], x[-1:]])

    def without_slack(self, x):
        x = np.asarray(x, float)
        return np.concatenate([x[:-2], x[-1:]]) if self.ns and len(x) == self.nx else x

    # -- constraints: equalities (the catch) and inequalities (<= 0), both scaled to O(1); batched over rows of X --
    def constraints_batch(self, X):
        with np.errstate(all="ignore"):
            return self._constraints_batch(np.atleast_2d(X))

    def _constraints_batch(self, X):
        A, th10 = X[:, 0:1], X[:, 1:2]
        c = X[:, 2:2 + self.nc]
        th2f, tf, z = X[:, 2 + self.nc], X[:, 3 + self.nc], X[:, -1:]
        L = th10 + A
        th = -A + L * self.s
        phi = self.k_line * th + self.b_line + c @ self.B.T
        dphi = self.k_line + (c @ self.dB.T) / L
        ddphi = (c @ self.ddB.T) / L ** 2
        w, ddth1, tau, D = leapsim.takeoff_exact(self.m, th, phi, dphi, ddphi, self.w0)
        v = np.sqrt(np.maximum(2 * w, 0.0))
        r1, r2, r3, r4 = th[:, -1], phi[:, -1], v[:, -1], dphi[:, -1] * v[:, -1]
        rx, ry, th1f, H = leapsim.flight_end_arrays(self.m, r1, r2, r3, r4, self.d, self.h, th2f, tf)
        corr = (self.correction_size(r1, r2, r3, r4, th2f, tf, ddth1[:, -1], dphi, ddphi) if self.robust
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
        ] + ([self.catch_rows(r1, r2, r3, r4, th1f, H, th2f, tf)] if self.catch_band else []), axis=1)
        ineq[:, self.ntau:] += self.backoff
        if self.ns:   # the start level's epigraph, +-gap <= s (not backed off: like z's rows, it only measures)
            gap = self.start_gap(A[:, 0])
            sl = X[:, 4 + self.nc]
            ineq = np.concatenate([ineq, np.stack([gap - sl, -gap - sl], axis=1)], axis=1)
        eq = np.stack([rx, ry], axis=1)
        # a shape whose constrained swing breaks down (D -> 0, overflow) reads as a large violation, not NaN
        bad = ~(np.all(np.isfinite(ineq), axis=1) & np.all(np.isfinite(eq), axis=1))
        if np.any(bad):
            ineq[bad] = np.where(np.isfinite(ineq[bad]), ineq[bad], 1e3)
            eq[bad] = np.where(np.isfinite(eq[bad]), eq[bad], 1e3)
        return eq, ineq

    def catch_state(self, r1, r2, r3, r4, th1f, H, th2f, tf):
        """The catch's energy on bar B and its (theta1', theta2') in bar B's frame, from release states and flight
        ends (the flight profile ends with theta2' = 0)."""
        m = self.m
        w12 = r3 + r4
        vx = (m.P * np.cos(r1) * r3 + m.Q * np.cos(r1 + r2) * w12) / m.M
        vy = (m.P * np.sin(r1) * r3 + m.Q * np.sin(r1 + r2) * w12) / m.M - m.g * tf
        dth1f = m.flight_rates(H, th2f, 0.0, 0.0)[0]
        return leapsim.catch_arrays(m, th1f, th2f, dth1f, np.zeros_like(dth1f), vx, vy)

    def set_catch_band(self, band):
        """Ask the catch to leave band = (e_lo, e_hi, w_min) on bar B: an energy between e_lo and e_hi J, swinging
        forwards at w_min rad/s or more, the arm within catch.CATCH_ARM_RATE and catch.CATCH_ARM_ANGLE."""
        self.catch_band = catch.check_band(band)

    def catch_rows(self, r1, r2, r3, r4, th1f, H, th2f, tf):
        """The band's rows (<= 0 inside), scaled to O(1)."""
        e_lo, e_hi, w_min = self.catch_band
        e, w1, w2 = self.catch_state(r1, r2, r3, r4, th1f, H, th2f, tf)
        q, a = catch.CATCH_ARM_RATE, catch.CATCH_ARM_ANGLE
        # and theta1f within the plan container's range: a catch that sheds energy turns the body further (the
        # first banded plan of d = 5, h = -0.5 ended at 12.577 rad, past 4 pi)
        lo, hi = self.th1f_range
        return np.stack([(e - e_hi) / self.e_top, (e_lo - e) / self.e_top, (w_min - w1) / w_min,
                         (w2 - q) / q, (-w2 - q) / q, (th2f - a) / a, (-th2f - a) / a,
                         (th1f - hi) / math.pi, (lo - th1f) / math.pi], axis=1)

    def correction_size(self, r1, r2, r3, r4, th2f, tf, th1dd, dphi, ddphi):
        """How far the in-flight correction must move (theta2f, tf) for the release errors the firmware will
        meet, to first order: dy = -J^-1 R p, with J = d(catch)/d(theta2f, tf), R = d(catch)/d(release) and p
        one of: a later release along the swing (a control tick plus timing), a 1 % error in the release rates,
        a shoulder offset with a rate error. Returns, per row and error, (dtheta2f / 0.3 rad)^2 + (dtf / 0.05 s)^2,
        then (the miss after one such Newton step / corr_step_miss)^2;
        near a fold of the catch equations (no catch for a slightly weaker throw) J is singular and this blows up.
        """
        mg = self.mg
        base = np.stack([r1, r2, r3, r4, th2f, tf], axis=1)
        X = base[:, None, :] + _CORR_STEPS                    # (nb, 7, 6): the point, then one variable stepped
        rx, ry, _, _ = leapsim.flight_end_arrays(self.m, X[..., 0], X[..., 1], X[..., 2], X[..., 3], self.d,
                                                 self.h, X[..., 4], X[..., 5], gl=leapsim.GL_24)
        # d(catch)/d(each variable), (nb, 6) per catch residual: release (0..3), then theta2f, tf (4, 5)
        Dx = (rx[:, 1:] - rx[:, :1]) / _CORR_EPS
        Dy = (ry[:, 1:] - ry[:, :1]) / _CORR_EPS
        # release errors (nb, 5, 4): along the swing (a later release by tick_dtheta1), the rates x (1 +- 1 %),
        # the shoulder off by +-(0.01 rad, 0.2 rad/s)
        v = np.maximum(r3, 1e-3)
        z = np.zeros_like(v)
        along = np.stack([np.ones_like(v), dphi[:, -1], th1dd / v,
                          (ddphi[:, -1] * v * v + dphi[:, -1] * th1dd) / v], axis=1) * mg.tick_dtheta1
        rates = np.stack([z, z, 0.01 * r3, 0.01 * r4], axis=1)
        shoulder = np.stack([z, 0.01 + z, z, 0.2 + z], axis=1)
        p = np.stack([along, rates, -rates, shoulder, -shoulder], axis=1)
        # dy = -J^-1 R p with J = d(catch)/d(theta2f, tf) (2 x 2, inverted by its adjugate: a singular J, a fold
        # of the catch equations, gives inf rows, read as violations) and R = d(catch)/d(release) (2 x 4)
        Jr = np.transpose(np.stack([Dx[:, :4], Dy[:, :4]], axis=-1), (0, 2, 1))   # (as a view: einsum's order)
        det = Dx[:, 4] * Dy[:, 5] - Dx[:, 5] * Dy[:, 4]
        adj = np.stack([np.stack([Dy[:, 5], -Dx[:, 5]], -1), np.stack([-Dy[:, 4], Dx[:, 4]], -1)], 1)
        dy = -np.einsum("bij,bjk,bpk->bpi", adj / det[:, None, None], Jr, p)
        dy0, dy1 = dy[..., 0], dy[..., 1]
        size = (dy0 / mg.corr_theta2f) ** 2 + (dy1 / mg.corr_tf) ** 2
        # ... and one Newton step of the correction from the plan must land near the bar (it does not when a
        # fold of the catch equations, where the catch disappears, is close)
        rel1 = base[:, None, :4] + p
        ex, ey, _, _ = leapsim.flight_end_arrays(self.m, rel1[..., 0], rel1[..., 1], rel1[..., 2], rel1[..., 3],
                                                 self.d, self.h, base[:, 4:5] + dy0, base[:, 5:6] + dy1,
                                                 gl=leapsim.GL_24)
        return np.concatenate([size, (ex ** 2 + ey ** 2) / mg.corr_step_miss ** 2], axis=1)

    def constraints(self, x):
        eq, ineq = self.constraints_batch(np.asarray(x, float)[None, :])
        return eq[0], ineq[0]

    def table(self, A, th10, c, n):
        """The take-off table's grid from theta1_to, its values and slopes: -A on a node, two nodes of the pump
        constraint below it."""
        below = 2
        hstep = (th10 + A) / (n - 1 - below)
        th1_to = -A - below * hstep
        grid = th1_to + hstep * np.arange(n)
        grid[-1] = th10
        phi, dphi, _ = self.shape_at(grid, A, th10, c)
        return th1_to, grid, phi, dphi

    def shape_at(self, th, A, th10, c):
        """phi, phi', phi'' at any theta1: the shape from -A, its base line below."""
        L = th10 + A
        s = np.clip((th + A) / L, 0.0, None)
        B, dB, ddB = (b_[:, 2:] for b_ in bernstein(self.N, s))
        on = s > 0
        phi = self.k_line * th + self.b_line + np.where(on, B @ c, 0.0)
        dphi = self.k_line + np.where(on, (dB @ c) / L, 0.0)
        ddphi = np.where(on, (ddB @ c) / L ** 2, 0.0)
        return phi, dphi, ddphi

    def e_pump_of(self, A, th10, c, rel):
        """The plan's pump energy: the back extreme -A on the pump constraint."""
        return float(self.m.potential(-A, self.b - self.k * A))

    def corrects(self, x, strategy, n_takeoff, n_flight):
        """The in-flight correction confirmed in the reduced model (_corrects)."""
        return _corrects(self, x, strategy, n_takeoff, n_flight)

    def objective(self, x):
        A, z = x[0], x[-1]
        if self.ns:
            # the swing level the pump starts from is given: the least pumping (or damping) from it
            return z + self.start_weight * x[4 + self.nc]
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
        a_lo, a_hi = ((self.pin_A - PIN_WIDTH, self.pin_A + PIN_WIDTH) if self.pin_A is not None
                      else (self.A_min, self.A_max))
        lo = [a_lo, -0.3] + [-6.0] * self.nc + [-self.theta_lim, 0.1] + [0.0] * self.ns + [0.0]
        hi = [a_hi, 2.6] + [6.0] * self.nc + [self.theta_lim, 2.5] + [2.0] * self.ns + [self.mg.torque]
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
        rel = self.release(A, th10, c)
        sol = leapsim.solve_flight(self.m, rel, self.d, self.h, th2f, tf)
        if sol is None:
            return None
        # a catch the plan container cannot hold is no plan (d = 6.4, h = -0.4 found one at theta1f = 15.56 rad,
        # past 4 pi, and the campaign's encoder refused it)
        lo, hi = self.th1f_range
        if not lo <= leapsim.flight_end(self.m, rel, self.d, self.h, sol[0], sol[1])[1] <= hi:
            return None
        xp = np.array(x, float)
        xp[2 + self.nc], xp[3 + self.nc] = sol[0], sol[1]
        xp[-1] = 0.0
        _, ineq = self.constraints(xp)
        xp[-1] = float(np.max(ineq[:self.ntau]))    # with z = 0 the epigraph rows read |tau| / tau_max
        if self.ns:
            xp[4 + self.nc] = abs(float(self.start_gap(xp[0])))
        ev, iv = self.violation(xp)
        return xp if ev <= 1e-9 and iv <= tol and xp[-1] <= self.mg.torque + tol else None

    def solve(self, x0, maxeval=400, ftol=1e-7, xtol=1e-7, ctol=(1e-10, 1e-8), screen=None):
        """SLSQP from x0 on the rows within SCREEN of active there (the catch's two always): where a row left out
        comes within SCREEN_NEAR of active at the result, again from there with it, on what is left of maxeval
        (at most SCREEN_ROUNDS times). SLSQP's own work grows with its rows, and most rows here are far from
        active: the mirror of every limit row in use (+-tau, +-rate, +-theta2), the rates and angles well inside
        theirs. screen: False for every row in one run (None: self.screen). Returns the last iterate; the callers
        judge it on every row (accept, violation)."""
        lo, hi = self.bounds()
        j = 2 + self.nc                       # theta2f keeps its start's sign, at least catch_bend from 0
        if x0[j] >= 0:
            lo[j] = self.mg.catch_bend
        else:
            hi[j] = -self.mg.catch_bend
        x = np.clip(np.asarray(x0, float), lo, hi)
        ineq = self.constraints(x)[1]
        if not (self.screen if screen is None else screen):
            return self._slsqp(x, lo, hi, np.arange(len(ineq)), maxeval, ftol, xtol, ctol)[0]
        keep = np.zeros(len(ineq), bool)
        for _ in range(SCREEN_ROUNDS):
            keep |= ineq > -max(SCREEN, SCREEN_NEAR)
            x, used = self._slsqp(x, lo, hi, np.flatnonzero(keep), maxeval, ftol, xtol, ctol)
            maxeval -= used
            ineq = self.constraints(x)[1]
            if maxeval <= 0 or not np.any(~keep & (ineq > -SCREEN_NEAR)):
                break
        return x

    def _slsqp(self, x0, lo, hi, rows, maxeval, ftol, xtol, ctol):
        """One SLSQP run on the inequality rows given: (its last iterate, evaluations used)."""
        opt = nlopt.opt(nlopt.LD_SLSQP, self.nx)
        opt.set_lower_bounds(lo)
        opt.set_upper_bounds(hi)
        last, used = [x0], [0]

        def fobj(x, grad):
            last[0] = x.copy()
            used[0] += 1
            f0 = self.objective(x)
            if grad.size:
                # the objective is z + (weight) s, or z + 0.02 e(A) / e_top: only A needs a difference
                grad[:] = 0.0
                grad[-1] = 1.0
                if self.ns:
                    grad[4 + self.nc] = self.start_weight
                else:
                    hs = 1e-7 * max(1.0, abs(x[0]))
                    xp = x.copy()
                    xp[0] += hs
                    grad[0] = (self.objective(xp) - f0) / hs
            return f0

        def feq(result, x, grad):
            eq0, _, Je, _ = self._jac(x)
            result[:] = eq0 * 10.0
            if grad.size:
                grad[:] = Je * 10.0

        def fin(result, x, grad):
            _, in0, _, Ji = self._jac(x)
            result[:] = in0[rows]
            if grad.size:
                grad[:] = Ji[rows]

        opt.set_min_objective(fobj)
        opt.add_equality_mconstraint(feq, [ctol[0]] * 2)
        opt.add_inequality_mconstraint(fin, [ctol[1]] * len(rows))
        opt.set_xtol_rel(xtol)
        opt.set_ftol_abs(ftol)
        opt.set_maxeval(max(int(maxeval), 1))
        try:
            x = opt.optimize(x0)
        except (nlopt.RoundoffLimited, nlopt.runtime_error, RuntimeError, ValueError):
            x = last[0]   # SLSQP stopped on round-off: its last iterate is judged by the caller's feasibility check
        return np.asarray(x), used[0]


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
    A = prob.A_max if prob.pin_A is None else prob.pin_A
    for th10 in SEED_RELEASE_ANGLES:
        L = th10 + A
        for name, th20, ratio in SEED_FAMILIES:
            if th20 is None:
                E, W = 0.0, 0.0
            else:
                E, W = th20 - (prob.k_line * th10 + prob.b_line), (ratio - prob.k_line) * L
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
                 stage2_backoff=0.02, verify=True, e_start=None, start_weight=START_WEIGHT, table=None,
                 fallback=True, e_pump=None, catch_band=None, band_search=True, screen=True):
    """Plan one leap from bar A to bar B = (d, h): returns a TakeoffPlan or raises InfeasibleCourse.

    e_start: the swing energy (J above hanging at rest) the robot has when this leap's pump starts, e.g. the
    energy a previous catch leaves (ricochet.plan.catch); the plan then prefers e_pump near it (least pumping or
    damping, weighted by start_weight) instead of the least e_pump. None: today's objective.
    e_pump: plan for exactly this pump energy, J (the least peak torque at it); not with e_start.
    table: the warm-start table (ricochet.plan.warmstart.Table) to start from; None loads the generated one when
    it fits this robot, these margins and the planner's sources; False always runs the full multi-start search.
    fallback=False: no full search when the table's starts give no robust plan (InfeasibleCourse instead; the
    table's generator). Both ways are counted, not timed: the same input always gets the same plan.
    screen=False: SLSQP on every row, not only those near active (_Problem.solve; the table's generator, offline,
    where the rows screened out would cost only time)."""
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
    if e_start is not None and (isinstance(e_start, bool) or not isinstance(e_start, (int, float))
                                or not math.isfinite(e_start) or e_start < 0):
        raise ValueError(f"e_start = {e_start!r}: the swing energy the pump starts from must be a finite number "
                         f">= 0 J (above hanging at rest)")
    if not (isinstance(start_weight, (int, float)) and math.isfinite(start_weight) and start_weight >= 0):
        raise ValueError(f"start_weight = {start_weight!r} must be a finite number >= 0")
    if e_pump is not None:
        if e_start is not None:
            raise ValueError("e_pump and e_start exclude each other: a pinned pump energy has no start to prefer")
        if isinstance(e_pump, bool) or not isinstance(e_pump, (int, float)) or not math.isfinite(e_pump):
            raise ValueError(f"e_pump = {e_pump!r} is not a finite number")
    gap = math.hypot(d, h)
    reach = robot.l1 + robot.l2
    if gap <= reach:
        raise InfeasibleCourse(f"bar B is {gap:.2f} m away, within the robot's reach {reach:.2f} m: "
                               f"no flight is needed (or possible without hitting it)")
    prob = _Problem(robot, d, h, k, b, degree, margins)
    prob.screen = bool(screen)
    if e_start is not None:
        prob.set_start(e_start, start_weight)
    if catch_band is not None:
        catch.check_band(catch_band)
    if e_pump is not None:
        a_rest = prob.m.pump_range(k, b)[0]
        lo_e = float(prob.m.potential(-max(a_rest, prob.A_min), b - k * max(a_rest, prob.A_min)))
        if not lo_e <= e_pump <= prob.e_max:
            raise InfeasibleCourse(f"e_pump = {e_pump} J is outside {lo_e:.2f}..{prob.e_max:.2f} J (the pump "
                                   f"amplitudes the planner uses on theta2 = {k:g} theta1 + {b:g})")
        prob.pin_A = prob.m.pump_amplitude(e_pump, k, b)
    stage2 = dict(rounds=stage2_rounds, backoff=stage2_backoff, n_takeoff=n_takeoff, n_flight=n_flight)

    found, search = None, "full"
    if table is None:
        from ricochet.plan import warmstart
        table = warmstart.load_for(robot, margins, k, b, degree, n_takeoff, n_flight)
    band = catch_band is not None and (band_search or not band_out_of_reach(table, d, h))
    pinned = table.pinned_starts(d, h, e_start, start_weight, prob.e_max) if table and hasattr(
        table, "pinned_starts") and e_start is not None else None
    base = ([(n, x_) for _, _, n, x_ in pinned] if pinned is not None else list(table.starts(d, h))) if table else []
    seeds = (list(table.band_starts(d, h)) if table and hasattr(table, "band_starts") else []) + base
    if band and base and _outside_band(prob, catch_band, base[0][1]):
        # the search without the band starts outside it, and its plan then ends outside it too (38 of the 38
        # chained leaps keep_band had to move or could not move): the band's stage 2 first, from the start nearest
        # it. Where the first start is inside, the plan without the band comes first and stays when it keeps the
        # band (from the nearest banded start instead, the default course's leap 1 left no take-off on the way)
        found, tried = _band_first(prob, catch_band, seeds, stage2)
        seeds = [s_ for s_ in seeds if s_ is not tried]
        search = "table" if found is not None else search
    if found is None and table:
        if pinned is not None:
            found = _pinned_search(prob, pinned, stage2)
        else:
            found = _warm_search(prob, base, stage2)
        search = "table"
    if found is None:
        if not fallback:
            raise InfeasibleCourse(f"no start of the table gives a robust plan at d = {d}, h = {h}")
        found, search = _full_search(prob, stage2, n_starts, n_solutions, max_starts, enough_starts,
                                     give_up_starts), "full"
    if band and prob.catch_band is None:
        found = keep_band(prob, found, catch_band, stage2, seeds, (lambda: _full_search(
            prob, stage2, n_starts, n_solutions, max_starts, enough_starts, give_up_starts)) if band_search else None)
    objective, strategy, x, robust = found
    plan = _finish(prob, x, strategy, n_takeoff, n_flight)
    plan.robust, plan.objective, plan.e_start, plan.search = robust, float(objective), e_start, search
    plan.catch_band = None if prob.catch_band is None else list(prob.catch_band)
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


def band_out_of_reach(table, d, h):
    """True when the warm-start table says no plan of (d, h) keeps the catch band: the grid covers it and its
    fourth pass (the multi-start search with the band's rows, warmstart._banded) found none at any corner of its
    cell. The longest leaps arrive too fast for the band (none from 6.5 m on for the default robot), and keep_band
    took 1.7-3.1 s a leap to find that out again. False without a table or outside its grid: not known."""
    return bool(table) and hasattr(table, "band_starts") and table.covers(d, h) and not table.band_starts(d, h)


def _outside_band(prob, band, x):
    """Whether the catch of point x (a start of the table) is outside band."""
    prob.set_catch_band(band)
    lo, hi = prob.bounds()
    out = _band_gap(prob, np.clip(prob.with_slack(x), lo, hi)) > 0.0
    prob.catch_band = None
    return out


def _band_first(prob, band, seeds, stage2):
    """Stage 2 with the band's rows from the one of seeds (name, x) nearest the band. Returns ((objective, name, x,
    True) with prob.catch_band set, or None with it cleared; the seed tried)."""
    prob.set_catch_band(band)
    lo, hi = prob.bounds()
    tried = min(seeds, key=lambda s_: _band_gap(prob, np.clip(prob.with_slack(s_[1]), lo, hi)))
    xa = _robust_stage(prob, np.clip(prob.with_slack(tried[1]), lo, hi), tried[0], stage2)
    if xa is not None:
        return (prob.objective(xa), tried[0], xa, True), tried
    prob.catch_band = None
    return None, tried


def keep_band(prob, found, band, stage2, seeds=(), search=None):
    """The plan found, moved so that its catch keeps band (catch.band_before: what the next leap asks of it) where
    it can be: as it is when its catch is in the band already; else stage 2 with the band's rows from the
    BAND_SEEDS nearest the band of it and seeds (name, x: other starts, e.g. the warm-start table's plans that keep
    the band and its plans at other pump energies); else search() with them (the multi-start search: 0.2-6 s a
    leap). Returns found's shape; prob.catch_band is the band when the result keeps it, else None (the plan as
    found: a period more on the next bar, or a landing)."""
    objective, strategy, x, robust = found
    prob.set_catch_band(band)
    if robust and max(prob.violation(x)) <= 1e-4:
        return found
    if robust:
        lo, hi = prob.bounds()
        tries = [(strategy, x)] + [(n, np.clip(prob.with_slack(x_), lo, hi)) for n, x_ in seeds]
        tries.sort(key=lambda s_: _band_gap(prob, s_[1]))   # (stable: the plan found first among equals)
        for name, x0 in tries[:BAND_SEEDS]:
            # stage 2 at once (as from the warm-start table; stage 1 first cost 0.3-0.8 s a leap for the same plans)
            xa = _robust_stage(prob, x0, name, stage2)
            if xa is not None:
                return prob.objective(xa), name, xa, True
        if search:
            try:
                got = search()
            except InfeasibleCourse:
                got = None
            if got is not None and got[3]:
                return got
    prob.catch_band = None
    return found


def _band_gap(prob, x):
    """How far a point's catch is outside the band (the largest of the band's rows; <= 0 inside)."""
    A, th10, c, th2f, tf, _ = prob.unpack(x)
    rel = prob.release(A, th10, c)
    rx, ry, th1f, H = leapsim.flight_end_arrays(prob.m, *(np.atleast_1d(v) for v in rel.as_tuple()), prob.d,
                                                prob.h, np.atleast_1d(th2f), np.atleast_1d(tf))
    rows = prob.catch_rows(*(np.atleast_1d(v) for v in rel.as_tuple()), th1f, H, np.atleast_1d(th2f),
                           np.atleast_1d(tf))
    return float(np.max(rows)) + float(np.hypot(rx[0], ry[0]))


def _robust_stage(prob, x1, name, stage2):
    """Stage 2 from a point that meets the catch: the problem with the in-flight-correction rows, aimed
    stage2['backoff'] inside them and judged on the nominal rows (prob.accept), then confirmed in the reduced
    model (_corrects). SLSQP can stall a hair short of its own constraints (its quasi-Newton model worn out by the
    max-type rows), so a round that ends outside is restarted from where it stopped while it keeps halving the
    violation (issue 9: without both, d = 8, h = 0.5 flipped with 1e-9 m of input). Returns the polished x or
    None."""
    prob.robust, prob.backoff = True, stage2["backoff"]
    x, prev, xa = x1, math.inf, None
    try:
        for _ in range(stage2["rounds"]):
            x = prob.solve(x, maxeval=200, ftol=STAGE2_FTOL, xtol=STAGE2_FTOL, ctol=STAGE2_CTOL)
            xa = prob.accept(x)
            viol = max(prob.violation(x))
            if xa is not None or viol > 0.5 * prev:
                break
            prev = viol
    finally:
        prob.backoff = 0.0
    if xa is not None and prob.corrects(xa, name, stage2["n_takeoff"], stage2["n_flight"]):
        return xa
    return None


def _warm_search(prob, starts, stage2):
    """Stage 2 only, from solved plans of nearby courses (the warm-start table), in the table's order; the first
    robust plan is returned as (objective, strategy, x, True), or None (then the full search runs)."""
    lo, hi = prob.bounds()
    for name, x0 in starts:
        x0 = np.clip(prob.with_slack(x0), lo, hi)
        xa = _robust_stage(prob, x0, name, stage2)
        if xa is not None:
            return prob.objective(xa), name, xa, True
    return None


def _pinned_search(prob, candidates, stage2, tries=3):
    """From a given swing level with the warm-start table: candidates (estimated objective, e_pump, name, x) from
    the table's plans at fixed pump energies; the take-off is solved at each candidate's e_pump held fixed (a
    problem as quick to solve as the no-e_start one, where moving e_pump and the shape together took SLSQP
    ~150 evaluations), best estimate first; the first robust plan is returned with its true objective."""
    seen = []
    for est, e, name, x0 in candidates:
        if len(seen) >= tries:
            break
        if any(abs(e - s_) < 0.05 for s_ in seen) or not (0.0 < e <= prob.e_max + 1e-9):
            continue
        seen.append(e)
        prob.pin_A = prob.m.pump_amplitude(min(e, prob.e_max), prob.k, prob.b)
        try:
            x0 = np.asarray(x0, float).copy()
            x0[0] = prob.pin_A
            xa = _robust_stage(prob, np.clip(prob.with_slack(x0), *prob.bounds()), name, stage2)
        finally:
            prob.pin_A = None
        if xa is not None:
            return prob.objective(xa), name, xa, True
    return None


def _full_search(prob, stage2, n_starts, n_solutions, max_starts, enough_starts, give_up_starts):
    """The multi-start search: seeds, stage 1 (without the correction rows) and stage 2 per start. Returns
    (objective, strategy, x, robust) or raises InfeasibleCourse."""
    d, h, margins, robot = prob.d, prob.h, prob.mg, prob.robot
    # starts: every seed whose release has an exact flight to bar B (ranked by peak torque and violations),
    # and seeds whose CoM parabola passes near the bar (the flight's end set at the closest approach)
    exact, near = [], []
    tfs = np.linspace(0.12, 2.5, 400)
    for name, A, th10, c in _seed_shapes(prob):
        with np.errstate(all="ignore"):
            th, phi, dphi, _, w, _, D = prob.takeoff(A, th10, c)
        if not np.all(np.isfinite(w)) or np.any(w[prob.iprog] <= 0) or np.any(D < 0.3):
            continue
        v = math.sqrt(2 * w[-1])
        rel = Release(float(th[-1]), float(phi[-1]), v, float(dphi[-1]) * v)
        cands = flight_candidates(prob.m, rel, d, h)
        for th2f, tf in cands:
            x = prob.with_slack(np.concatenate([[A, th10], c, [th2f, tf, 1.0]]))
            exact.append((_score(prob, x)[0], name, x))
        if not cands:
            xc0, yc0 = prob.m.com(rel.th1, rel.th2)
            vx, vy = prob.m.com_velocity(*rel.as_tuple())
            rho = np.hypot(d - xc0 - vx * tfs, h - yc0 - vy * tfs + 0.5 * prob.m.g * tfs ** 2)
            j = int(np.argmin(rho))
            if rho[j] < 2.0:
                for q in (-1.0, 1.0):
                    x = prob.with_slack(np.concatenate([[A, th10], c, [q, tfs[j], 1.0]]))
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
        xa = _robust_stage(prob, x1, name, stage2)
        if xa is not None:
            found += 1
            f = prob.objective(xa)
            if best is None or f < best[0]:
                best = (f, name, xa)
    if best is not None:
        return best + (True,)
    if stage1:
        # reachable, but no start kept the correction margins: fly the least-torque reachable plan and say so
        # (plan.robust = False); the in-flight correction may still cope, the figures tell how well
        return min(stage1, key=lambda s_: s_[0]) + (False,)
    raise InfeasibleCourse(
        f"no take-off within the limits reaches bar B at d = {d}, h = {h}: from {len(starts)} starts the "
        f"optimiser found no point meeting the catch with |tau| <= {margins.torque * robot.tau_max:.1f} N m, "
        f"|theta2'| <= {prob.rate_lim:.1f} rad/s, |theta2| <= {math.degrees(prob.theta_lim):.0f} deg and "
        f"e_pump <= {prob.e_max:.1f} J")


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
    th1_to, grid, to_y, to_m = prob.table(A, th10, c, n_takeoff)
    _, fy, fdy = profiles.table({"tf": tf, "theta20": rel.th2, "theta2f": th2f, "dtheta20": rel.dth2}, n_flight, "c1")
    # figures
    th, phi, dphi, ddphi, w, tau, D = prob.takeoff(A, th10, c, fine=True)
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
    e_pump = prob.e_pump_of(A, th10, c, rel)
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
        catch_energy=catch.impact(robot, float(th1f), float(th2f), float(dth1f), 0.0, vxf, vyf).energy,
        plan_time_s=0.0)


def _turns(th10, th1f):
    """Whole turns of link 1 in flight (somersaults): floor of its rotation over 2 pi, never negative."""
    return max(0, int(math.floor((th1f - th10) / (2 * math.pi))))


# ---- the plan container (docs/plan-container.md; the encoder is ricochet.can.container) ----
def encode_container(fields, plan_id=1, robot=None):
    """The plan container bytes for a plan's fields, flagged as the C1 flight profile."""
    from ricochet.can import container
    flags = container.FLAG_C1 | (container.FLAG_ON_THE_WAY if fields.get("on_the_way") else 0)
    return container.encode(dict(fields, plan_id=plan_id, flags=flags), robot=robot)
