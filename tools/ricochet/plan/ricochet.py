"""The take-off on the way: a leap after a catch planned from the swing that catch leaves (docs/takeoff.md, 'The
take-off on the way').

The paper: "usually the LP is also the TP of the next ricochetal brachiation step". After a catch the robot swings
forwards on bar B; a take-off that starts there releases on that same forward swing, where one planned from a back
extreme waits for the swing to go up to its front extreme and back (a period: 2-3 s). The take-off constraint then
starts at the catch's theta1 instead of at a back extreme, on the line through the catch's posture with its rate
ratio (theta2 = theta2c + (theta2c' / theta1c') (theta1 - theta1c): the arm goes on as it moves, no jump), and the
swing along it starts moving, theta1' = theta1c'; the rest is the take-off planner's problem (ricochet.plan.takeoff:
the same shape family on top of that line, the same catch, limits, correction margins and solver).

The firmware enters such a take-off once its pass has the release the swing heads for (phase.c rico_*), steers the
residual out with an offset, and falls back to pumping to a back extreme if it cannot: so the plan also carries a
pump energy, the rest start on its table's extension below the catch angle (the firmware's start pass finds the same
point), and is accepted only if the leap flies from there too.
"""
import math
import time

import numpy as np

from ricochet.plan import leapsim, takeoff
from ricochet.plan.takeoff import InfeasibleCourse, Margins, _Problem
from ricochet.params import load

MIN_START_RATE = 1.0     # rad/s: a catch slower than this forwards leaves no swing to take off on
ENTER_AFTER = 0.15       # rad: the firmware enters some way past the catch (the plan's check and its pass take
#                          about 60 ms); the release is at least RICO_ENTER_BEFORE (0.6 rad) beyond that
MIN_SPAN = 0.75          # rad: so the release is at least this far past the catch angle
START_RATE_ERR = 0.005    # the catch's predicted theta1' may be this far off (relative): the plan must still be caught
#                          from it (the firmware steers the rest out)
# the take-off starts moving, with the arm off its table by what the catch left (the blend takes it there while the
# swing runs): more room below the limits than from a back extreme at rest, where the table starts on the pump
# constraint (at 0.9 tau_max the SIL's take-offs on the way sat at the limit for 20-40 ms and missed)
RICOCHET_MARGINS = Margins(torque=0.6, rate=0.7)
SEARCH_STARTS = 4        # the take-off planner's seeds tried at most when the seed plan's gives none (each costs
#                          0.2-0.6 s; ten took up to 4.8 s for no plan)
ON_TABLE = 1e-9          # rad: the simulations from the catch start this far above its node (the segment above it:
#                          at the node itself the Hermite evaluation may take the transition's segment below)
TRANSITION = 1.0         # rad: below the catch angle the table goes back to the pump constraint over this
FALLBACK_BELOW = 2.0     # rad: the fallback's rest start is looked for this far below the catch angle


