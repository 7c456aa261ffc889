"""The catch as an impact: the state and the swing energy on bar B just after gripper 2 grips it (docs/takeoff.md,
'The catch').

When gripper 2 closes on bar B the bar stops it within the impact: an impulse at gripper 2 (the bar's reaction)
and one at the shoulder (the joint's reaction, between the links). The shoulder torque is finite, so it gives no
impulse. Two angular momenta therefore carry through the impact unchanged:
- the whole robot's about bar B (the only outside impulse acts there);
- the link that does not hold the bar (link 1, the one that held bar A) about the shoulder (the only impulse on it
  acts there).
After the impact gripper 2 is pinned: two rates are left, and those two equations fix them. This is the same
plastic impact as `leapsim.catch_impact` (the projection of the free chain's velocity onto gripper 2 at rest),
written out as momentum balances; the tests check one against the other.

The state after it is given in the frame of the new bar, as the firmware takes it after a catch
(firmware/src/phase.c `caught`, `to_model`): the links swap roles (`Robot.swapped()`: link 2 now holds the bar),
theta1 is the absolute angle of the new link 1 (bar B -> shoulder) and theta2 the relative shoulder angle,
    theta1_B = theta1 + theta2 + pi,  theta2_B = -theta2,  theta1_B' = theta1' + theta2',  theta2_B' = -theta2'.
The energy is the firmware's swing energy on bar B (rc_model_energy of the swapped model): kinetic plus potential,
zero hanging straight down from bar B at rest; that is the level the next leap's pump starts from.

Frame: as in ricochet.plan.model (angles from the downward vertical, CCW positive, u(phi) = (sin phi, -cos phi)).
"""
import math
from dataclasses import dataclass, asdict

import numpy as np

from ricochet.plan import model as rmodel


@dataclass(frozen=True)
class CatchState:
    """Just after the catch, in bar B's frame (robot.swapped()); theta1 wrapped to (-pi, pi]."""
    theta1: float
    theta2: float
    dtheta1: float
    dtheta2: float
    energy: float          # swing energy on bar B: above hanging at rest from it, J (the firmware's measure)
    energy_before: float   # the flying robot's energy just before, on the same zero, J
    tip_speed: float       # gripper 2's speed just before the catch, m/s

    @property
    def energy_lost(self):
        """Kinetic energy the impact takes, J."""
        return self.energy_before - self.energy

    def state(self):
        return (self.theta1, self.theta2, self.dtheta1, self.dtheta2)

    def to_json(self):
        return dict(asdict(self), energy_lost=self.energy_lost)


def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def impact(robot, th1, th2, dth1, dth2, vcx, vcy):
    """The catch of bar B by gripper 2 from a flying state: (theta1, theta2, theta1', theta2') in bar A's frame and
    the CoM velocity (vcx, vcy), m/s. Returns a CatchState. Raises ValueError for a non-finite state."""
    vals = (th1, th2, dth1, dth2, vcx, vcy)
    if not all(isinstance(v, (int, float, np.floating)) and math.isfinite(v) for v in vals):
        raise ValueError(f"catch state {vals!r} is not six finite numbers")
    r = robot
    a = th1 + th2                                       # absolute angle of link 2 (shoulder -> gripper 2)
    ua, ub = np.array([math.sin(a), -math.cos(a)]), np.array([math.sin(th1), -math.cos(th1)])
    da, db = np.array([math.cos(a), math.sin(a)]), np.array([math.cos(th1), math.sin(th1)])   # du/dphi
    # positions from gripper 2 (the bar): link-2 CoM, shoulder, link-1 CoM
    c2 = -(r.l2 - r.lc2) * ua
    sh = -r.l2 * ua
    c1 = sh - (r.l1 - r.lc1) * ub
    # velocities before: the pinned-at-gripper-1 velocities plus the translation that gives the CoM its velocity
    v1 = r.lc1 * db * dth1
    v2 = r.l1 * db * dth1 + r.lc2 * da * (dth1 + dth2)
    M = r.m1 + r.m2
    shift = np.array([vcx, vcy]) - (r.m1 * v1 + r.m2 * v2) / M
    v1, v2 = v1 + shift, v2 + shift
    vsh = r.l1 * db * dth1 + shift
    tip = vsh + r.l2 * da * (dth1 + dth2)
    w1, w2 = dth1, dth1 + dth2                          # absolute rates of link 1 and link 2
    # the two momenta before the impact: the robot's about bar B, link 1's about the shoulder
    L_bar = r.I1 * w1 + r.m1 * _cross(c1, v1) + r.I2 * w2 + r.m2 * _cross(c2, v2)
    L_sh = r.I1 * w1 + r.m1 * _cross(c1 - sh, v1)
    # after: gripper 2 at rest; link 2 turns at wa about it, link 1 at wb: linear in (wa, wb)
    #   v2 = -(l2 - lc2) da wa,  vsh = -l2 da wa,  v1 = vsh - (l1 - lc1) db wb
    e2a = -(r.l2 - r.lc2) * da
    esa = -r.l2 * da
    e1b = -(r.l1 - r.lc1) * db
    A = np.array([
        [r.I2 + r.m2 * _cross(c2, e2a) + r.m1 * _cross(c1, esa), r.I1 + r.m1 * _cross(c1, e1b)],
        [r.m1 * _cross(c1 - sh, esa), r.I1 + r.m1 * _cross(c1 - sh, e1b)],
    ])
    wa, wb = np.linalg.solve(A, np.array([L_bar, L_sh]))
    # bar B's frame: link 2 holds the bar
    rs = r.swapped()
    t1, t2, d1, d2 = _wrap(a + math.pi), _wrap(-th2), float(wa), float(wb - wa)
    e_rest = rmodel.energy_rest(rs)
    energy = float(rmodel.energy(rs, t1, t2, d1, d2)) - e_rest
    # before, on the same zero: kinetic of the free chain + potential (the positions do not change in the impact)
    ke = 0.5 * (r.m1 * v1 @ v1 + r.m2 * v2 @ v2 + r.I1 * w1 * w1 + r.I2 * w2 * w2)
    pe = float(rmodel.energy(rs, t1, t2, 0.0, 0.0))
    return CatchState(t1, t2, d1, d2, energy, float(ke) + pe - e_rest, float(np.hypot(*tip)))


