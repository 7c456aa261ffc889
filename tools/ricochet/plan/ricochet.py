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

from ricochet.plan import catch, leapsim, takeoff
from ricochet.plan.takeoff import InfeasibleCourse, Margins, _Problem
from ricochet.params import load

MIN_START_RATE = 1.0     # rad/s: a catch slower than this forwards leaves no swing to take off on
MAX_RATE_RATIO = 3.0     # |theta2'/theta1'| of the catch at most: the line through it must be a take-off line
ENTER_AFTER = 0.15       # rad: the firmware enters some way past the catch (the plan's check and its pass take
#                          about 60 ms); the release is at least RICO_ENTER_BEFORE (0.6 rad) beyond that
MIN_SPAN = 0.75          # rad: so the release is at least this far past the catch angle
START_RATE_ERR = 0.005    # the catch's predicted theta1' may be this far off (relative): the plan must still be caught
#                          from it (the firmware steers the rest out)
# the take-off starts moving, with the arm off its table by what the catch left (the blend takes it there while the
# swing runs): more room below the limits than from a back extreme at rest, where the table starts on the pump
# constraint (at 0.9 tau_max the SIL's take-offs on the way sat at the limit for 20-40 ms and missed)
RICOCHET_MARGINS = Margins(torque=0.6, rate=0.7)
# the fallback (from a back extreme on the same table) must be caught with the pump this far off its target either
# way (Margins.pump_error is 0.15 J), with the in-flight correction of theta2f within Margins.corr_theta2f: under
# the realistic profile the firmware's start pass, on the model it flies, put the start of the default course's
# leap 2 0.29-0.45 J low (plants 11, 24); checked at 0.15 J that plan released 1.2-1.5 % slow and missed by 25 mm
# (in the reduced model, 0.3 J low took a correction of -0.39 rad, 0.45 J none: a fold of the catch), where the take-
# off planner's plan of that leap takes 0.6 J; at 0.4-0.5 J no leap of a stairs course (3 m, +0.5 m) was planned
FALLBACK_PUMP_ERROR = 0.3
SEARCH_STARTS = 4        # the take-off planner's seeds tried at most when the seed plan's gives none (each costs
#                          0.2-0.6 s; ten took up to 4.8 s for no plan). The traverse does not search (search=False):
#                          over those 128 leaps it found 3 plans on the way in 40 searches, for 28 s
ON_TABLE = 1e-9          # rad: the simulations from the catch start this far above its node (the segment above it:
#                          at the node itself the Hermite evaluation may take the transition's segment below)
TRANSITION = 1.0         # rad: below the catch angle the table goes back to the pump constraint over at most this
MIN_TRANSITION = 0.2     # ... and at least this: shorter where the fallback's rest start would lie inside it
REST_CLEAR = 0.05        # rad: the rest start lies at least this far below the transition, on the pump constraint
#                          (the firmware pumps on that line to its back extreme, then takes off on the table there)
STAGE1_EVALS = 80        # SLSQP evaluations at most for stage 1 from the seed: over 128 chained leaps of 24 courses
#                          (with and without the catch band) those that met the catch took 12-43, those that did not
#                          up to 179 (a leap on the way that no seed reaches is the common case after a long catch)
STAGE1_SCREENS = (True, False)   # stage 1 on the rows near active, then (its optimum gave no robust plan)
#                          on every row: another local optimum of the same seed, for the price of a stage 1 and 2
TABLE_SEEDS = 1          # the warm-start table's plans tried as seeds (without a seed plan): a second one found
#                          none of 29 chained leaps the first missed, and cost up to 1.3 s; with SLSQP on the rows
#                          near active, three found 16 of course_chains' 90 leaps on the way against 14, at a
#                          planning median of 0.171 s a leap against 0.124 s
FALLBACK_BELOW = 2.0     # rad: the fallback's rest start is looked for this far below the catch angle