class RicochetProblem(_Problem):
    """The take-off problem from a moving start: A pinned at -theta1c, the base line through the catch state."""

    def __init__(self, robot, d, h, k, b, degree, margins, start):
        super().__init__(robot, d, h, k, b, degree, margins)
        th1, th2, dth1, dth2 = (float(v) for v in start)
        self.start = (th1, th2, dth1, dth2)
        self.k_line = dth2 / dth1
        self.b_line = th2 - self.k_line * th1
        self.w0 = 0.5 * dth1 * dth1
        self.pin_A = -th1
        self.th10_min = th1 + MIN_SPAN
        self.n_table = 64

    def bounds(self):
        lo, hi = super().bounds()
        lo[1] = max(lo[1], self.th10_min)
        hi[1] = max(hi[1], self.th10_min + 0.5)
        return lo, hi

    def grid(self, th10):
        """The table's step, its nodes above the catch angle and the transition's width: the catch angle, the
        transition's start and theta10 on nodes (the shape's second derivative jumps there; inside a segment the
        Hermite table missed the release rate by 2 %)."""
        n = self.n_table
        span = th10 - self.start[0]
        m = int((n - 1) * span / (span + TRANSITION)) - 2
        h = span / m
        return h, m, h * min(round(TRANSITION / h), n - 3 - m)

    def shape_at(self, th, A, th10, c):
        """The shape from the catch angle; below it a C1 cubic back to the pump constraint over about TRANSITION (so
        the fallback's back extreme, if it lies there, is on the constraint the firmware pumps on), then that
        line."""
        phi, dphi, ddphi = super().shape_at(th, A, th10, c)
        th1c, th2c = self.start[0], self.start[1]
        T = self.grid(th10)[2]
        t0 = th1c - T
        u = np.clip((th - t0) / T, 0.0, 1.0)
        y0, y1, m0, m1 = self.k * t0 + self.b, th2c, self.k * T, self.k_line * T
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
        e00, e10, e01, e11 = 12 * u - 6, 6 * u - 4, -12 * u + 6, 6 * u - 2
        hy = h00 * y0 + h10 * m0 + h01 * y1 + h11 * m1
        hd = (d00 * y0 + d10 * m0 + d01 * y1 + d11 * m1) / T
        hdd = (e00 * y0 + e10 * m0 + e01 * y1 + e11 * m1) / T ** 2
        below, line = th < th1c, th <= t0
        phi = np.where(below, np.where(line, self.k * th + self.b, hy), phi)
        dphi = np.where(below, np.where(line, self.k, hd), dphi)
        ddphi = np.where(below, np.where(line, 0.0, hdd), ddphi)
        return phi, dphi, ddphi

    def table(self, A, th10, c, n):
        """The table from two nodes below the transition's start (the firmware extends it by its edge slope)."""
        assert n == self.n_table
        hstep, m, _ = self.grid(th10)
        th1_to = th10 - (n - 1) * hstep
        grid = th1_to + hstep * np.arange(n)
        grid[-1] = th10
        phi, dphi, _ = self.shape_at(grid, A, th10, c)
        return th1_to, grid, phi, dphi

    def rest_start(self, A, th10, c, rel, n=2001):
        """The back extreme from which the swing reaches this plan's release along the table and below it (what the
        firmware falls back to: rc_to_start_t over the same table), as (theta1, theta2); None if there is none
        within FALLBACK_BELOW of the catch angle."""
        th = np.linspace(-A - FALLBACK_BELOW, th10, n)
        phi, dphi, ddphi = self.shape_at(th, A, th10, c)
        D, C, G, _, _ = leapsim.constraint_terms(self.m, th, phi, dphi, ddphi)
        # from the top, as far down as the constrained inertia stays regular
        Dr = D[::-1]
        bad = np.nonzero(Dr <= 0.05 * np.abs(Dr[0]))[0]
        m_ = bad[0] if len(bad) else len(Dr)
        if m_ < 2:
            return None
        ar, fr = (2 * C / D)[::-1][:m_], (-G / D)[::-1][:m_]
        hstep = th[1] - th[0]
        # R(th) = int_th^th10 a, I(th) = int_th^th10 f exp(-R): from rest at th the release has z = I
        R = np.concatenate([[0.0], np.cumsum(0.5 * hstep * (ar[1:] + ar[:-1]))])
        fe = fr * np.exp(-R)
        I = np.concatenate([[0.0], np.cumsum(0.5 * hstep * (fe[1:] + fe[:-1]))])
        z_rel = 0.5 * rel.dth1 ** 2
        hit = np.nonzero((I[1:] >= z_rel) & (I[:-1] < z_rel))[0]
        if not len(hit):
            return None
        j = hit[0]
        u = (z_rel - I[j]) / (I[j + 1] - I[j])
        ths = th10 - hstep * (j + u)
        return float(ths), float(self.shape_at(np.array([ths]), A, th10, c)[0][0])

    def e_pump_of(self, A, th10, c, rel):
        rs = self.rest_start(A, th10, c, rel)
        return float("nan") if rs is None else float(self.m.potential(*rs))

    def corrects(self, x, strategy, n_takeoff, n_flight):
        """Caught in the reduced model, with the in-flight correction and the release at the first tick past
        theta10: from the catch's angle with its rate START_RATE_ERR off either way, and from the fallback's rest
        start."""
        A, th10, c, _, _, _ = self.unpack(x)
        rel = self.release(A, th10, c)
        rs = self.rest_start(A, th10, c, rel)
        if rs is None:
            return False
        f = takeoff._finish(self, x, strategy, n_takeoff, n_flight).fields()
        th1, _, dth1, _ = self.start
        th1 += ON_TABLE
        for st in ((th1, dth1 * (1 - START_RATE_ERR)), (th1, dth1 * (1 + START_RATE_ERR)), (rs[0], 0.0)):
            sim = leapsim.simulate(self.robot, f, release="tick", correct=True, start=st)
            if not (sim["caught"] and sim["within_limits"]):
                return False
        return True