def flight_end_state(robot, plan):
    """The flying state the plan ends in at the catch (tf), from its fields (a TakeoffPlan or its fields()):
    (theta1f, theta2f, theta1'(tf), theta2'(tf), vcx, vcy). The C1 profile ends with theta2' = 0, so theta1'(tf)
    follows from H0 (eq. 6) at theta2f; the CoM velocity is the release velocity less g tf."""
    f = plan.fields() if hasattr(plan, "fields") else plan
    for k in ("theta1f", "theta2f", "tf", "v0", "beta0", "H0"):
        v = f.get(k)
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"plan field {k} = {v!r}: a catch needs a finished plan's flight end")
    th2f = f["theta2f"]
    dth1f = float(rmodel.flight_dtheta1(robot, f["H0"], th2f, 0.0))
    vcx = f["v0"] * math.cos(f["beta0"])
    vcy = f["v0"] * math.sin(f["beta0"]) - robot.g * f["tf"]
    return f["theta1f"], th2f, dth1f, 0.0, vcx, vcy


def after_plan(robot, plan):
    """The CatchState a plan leaves on bar B: the impact from its planned flight end (flight_end_state)."""
    return impact(robot, *flight_end_state(robot, plan))


# firmware/src/phase.c: above e_wrap (the least energy with link 1 pointing up, V(pi, pi) of the holding frame's
# model) the landing law takes energy out until it is below LAND_OUT_FRAC e_wrap; below e_wrap the swing law
# blends in from the post-impact state. (That is the landing without a plan. With the next leap armed at the catch
# the landing runs to that plan's target, rc_land_target, up to 0.95 of its constraint's barrier: the start level
# below stays the no-plan one, as the traverse's chained plans were made with it; docs/control.md, "What is not
# done".)
LAND_OUT_FRAC = 0.9


def wrap_energy(robot):
    """e_wrap of the robot holding bar B by gripper 2 (the swapped model): V(pi, pi) = 2 g P of that frame."""
    rs = robot.swapped()
    return float(rmodel.energy(rs, math.pi, math.pi, 0.0, 0.0) - rmodel.energy_rest(rs))


def pump_start_level(robot, state):
    """The swing level the next leap's pump can start from after this catch, J, by the firmware's landing rule: the
    post-impact energy, or LAND_OUT_FRAC e_wrap when the impact leaves more than e_wrap (the landing law hands
    over to the swing once it is below that; it may overshoot lower, so this is the most the next pump keeps)."""
    ew = wrap_energy(robot)
    return state.energy if state.energy <= ew else LAND_OUT_FRAC * ew


# The catch a leap with another after it is planned to leave on bar B (ricochet.plan.takeoff's catch band): below
# e_wrap, so the swing after it is the next take-off's and there is no landing to do (a catch above it is landed
# first: 1.4-1.7 s of landing law, then a period on the bar), with room for a robot that is not the model; swinging
# forwards, so a take-off on the way has a swing to start on; and with the arm nearly still and away from its limit.
CATCH_WRAP_FRAC = 0.92    # e_hi = this of e_wrap (27.1 J for TABLE I: 2.4 J below going over the bar)
CATCH_MIN_RATE = 1.5      # rad/s forwards just after the catch (the take-off on the way needs 1.0)
CATCH_ARM_RATE = 3.0      # |theta2'| <= this just after the catch, rad/s (with a ratio row, 2.5 theta1', the SIL's arm
#                           turned at 9-14 rad/s after the default course's leap 4 and the shoulder sat at 40 N m)
CATCH_ARM_ANGLE = 2.0     # |theta2| <= this at the catch, rad (long.json's leap 1 caught at 2.62 rad, 0.08 from the
#                           plan's angle limit, moving towards it: the shoulder sat at 40 N m and the swing fell from
#                           26.3 J to 5.7 J in 0.3 s)


def check_band(band):
    """A catch band (e_lo, e_hi, w_min) as three floats; ValueError with the reason when it is not one."""
    try:
        e_lo, e_hi, w_min = (float(v) for v in band)
    except (TypeError, ValueError):
        raise ValueError(f"catch band {band!r} is not three numbers (e_lo J, e_hi J, w_min rad/s)") from None
    if not all(math.isfinite(v) for v in (e_lo, e_hi, w_min)):
        raise ValueError(f"catch band {band!r} is not finite")
    if not 0.0 <= e_lo < e_hi:
        raise ValueError(f"catch band {band!r}: needs 0 <= e_lo < e_hi")
    if not w_min > 0.0:
        raise ValueError(f"catch band {band!r}: w_min must be > 0 rad/s (a swing forwards)")
    return e_lo, e_hi, w_min


def band_before(robot):
    """The catch band of a leap with another after it: (0, e_hi, w_min), e_hi = CATCH_WRAP_FRAC e_wrap. No floor:
    one at the next leap's least pump energy (24.1 J before the default course's leap 3) moved leap 1's catch from
    24.0 to 24.8 J, and leap 2's take-off on the way from it was then not found (a take-off on the way, or a short
    pump, makes up what the catch did not keep)."""
    return 0.0, CATCH_WRAP_FRAC * wrap_energy(robot), CATCH_MIN_RATE