# the quintic p(u) = sum q_k u^k on [0, 1] from (p, p', p'') at 0 and at 1: q = _QUINTIC @ (p0, p0', p0'', p1, p1', p1'')
_QUINTIC = np.linalg.inv(np.array([
    [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
    [1, 1, 1, 1, 1, 1], [0, 1, 2, 3, 4, 5], [0, 0, 2, 6, 12, 20]], float))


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
        self.transition = TRANSITION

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
        return h, m, h * max(1, min(math.floor(self.transition / h + 1e-9), n - 3 - m))

    def shape_at(self, th, A, th10, c):
        """The shape from the catch angle; below it a quintic back to the pump constraint over about TRANSITION,
        meeting the line and the shape with their slopes and curvatures (C2: no step of the shoulder's torque where
        the fallback's swing passes them), then that line (so the fallback's back extreme is on the constraint the
        firmware pumps on)."""
        phi, dphi, ddphi = super().shape_at(th, A, th10, c)
        th1c, th2c = self.start[0], self.start[1]
        T = self.grid(th10)[2]
        t0 = th1c - T
        dd1 = float(super().shape_at(np.array([th1c]), A, th10, c)[2][0])
        q = _QUINTIC @ np.array([self.k * t0 + self.b, self.k * T, 0.0, th2c, self.k_line * T, dd1 * T * T])
        u = np.clip((th - t0) / T, 0.0, 1.0)
        hy = q[0] + u * (q[1] + u * (q[2] + u * (q[3] + u * (q[4] + u * q[5]))))
        hd = (q[1] + u * (2 * q[2] + u * (3 * q[3] + u * (4 * q[4] + u * 5 * q[5])))) / T
        hdd = (2 * q[2] + u * (6 * q[3] + u * (12 * q[4] + u * 20 * q[5]))) / T ** 2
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

    def rest_start(self, A, th10, c, rel, n=2000):
        """The back extreme from which the swing reaches this plan's release along the table and below it (what the
        firmware falls back to: rc_to_start_t over the same table), as (theta1, theta2); None if there is none
        within FALLBACK_BELOW of the catch angle. phi'' jumps at the catch angle and at both ends of the transition:
        the panels end there and the integrands are taken at their midpoints (a trapezoid over those jumps put the
        start's release rate 0.9 % off)."""
        th1c = self.start[0]
        t0 = th1c - self.grid(th10)[2]
        lo = th1c - FALLBACK_BELOW
        cuts = [lo, t0, th1c, th10]
        edges = np.concatenate([np.linspace(a_, b_, max(2, int(n * (b_ - a_) / (th10 - lo))) + 1)[:-1]
                                for a_, b_ in zip(cuts, cuts[1:])] + [[th10]])
        mid = 0.5 * (edges[1:] + edges[:-1])
        hs = np.diff(edges)
        phi, dphi, ddphi = self.shape_at(mid, A, th10, c)
        D, C, G, _, _ = leapsim.constraint_terms(self.m, mid, phi, dphi, ddphi)
        # from the top, as far down as the constrained inertia stays regular
        Dr = D[::-1]
        bad = np.nonzero(Dr <= 0.05 * np.abs(Dr[0]))[0]
        m_ = bad[0] if len(bad) else len(Dr)
        if m_ < 2:
            return None
        ar, fr, hr = (2 * C / D)[::-1][:m_], (-G / D)[::-1][:m_], hs[::-1][:m_]
        # R(th) = int_th^th10 a, I(th) = int_th^th10 f exp(-R) at the panels' lower edges: from rest at th the
        # release has z = I
        R = np.concatenate([[0.0], np.cumsum(hr * ar)])
        I = np.concatenate([[0.0], np.cumsum(hr * fr * np.exp(-0.5 * (R[1:] + R[:-1])))])
        z_rel = 0.5 * rel.dth1 ** 2
        hit = np.nonzero((I[1:] >= z_rel) & (I[:-1] < z_rel))[0]
        if not len(hit):
            return None
        j = hit[0]
        u = (z_rel - I[j]) / (I[j + 1] - I[j])
        ths = th10 - (np.sum(hr[:j]) + hr[j] * u)
        return float(ths), float(self.shape_at(np.array([ths]), A, th10, c)[0][0])

    def fit_transition(self, A, th10, c, rel):
        """The longest transition (at most TRANSITION) below which the fallback's rest start lies on the pump
        constraint, REST_CLEAR clear of it: the firmware pumps on that constraint to the rest start's energy and
        takes off at its back extreme, which is the rest start only there. False if none of at least
        MIN_TRANSITION does."""
        self.transition = TRANSITION
        for _ in range(4):
            rs = self.rest_start(A, th10, c, rel)
            if rs is None:
                return False
            T = self.grid(th10)[2]
            room = self.start[0] - rs[0] - REST_CLEAR
            if T <= room + 1e-12:
                return True
            if room < MIN_TRANSITION:
                return False
            self.transition = room
        return False

    def e_pump_of(self, A, th10, c, rel):
        rs = self.rest_start(A, th10, c, rel)
        return float("nan") if rs is None else float(self.m.potential(*rs))

    def corrects(self, x, strategy, n_takeoff, n_flight):
        """Caught in the reduced model, with the in-flight correction and the release at the first tick past
        theta10: from the catch's angle with its rate START_RATE_ERR off either way, and from the fallback, the
        pump's back extreme with the pump FALLBACK_PUMP_ERROR off its target either way."""
        A, th10, c, _, _, _ = self.unpack(x)
        if not self.fit_transition(A, th10, c, self.release(A, th10, c)):
            return False
        f = takeoff._finish(self, x, strategy, n_takeoff, n_flight).fields()
        if not math.isfinite(f["e_pump"]):
            return False
        th1, _, dth1, _ = self.start
        th1 += ON_TABLE
        runs = [(f, (th1, dth1 * (1 + sg * START_RATE_ERR))) for sg in (-1, 1)]
        runs += [(dict(f, e_pump=f["e_pump"] + sg * FALLBACK_PUMP_ERROR), None) for sg in (-1, 1)]
        for fr, st in runs:
            sim = leapsim.simulate(self.robot, fr, release="tick", correct=True, start=st)
            if not (sim["caught"] and sim["within_limits"]):
                return False
            if st is None and abs(sim["correction"]["dtheta2f"]) > self.mg.corr_theta2f:
                return False   # near a fold of the catch: a realistic robot's slower release has none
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


def _table(robot, k, b, degree, n_takeoff, n_flight):
    """The warm-start table of the take-off planner's default margins (its plans from a back extreme), or None."""
    from ricochet.plan import warmstart
    return warmstart.load_for(robot, Margins(), k, b, degree, n_takeoff, n_flight)


def _table_seeds(prob, robot, k, b, degree, n_takeoff, n_flight, n=TABLE_SEEDS):
    """Seeds from the warm-start table (ricochet.plan.warmstart): the plans of the course from a back extreme whose
    pump energy is nearest the catch's (pinned_starts), as the fields _seed_from reads; [] without a table."""
    table = _table(robot, k, b, degree, n_takeoff, n_flight)
    if not table or not hasattr(table, "pinned_starts"):
        return []
    base = _Problem(robot, prob.d, prob.h, k, b, degree, Margins())
    e_catch = float(base.m.energy(*prob.start))
    out = []
    for _, _, _, x in table.pinned_starts(prob.d, prob.h, e_catch, takeoff.START_WEIGHT, base.e_max)[:n]:
        A, th10, c, th2f, tf, _ = base.unpack(np.asarray(x, float)[:base.nx])
        rel = base.release(A, th10, c)
        out.append({"theta10": rel.th1, "theta20": rel.th2, "dtheta10": rel.dth1, "dtheta20": rel.dth2,
                    "theta2f": float(th2f), "tf": float(tf)})
    return out


def plan_ricochet(d, h, start, robot=None, k=0.5, b=0.0, degree=8, n_takeoff=64, n_flight=64, margins=None,
                  seed=None, search=True, stage2_rounds=4, stage2_backoff=0.02, verify=True, catch_band=None,
                  band_search=True):
    """Plan leap (d, h) to start from start = (theta1, theta2, theta1', theta2') on the bar, the state a catch
    leaves (ricochet.plan.catch.CatchState.state(), bar B's frame) moving forwards: a TakeoffPlan whose take-off
    table begins at start's theta1, or InfeasibleCourse. seed: the plan of the same gap from a back extreme
    (plan_takeoff), the first start tried; search: then the take-off planner's seeds if that gives none.
    (k, b) stay the plan's pump constraint (the fallback's). catch_band: what its own catch must leave on the next
    bar (ricochet.plan.catch.band_before), as plan_takeoff's."""
    t_start = time.perf_counter()
    robot = robot or load()
    margins = margins or RICOCHET_MARGINS
    vals = tuple(start)
    if len(vals) != 4 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
        raise InfeasibleCourse(f"start {vals!r} is not four finite numbers (theta1, theta2, theta1', theta2')")
    if not vals[2] >= MIN_START_RATE:
        raise InfeasibleCourse(f"the catch leaves theta1' = {vals[2]:.2f} rad/s: a take-off on the way needs at "
                               f"least {MIN_START_RATE} rad/s forwards")
    if abs(vals[3] / vals[2]) > MAX_RATE_RATIO:
        raise InfeasibleCourse(f"the catch leaves the arm at {vals[3]:.2f} rad/s against theta1' = {vals[2]:.2f}: "
                               f"no take-off line through it (|theta2'/theta1'| > {MAX_RATE_RATIO:g})")
    prob = RicochetProblem(robot, d, h, k, b, degree, margins, vals)
    prob.n_table = n_takeoff
    if catch_band is not None:
        catch.check_band(catch_band)
    stage2 = dict(rounds=stage2_rounds, backoff=stage2_backoff, n_takeoff=n_takeoff, n_flight=n_flight)
    found = None
    seeds = [seed] if seed is not None else _table_seeds(prob, robot, k, b, degree, n_takeoff, n_flight)
    for sd in seeds:
        x0 = np.clip(_seed_from(prob, sd), *prob.bounds())
        for screen in STAGE1_SCREENS:
            prob.robust = False
            # stage 1 only meets the catch for stage 2 to start from: stage 2's stopping rule (the tight default
            # took 12 % more CPU over the chain of 40 leaps for the same 24 plans)
            x1 = prob.solve(x0, maxeval=STAGE1_EVALS, ftol=takeoff.STAGE2_FTOL, xtol=takeoff.STAGE2_FTOL,
                            ctol=takeoff.STAGE2_CTOL, screen=screen)
            ev, iv = prob.violation(x1)
            if not (ev <= 1e-6 and iv <= 1e-4):
                break   # no catch from this seed: the other path to it is not tried either
            xa = takeoff._robust_stage(prob, x1, "ricochet", stage2)
            if xa is not None:
                found = (prob.objective(xa), "ricochet", xa, True)
                break
        if found is not None:
            break
    if found is None and search:
        found = takeoff._full_search(prob, stage2, 3, 1, SEARCH_STARTS, SEARCH_STARTS, SEARCH_STARTS)
        if not found[3]:
            raise InfeasibleCourse(f"no take-off on the way keeps the correction margins at d = {d}, h = {h}")
    if found is None:
        raise InfeasibleCourse(f"the seed gives no take-off on the way at d = {d}, h = {h}")
    # as plan_takeoff: not asked where the table found no plan of this gap that keeps the band
    if catch_band is not None and (band_search or not takeoff.band_out_of_reach(
            _table(robot, k, b, degree, n_takeoff, n_flight), d, h)):
        found = takeoff.keep_band(prob, found, catch_band, stage2, search=(lambda: takeoff._full_search(
            prob, stage2, 3, 1, SEARCH_STARTS, SEARCH_STARTS, SEARCH_STARTS)) if band_search else None)
    objective, _, x, robust = found
    strategy = "ricochet"   # (whichever seed family the search's optimum came from: the kind of plan is this)
    plan = takeoff._finish(prob, x, strategy, n_takeoff, n_flight)
    if not math.isfinite(plan.e_pump):
        raise InfeasibleCourse(f"the take-off on the way at d = {d}, h = {h} has no rest start to fall back to")
    plan.robust, plan.objective, plan.search = robust, float(objective), "ricochet"
    plan.start = [float(v) for v in vals]
    plan.catch_band = None if prob.catch_band is None else list(prob.catch_band)
    plan.plan_time_s = time.perf_counter() - t_start
    if verify:
        sim = leapsim.simulate(robot, plan.fields(), dt=1e-3, release="exact", start=(vals[0] + ON_TABLE, vals[2]))
        plan.verify = {k_: sim[k_] for k_ in ("miss_m", "caught", "release_error", "peak_torque", "within_limits")
                       if k_ in sim}
        if not sim["caught"] or not sim["within_limits"]:
            raise InfeasibleCourse(f"the take-off on the way at d = {d}, h = {h} does not fly in the reduced model: "
                                   f"{sim.get('reason') or 'outside the limits'}")
    return plan