def _seed_from(prob, plan):
    """A start of the problem from a plan of the same gap from a back extreme: its release angle, posture and
    shoulder/link rate ratio reached by a cubic on top of the base line (as the take-off planner's seeds), and its
    flight's end (theta2f, tf)."""
    f = plan if isinstance(plan, dict) else plan.to_json()
    A = prob.pin_A
    th10 = max(f["theta10"], prob.th10_min)
    L = th10 + A
    E = f["theta20"] - (prob.k_line * th10 + prob.b_line)
    W = (f["dtheta20"] / f["dtheta10"] - prob.k_line) * L
    s = prob.s
    g = (3 * E - W) * s ** 2 + (W - 2 * E) * s ** 3   # g(0) = g'(0) = 0, g(1) = E, dg/ds(1) = W
    c0 = np.linalg.pinv(prob.B) @ g
    return np.concatenate([[A, th10], c0, [f["theta2f"], f["tf"], prob.mg.torque]])


def plan_ricochet(d, h, start, robot=None, k=0.5, b=0.0, degree=8, n_takeoff=64, n_flight=64, margins=None,
                  seed=None, search=True, stage2_rounds=4, stage2_backoff=0.02, verify=True):
    """Plan leap (d, h) to start from start = (theta1, theta2, theta1', theta2') on the bar, the state a catch
    leaves (ricochet.plan.catch.CatchState.state(), bar B's frame) moving forwards: a TakeoffPlan whose take-off
    table begins at start's theta1, or InfeasibleCourse. seed: the plan of the same gap from a back extreme
    (plan_takeoff), the first start tried; search: then the take-off planner's seeds if that gives none.
    (k, b) stay the plan's pump constraint (the fallback's)."""
    t_start = time.perf_counter()
    robot = robot or load()
    margins = margins or RICOCHET_MARGINS
    vals = tuple(start)
    if len(vals) != 4 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
        raise InfeasibleCourse(f"start {vals!r} is not four finite numbers (theta1, theta2, theta1', theta2')")
    if not vals[2] >= MIN_START_RATE:
        raise InfeasibleCourse(f"the catch leaves theta1' = {vals[2]:.2f} rad/s: a take-off on the way needs at "
                               f"least {MIN_START_RATE} rad/s forwards")
    if abs(vals[3] / vals[2]) > 3.0:
        raise InfeasibleCourse(f"the catch leaves the arm at {vals[3]:.2f} rad/s against theta1' = {vals[2]:.2f}: "
                               f"no take-off line through it (|theta2'/theta1'| > 3)")
    prob = RicochetProblem(robot, d, h, k, b, degree, margins, vals)
    prob.n_table = n_takeoff
    stage2 = dict(rounds=stage2_rounds, backoff=stage2_backoff, n_takeoff=n_takeoff, n_flight=n_flight)
    found = None
    if seed is not None:
        x0 = np.clip(_seed_from(prob, seed), *prob.bounds())
        prob.robust = False
        x1 = prob.solve(x0)
        ev, iv = prob.violation(x1)
        if ev <= 1e-6 and iv <= 1e-4:
            xa = takeoff._robust_stage(prob, x1, "ricochet", stage2)
            if xa is not None:
                found = (prob.objective(xa), "ricochet", xa, True)
    if found is None and search:
        found = takeoff._full_search(prob, stage2, 3, 1, SEARCH_STARTS, SEARCH_STARTS, SEARCH_STARTS)
        if not found[3]:
            raise InfeasibleCourse(f"no take-off on the way keeps the correction margins at d = {d}, h = {h}")
    if found is None:
        raise InfeasibleCourse(f"the seed gives no take-off on the way at d = {d}, h = {h}")
    objective, strategy, x, robust = found
    plan = takeoff._finish(prob, x, strategy, n_takeoff, n_flight)
    if not math.isfinite(plan.e_pump):
        raise InfeasibleCourse(f"the take-off on the way at d = {d}, h = {h} has no rest start to fall back to")
    plan.robust, plan.objective, plan.search = robust, float(objective), "ricochet"
    plan.start = [float(v) for v in vals]
    plan.plan_time_s = time.perf_counter() - t_start
    if verify:
        sim = leapsim.simulate(robot, plan.fields(), dt=1e-3, release="exact", start=(vals[0] + ON_TABLE, vals[2]))
        plan.verify = {k_: sim[k_] for k_ in ("miss_m", "caught", "release_error", "peak_torque", "within_limits")
                       if k_ in sim}
        if not sim["caught"] or not sim["within_limits"]:
            raise InfeasibleCourse(f"the take-off on the way at d = {d}, h = {h} does not fly in the reduced model: "
                                   f"{sim.get('reason') or 'outside the limits'}")
    return plan
