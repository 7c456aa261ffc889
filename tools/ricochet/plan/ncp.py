"""The Natural Constraint Planner (NCP): a free-flight plan from bar A (origin) to bar B = (d, h).

Unknowns (theta_c0, theta_cf); l_c0, l_cf follow from the natural constraint theta2 = k theta1 + b, the parabola
with the designated take-off angle beta0 gives tf and v0 in closed form, the pinned Jacobian (25) the release
rates, and the rotation residual e = theta1(tf) - theta1f must vanish. One equation, two unknowns: the solutions
form a one-parameter family (docs/ncp.md). Three ways to pick a member:

  paper    MATLAB-fminsearch on e^2 from (beta0, beta0), default options: what produced the paper's TABLE III.
  fold     the fold of the family (the smallest theta_c0 with a solution, two roots merging): the Section IV-A example.
  default  least take-off energy (the energy the swing must pump, e_pump) over the family and over whole extra turns
           of link 1 in flight, under the robot's joint-angle and joint-rate limits; parameterised by theta_cf
           (a well-posed 1-D root for theta_c0), C1 flight profile (no release impulse). Argued in docs/ncp.md.

The residual depends on d only (through dx = d - l_cf sin theta_cf - l_c0 sin theta_c0; v0 tf = dx / cos beta0),
not on h or g: the family is found once per d and h enters only through tf, v0, energy and the rate limits. That
is what makes plan_grid cheap. plan() in default mode runs the same steps for its one course with the per-member
work on Python floats (ncp_scalar), which is what makes a single plan cheap; both give the same plans to rounding.
"""
import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from ricochet.plan import model, ncp_scalar, profiles
from ricochet.plan.fminsearch import fminsearch
from ricochet.params import load

MODES = ("paper", "fold", "default")
DEFAULT_PROFILE = {"paper": "half_sine", "fold": "half_sine", "default": "c1"}
TURNS = (-1, 0, 1, 2)          # whole extra turns of link 1 the default mode considers
E_TOL = 1e-11                  # rad: a root is a root
# Search grid of the family (theta_c0 along the columns' root axis, theta_cf across).
TH10_GRID = np.linspace(-1.45, 1.55, 121)
THCF_GRID = np.linspace(-1.5, 1.5, 21)
# Ranges of the plan container (docs/plan-container.md) that a default plan must also respect.
DTH1_MAX, V0_MAX, H0_MAX, TF_RANGE = 30.0, 20.0, 50.0, (0.05, 3.0)


class Infeasible(ValueError):
    """No plan for this course; .reason says why in one line."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


@dataclass
class Plan:
    mode: str
    profile: str
    d: float
    h: float
    k: float
    b: float
    beta0: float
    turns: int
    theta_c0: float
    l_c0: float
    theta_cf: float
    l_cf: float
    v0: float
    tf: float
    theta10: float
    theta20: float
    dtheta10: float
    dtheta20: float
    theta1f: float       # includes the whole turns: theta1(tf) = theta1f when e = 0
    theta2f: float
    H0: float
    e: float
    e_pump: float        # take-off energy above hanging at rest, J
    x0: float
    y0: float

    def to_dict(self):
        return {k: (v if isinstance(v, (str, int)) else float(v)) for k, v in asdict(self).items()}


# ---------------------------------------------------------------- the reduced problem, vectorised

def _takeoff(r, th10, k, b, beta0):
    """The release posture on the natural constraint and its rates per unit CoM speed, from theta10 (explicit; the
    searches run on theta10, which maps one-to-one onto theta_c0 = theta10 + ftheta(k theta10 + b))."""
    th10 = np.asarray(th10, float)
    th20 = k * th10 + b
    thc0 = model.theta_c(r, th10, th20)
    lc0 = model.lc_of(r, th20)
    ok0 = (1.0 + k * model.dftheta(r, th20)) > 0.05
    a1, a2 = model.release_rates(r, th10, th20, 1.0, beta0)
    return dict(thc0=thc0, th10=th10, th20=th20, lc0=lc0, ok0=ok0, x0=lc0 * np.sin(thc0), y0=-lc0 * np.cos(thc0),
                a1=a1, a2=a2, eta=model.angular_momentum(r, th20, a1, a2))


def _landing(r, thcf, k, b):
    """The catch posture (depends on theta_cf only)."""
    th1f, th2f, lcf, okf = model.landing_posture(r, thcf, k, b)
    return dict(thcf=thcf, th1f=th1f, th2f=th2f, lcf=lcf, okf=okf, sf=lcf * np.sin(thcf))


def _combine(r, d, T, L, beta0, kind, coarse=False):
    """Everything that does not depend on h, from a take-off and a landing (broadcast against each other)."""
    dx = d - L["sf"] - T["x0"]
    D = dx / math.cos(beta0)                       # = v0 tf
    _, c2, c3, _, _ = model.momentum_coeffs(r)
    c1 = 1.0 / (r.m1 + r.m2)
    with np.errstate(invalid="ignore", over="ignore"):
        tau = profiles.shape_integral(kind, c2, c3, T["th20"], L["th2f"], D * T["a2"], coarse=coarse)
        e = T["th10"] + D * T["eta"] * tau / c1 - model.path_term(r, T["th20"], L["th2f"]) - L["th1f"]
    ok = T["ok0"] & L["okf"] & (dx > 0) & np.isfinite(e)
    return {**T, **L, "dx": dx, "D": D, "e": e, "ok": ok}


def _shape(r, d, th10, thcf, beta0, k, b, kind, coarse=False):
    """Everything that does not depend on h. Broadcasts theta10 against theta_cf (and d)."""
    return _combine(r, d, _takeoff(r, th10, k, b, beta0), _landing(r, thcf, k, b), beta0, kind, coarse)


def _kinematics(r, s, h, beta0):
    """Add the h-dependent part: tf, v0, release rates, H0, take-off energy. Broadcasts h against s."""
    lcf, thcf = s["lcf"], s["thcf"]
    dy = h - lcf * np.cos(thcf) - s["y0"]
    q = s["dx"] * math.tan(beta0) - dy
    with np.errstate(invalid="ignore", divide="ignore"):
        tf = np.sqrt(2.0 * q / r.g)
        v0 = s["D"] / tf
    dth10, dth20 = v0 * s["a1"], v0 * s["a2"]
    H0 = v0 * s["eta"]
    E = model.energy(r, s["th10"], s["th20"], dth10, dth20) - model.energy_rest(r)
    return dict(tf=tf, v0=v0, dth10=dth10, dth20=dth20, H0=H0, E=E, okq=q > 0)


def residual(d, h, theta_c0, theta_cf, beta0=math.pi / 4, k=0.5, b=0.0, profile="half_sine", turns=0, robot=None,
             theta10=None):
    """e(theta_c0, theta_cf) and the plan quantities, for any (arrays broadcast). NaN where no parabola exists.
    Pass theta10 instead of theta_c0 (theta_c0=None) to skip the natural-constraint inversion."""
    r = robot or load()
    if theta10 is None:
        theta10, ok = model.natural_theta1(r, theta_c0, k, b)
        theta10 = np.where(ok, theta10, np.nan)
    s = _shape(r, d, np.asarray(theta10, float), np.asarray(theta_cf, float), beta0, k, b, profile)
    kin = _kinematics(r, s, h, beta0)
    out = {**s, **kin}
    out["e"] = np.where(s["ok"] & kin["okq"], s["e"] - 2 * math.pi * turns, np.nan)
    return out


def _root_th10(r, d, thcf, lo, hi, elo, ehi, beta0, k, b, kind, shift, iters=40):
    """Safeguarded Newton (finite-difference slope, bisection fallback) for e(theta10, theta_cf) = shift in [lo, hi],
    vectorised over candidates. Stops when the residual is below E_TOL or the Newton step below 1e-10 (quadratic
    convergence: the error after such a step is ~1e-17). Returns (theta10, converged)."""
    lo, hi, elo = lo.copy(), hi.copy(), elo - shift
    x = lo - elo * (hi - lo) / ((ehi - shift) - elo)        # secant start from the (coarse) bracket values
    x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, 0.5 * (lo + hi))
    hstep = 1e-7
    L = _landing(r, np.stack([thcf, thcf]), k, b)            # fixed during the search
    done = np.zeros(x.shape, bool)
    for _ in range(iters):
        xx = np.stack([x, x + hstep])
        f = _combine(r, d, _takeoff(r, xx, k, b, beta0), L, beta0, kind)["e"] - shift
        fx, slope = f[0], (f[1] - f[0]) / hstep
        done = np.abs(fx) < E_TOL
        if done.all():
            break
        # keep the bracket: the side with the same sign as lo moves
        same = np.sign(fx) == np.sign(elo)
        lo = np.where(same, x, lo)
        elo = np.where(same, fx, elo)
        hi = np.where(same, hi, x)
        xn = x - fx / slope
        bad = ~np.isfinite(xn) | (xn <= lo) | (xn >= hi)
        x = np.where(done, x, np.where(bad, 0.5 * (lo + hi), xn))
        done = done | (~bad & (np.abs(fx / slope) < 1e-10))
        if done.all():
            break
    return x, done


def _family(r, d, beta0, k, b, kind, turns):
    """All members of the family on the theta_cf grid, for one d: arrays (theta_cf, theta10, turns), each solved
    to E_TOL from its coarse-grid bracket."""
    j, i, n, _, e0, e1 = _brackets(r, d, beta0, k, b, kind, turns)
    if j.size == 0:
        return np.empty(0), np.empty(0), np.empty(0, int)
    thcf = THCF_GRID[j]
    x, conv = _root_th10(r, d, thcf, TH10_GRID[i], TH10_GRID[i + 1], e0 + 2 * math.pi * n, e1 + 2 * math.pi * n,
                         beta0, k, b, kind, 2 * math.pi * n)
    return thcf[conv], x[conv], n[conv]


def _limits_ok(r, kind, s, kin, turns):
    """The default mode's feasibility: joint-angle and joint-rate limits over the whole flight (the release and
    the catch included), and the plan container's ranges."""
    lo, hi, rate_s = profiles.extrema(kind, s["th20"], s["th2f"], kin["dth20"] * kin["tf"])
    rate = np.maximum(rate_s / kin["tf"], np.abs(kin["dth20"]))
    th1f = s["th1f"] + 2 * math.pi * turns
    return (kin["okq"] & (np.maximum(-lo, hi) <= r.theta2_max) & (rate <= r.rate_max)
            & (np.abs(kin["dth10"]) <= DTH1_MAX) & (kin["v0"] <= V0_MAX) & (np.abs(kin["H0"]) <= H0_MAX)
            & (kin["tf"] >= TF_RANGE[0]) & (kin["tf"] <= TF_RANGE[1]) & (np.abs(s["th10"]) <= math.pi)
            & (th1f >= -2 * math.pi) & (th1f <= 4 * math.pi))


# ---------------------------------------------------------------- building a Plan

def _make_plan(r, mode, kind, d, h, k, b, beta0, th10, thcf, turns):
    o = residual(d, h, None, thcf, beta0, k, b, kind, turns, robot=r, theta10=th10)
    e = float(o["e"])
    vals = {n: float(o[n]) for n in ("tf", "v0", "dth10", "dth20", "H0", "E", "thc0")}
    if not all(math.isfinite(v) for v in vals.values()) or not math.isfinite(e):
        raise Infeasible(f"no parabola from theta10={th10:.4f} to theta_cf={thcf:.4f} at beta0={beta0:.4f}")
    return Plan(mode=mode, profile=kind, d=float(d), h=float(h), k=float(k), b=float(b), beta0=float(beta0),
                turns=int(turns), theta_c0=vals["thc0"], l_c0=float(o["lc0"]), theta_cf=float(thcf),
                l_cf=float(o["lcf"]), v0=vals["v0"], tf=vals["tf"], theta10=float(o["th10"]),
                theta20=float(o["th20"]), dtheta10=vals["dth10"], dtheta20=vals["dth20"],
                theta1f=float(o["th1f"]) + 2 * math.pi * turns, theta2f=float(o["th2f"]), H0=vals["H0"], e=e,
                e_pump=vals["E"], x0=float(o["x0"]), y0=float(o["y0"]))


def _check_inputs(d, h, beta0, k, b, mode, kind):
    for name, v in (("d", d), ("h", h), ("beta0", beta0), ("k", k), ("b", b)):
        if not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
            raise Infeasible(f"{name} = {v!r} is not a finite number")
    if mode not in MODES:
        raise Infeasible(f"mode {mode!r}: expected one of {', '.join(MODES)}")
    if kind not in profiles.KINDS:
        raise Infeasible(f"profile {kind!r}: expected one of {', '.join(profiles.KINDS)}")
    if d <= 0:
        raise Infeasible(f"d = {d} m: bar B must lie ahead of bar A (d > 0)")
    if not 0.0 < beta0 < math.pi / 2:
        raise Infeasible(f"beta0 = {beta0} rad: the take-off angle must lie in (0, pi/2)")


def plan(d, h, beta0=math.pi / 4, k=0.5, b=0.0, mode="default", robot=None, profile=None):
    """One plan for the gap (d, h). Raises Infeasible(reason) when the course has none in this mode."""
    kind = profile or DEFAULT_PROFILE.get(mode, "c1")
    _check_inputs(d, h, beta0, k, b, mode, kind)
    r = robot or load()
    if mode == "paper":
        return _plan_paper(r, kind, d, h, beta0, k, b)
    if mode == "fold":
        return _plan_fold(r, kind, d, h, beta0, k, b)
    out = _default_one(r, kind, float(d), float(h), beta0, k, b)
    if isinstance(out, Infeasible):
        raise out
    return out


# ---------------------------------------------------------------- paper mode

def _plan_paper(r, kind, d, h, beta0, k, b):
    def f(x):
        o = residual(d, h, x[0], x[1], beta0, k, b, kind, 0, robot=r)
        e = float(o["e"])
        return e * e if math.isfinite(e) else math.inf   # outside the parabola's domain: worst possible
    res = fminsearch(f, [beta0, beta0])
    if not math.isfinite(res.fval) or res.fval > 1e-4:
        raise Infeasible(f"paper mode: fminsearch from (beta0, beta0) stopped at e^2 = {res.fval:.3g}, not on the "
                         f"family (d = {d}, h = {h}, beta0 = {beta0:.4f})")
    th10, ok = model.natural_theta1(r, float(res.x[0]), k, b)
    if not ok:
        raise Infeasible(f"paper mode: theta_c0 = {res.x[0]:.4f} has no natural-constraint posture")
    p = _make_plan(r, "paper", kind, d, h, k, b, beta0, float(th10), float(res.x[1]), 0)
    p.theta_c0 = float(res.x[0])   # fminsearch's own iterate, to the last bit
    return p


# ---------------------------------------------------------------- fold mode

def _plan_fold(r, kind, d, h, beta0, k, b):
    """Newton on (e, de/dtheta_cf) = 0 from the family's smallest theta_c0 on the grid (turns = 0). The search runs
    on (theta10, theta_cf); theta10 -> theta_c0 is increasing, so the smallest theta10 is the smallest theta_c0."""
    thcf, th10, _ = _family(r, d, beta0, k, b, kind, (0,))
    if th10.size == 0:
        raise Infeasible(f"fold mode: no solution at all for d = {d} at beta0 = {beta0:.4f}")
    # local minima of theta10 along the branches (neighbour columns, nearest root, same branch if within 0.15)
    step = THCF_GRID[1] - THCF_GRID[0]
    minima = []
    for c in range(th10.size):
        nbrs = []
        for sgn in (-1, 1):
            m = np.nonzero(np.isclose(thcf, thcf[c] + sgn * step))[0]
            m = m[np.abs(th10[m] - th10[c]) < 0.15]
            nbrs.append(th10[m[np.argmin(np.abs(th10[m] - th10[c]))]] if m.size else None)
        if all(v is not None and v > th10[c] for v in nbrs):
            minima.append(c)
    if not minima:
        raise Infeasible(f"fold mode: the family has no fold for d = {d} at beta0 = {beta0:.4f} "
                         f"(theta_c0 is monotone in theta_cf on [{THCF_GRID[0]:.2f}, {THCF_GRID[-1]:.2f}])")
    i = min(minima, key=lambda c: th10[c])
    x = np.array([th10[i], thcf[i]])
    hh = 1e-5
    st = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1]], float) * hh
    for _ in range(30):
        p = x + st
        ev = _shape(r, d, p[:, 0], p[:, 1], beta0, k, b, kind)["e"]
        e0 = ev[0]
        e_c = (ev[1] - ev[2]) / (2 * hh)
        e_f = (ev[3] - ev[4]) / (2 * hh)
        e_cc = (ev[1] - 2 * e0 + ev[2]) / hh ** 2
        e_ff = (ev[3] - 2 * e0 + ev[4]) / hh ** 2
        e_cf = (ev[5] - ev[1] - ev[3] + 2 * e0 - ev[2] - ev[4] + ev[6]) / (2 * hh ** 2)
        F = np.array([e0, e_f])
        J = np.array([[e_c, e_f], [e_cf, e_ff]])
        try:
            dx = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            break
        x = x + np.clip(dx, -0.05, 0.05)
        if abs(e0) < E_TOL and np.max(np.abs(dx)) < 1e-9:
            break
    e_fin = float(_shape(r, d, x[0], x[1], beta0, k, b, kind)["e"])
    if not (abs(e_fin) < 1e-9 and THCF_GRID[0] < x[1] < THCF_GRID[-1]):
        raise Infeasible(f"fold mode: Newton on the fold did not converge for d = {d} (|e| = {abs(e_fin):.2g})")
    p = _make_plan(r, "fold", kind, d, h, k, b, beta0, float(x[0]), float(x[1]), 0)
    if not math.isfinite(p.tf):
        raise Infeasible(f"fold mode: no parabola reaches bar B at h = {h} from the fold")
    return p


# ---------------------------------------------------------------- default mode, vectorised over (d, h)

def plan_grid(d_array, h_array, beta0=math.pi / 4, k=0.5, b=0.0, robot=None, profile="c1", _raise=False):
    """Default-mode plans for every (d, h) of the outer grid d_array x h_array.

    Returns a 2-D object array plans[i, j] (a Plan, or an Infeasible holding the reason). The family is found
    once per d (it does not depend on h); each h then picks its least-energy feasible member, refined in theta_cf
    by a parabolic step on the energy along its branch."""
    r = robot or load()
    kind = profile
    d_array = np.atleast_1d(np.asarray(d_array, float))
    h_array = np.atleast_1d(np.asarray(h_array, float))
    out = np.empty((d_array.size, h_array.size), dtype=object)
    for i, d in enumerate(d_array):
        try:
            _check_inputs(float(d), 0.0, beta0, k, b, "default", kind)
            for j, h in enumerate(h_array):
                _check_inputs(float(d), float(h), beta0, k, b, "default", kind)
        except Infeasible as exc:
            if _raise:
                raise
            out[i, :] = exc
            continue
        row = _default_row(r, kind, float(d), h_array, beta0, k, b)
        for j in range(h_array.size):
            if _raise and isinstance(row[j], Infeasible):
                raise row[j]
            out[i, j] = row[j]
    return out


@functools.lru_cache(maxsize=64)
def _grid_parts(r, k, b, beta0, kind):
    """The d-independent part of the coarse search grid (memoised per robot, constraint, take-off angle, profile):
    postures, the path term, and the half-sine part of theta2 at the coarse quadrature nodes."""
    T = _takeoff(r, TH10_GRID[:, None], k, b, beta0)
    L = _landing(r, THCF_GRID[None, :], k, b)
    s, w = profiles.nodes(kind, coarse=True)
    th20, th2f = T["th20"][..., None], L["th2f"][..., None]
    base = th20 + 0.5 * (th2f - th20) * (1.0 - np.cos(math.pi * s))
    with np.errstate(invalid="ignore"):
        const = T["th10"] - model.path_term(r, T["th20"], L["th2f"]) - L["th1f"]
    return T, L, base, s * (1.0 - s) ** 2 if kind == "c1" else None, w, const


def _in_range(v, lo, hi):
    return (v >= lo) & (v <= hi)


@functools.lru_cache(maxsize=64)
def _grid_fixed(r, k, b, beta0, kind):
    """The coarse grid's e = const + D eta tau M rearranged so that a new d costs few passes over the 121 x 21 x 10
    nodes. D = (d - sf - x0) / cos(beta0) is affine in d, so the C1 node angle base + D a2 bump splits into a
    d-independent part A and d B (B: one row of 10 per theta10): c3 cos(A + d B) = Re(Z e^(i d B)) with
    Z = c3 e^(i A) memoised, so a new d needs only the 121 x 10 values e^(i d B). The half-sine tau does not
    depend on d."""
    T, L, base, bump, w, const = _grid_parts(r, k, b, beta0, kind)
    _, c2, c3, _, _ = model.momentum_coeffs(r)
    cb = math.cos(beta0)
    th20 = T["th20"]
    fixed = dict(sf=L["sf"], x0=T["x0"], eta_M=T["eta"] * (r.m1 + r.m2), const=const, w=w, c2=c2, cb=cb,
                 ok_static=T["ok0"] & L["okf"],
                 # per column, for the default mode's candidates: catch posture, and theta1f's range for each turn
                 th2f_j=L["th2f"][0], sf_j=L["sf"][0], lcfc_j=(L["lcf"] * np.cos(L["thcf"]))[0],
                 th1f_ok=_in_range(L["th1f"][0] + 2 * math.pi * np.arange(min(TURNS), max(TURNS) + 1)[:, None],
                                   -2 * math.pi, 4 * math.pi),
                 # e jumps through infinity where the release posture crosses theta20 = 0 (det J = 0): not a root
                 no_pole=np.sign(th20[:-1]) == np.sign(th20[1:]), windows={})
    with np.errstate(invalid="ignore", over="ignore"):
        if bump is None:
            fixed["tau"] = (w / (c2 + c3 * np.cos(base))).sum(-1)
        else:
            a2c = (T["a2"] / cb)[..., None]                         # (121, 1, 1)
            A = base - ((L["sf"] + T["x0"])[..., None] * a2c) * bump
            fixed.update(B=(a2c * bump)[:, 0, :], Z=c3 * np.exp(1j * A),
                         # tau = sum w / (c2 + c3 cos) lies in [1/(c2 + c3), 1/(c2 - c3)] (sum w = 1), widened
                         tlo=(1 - 1e-9) / (c2 + abs(c3)), thi=(1 + 1e-9) / (c2 - abs(c3)))
    return fixed


def _grid_rows(F, d, window):
    """The computed block of the coarse grid for one d: (i0, e[i0:i1], defined[i0:i1]) where defined is the static
    posture check and dx > 0 (e itself is finite there). With window = (lo, hi), only the rows of theta10 holding a
    cell whose e can lie in (lo, hi) (by the bounds of tau) are evaluated; those rows form one block (e grows fast
    away from the family), so it is a slice. Without a window (or for the half-sine profile) every row is."""
    dx = d - F["sf"] - F["x0"]
    K = (dx / F["cb"]) * F["eta_M"]
    okd = F["ok_static"] & (dx > 0)
    with np.errstate(invalid="ignore", over="ignore"):
        if "tau" in F:
            return 0, F["const"] + K * F["tau"], okd
        i0, i1 = 0, TH10_GRID.size
        if window is not None:
            wlo, whi = F["windows"].get(window) or F["windows"].setdefault(
                window, (window[0] - F["const"], window[1] - F["const"]))
            a, c = K * F["tlo"], K * F["thi"]
            rows = np.flatnonzero((okd & (np.maximum(a, c) > wlo) & (np.minimum(a, c) < whi)).any(axis=1))
            i0, i1 = (int(rows[0]), int(rows[-1]) + 1) if rows.size else (0, 0)
        U = np.exp(1j * d * F["B"][i0:i1])                          # e^(i d B), one row of 10 per theta10
        X = (F["Z"][i0:i1] * U[:, None, :]).real + F["c2"]
        return i0, F["const"][i0:i1] + K[i0:i1] * ((1.0 / X) @ F["w"]), okd[i0:i1]


def _grid_e(r, d, beta0, k, b, kind, window=None):
    """e on the coarse grid (TH10_GRID x THCF_GRID) for one d, and where it is defined (NaN outside the computed
    rows, see _grid_rows)."""
    i0, es, okd = _grid_rows(_grid_fixed(r, k, b, beta0, kind), d, window)
    e = np.full((TH10_GRID.size, THCF_GRID.size), np.nan)
    ok = np.zeros(e.shape, bool)
    e[i0:i0 + es.shape[0]] = es
    ok[i0:i0 + es.shape[0]] = okd & np.isfinite(es)
    return e, ok


def _brackets(r, d, beta0, k, b, kind, turns):
    """Coarse grid of e over (theta10, theta_cf); every sign change of e - 2 pi n along theta10 is a bracket.
    Returns (column j, lower row i, turns n, secant estimate of theta10, e at both ends), ordered by n, then i, j."""
    # Only pairs with both ends within pi of some 2 pi n can qualify: prefilter (with a margin), then test exactly.
    lo, hi = 2 * math.pi * min(turns) - math.pi - 1e-6, 2 * math.pi * max(turns) + math.pi + 1e-6
    F = _grid_fixed(r, k, b, beta0, kind)
    i0, e, okd = _grid_rows(F, d, (lo, hi))
    nr = e.shape[0]
    if nr < 2:
        return (np.empty(0, int),) * 3 + (np.empty(0),) * 3
    with np.errstate(invalid="ignore"):
        near = okd & (e > lo) & (e < hi)
    cand = np.flatnonzero(near[:-1] & near[1:] & F["no_pole"][i0:i0 + nr - 1])
    shift = 2 * math.pi * np.asarray(turns, float)[:, None]
    a, c = e[:-1].ravel()[cand] - shift, e[1:].ravel()[cand] - shift     # (turns, candidates)
    t, q = np.nonzero((np.sign(a) != np.sign(c)) & (np.abs(a) < math.pi) & (np.abs(c) < math.pi))
    flat, n, e0, e1 = cand[q], np.asarray(turns)[t], a[t, q], c[t, q]
    i, j = np.divmod(flat, THCF_GRID.size)
    i += i0
    x = TH10_GRID[i] - e0 * (TH10_GRID[i + 1] - TH10_GRID[i]) / (e1 - e0)
    return j, i, n, x, e0, e1


def _newton_th10(r, d, L, x, beta0, k, b, kind, shift, iters=8):
    """Plain Newton (finite-difference slope, steps clipped to 0.05 rad) for e(theta10, theta_cf) = shift from a good
    start, vectorised; L is the (fixed) landing of each target. Returns (theta10, converged, shape at theta10)."""
    hstep = 1e-7
    L2 = {key: np.stack([v, v]) for key, v in L.items()}
    done = np.zeros(x.shape, bool)
    for _ in range(iters):
        f = _combine(r, d, _takeoff(r, np.stack([x, x + hstep]), k, b, beta0), L2, beta0, kind)["e"] - shift
        fx, slope = f[0], (f[1] - f[0]) / hstep
        with np.errstate(invalid="ignore", divide="ignore"):
            dx = np.clip(np.where(np.isfinite(fx / slope), fx / slope, 0.0), -0.05, 0.05)
        done = np.isfinite(fx) & ((np.abs(fx) < E_TOL) | (np.abs(dx) < 1e-8))   # quadratic: next error ~1e-16
        x = np.where(np.abs(fx) < E_TOL, x, x - dx)
        if done.all():
            break
    S = _combine(r, d, _takeoff(r, x, k, b, beta0), L, beta0, kind)
    return x, done & (np.abs(S["e"] - shift) < 1e-9), S


def _pick(dct, idx):
    return {key: np.broadcast_to(v, dct["th2f"].shape)[..., idx] if np.ndim(v) else v for key, v in dct.items()}


def _default_row(r, kind, d, hs, beta0, k, b):
    """Default-mode plans for one d and every h in hs.

    1. coarse grid -> brackets of every family member on the theta_cf grid (all turns), secant estimates;
    2. energy and limits at the estimates, per h: the least-energy feasible member;
    3. a parabola through its energy and its branch neighbours' (theta_cf +- one grid step) gives the vertex;
    4. Newton to E_TOL at the vertex and at the grid member; the lower feasible one wins. If neither survives the
       accurate check, fall back to solving every bracket accurately."""
    j, i, n, xa, _, _ = _brackets(r, d, beta0, k, b, kind, TURNS)
    if j.size == 0:
        ex = Infeasible(f"no member of the NCP family reaches bar B at d = {d} m with beta0 = {beta0:.4f} "
                        f"(turns {min(TURNS)}..{max(TURNS)} of link 1 tried)")
        return [ex] * hs.size
    _, Lg, _, _, _, _ = _grid_parts(r, k, b, beta0, kind)
    Lc = {key: v[0, j] for key, v in Lg.items()}            # the landing of each candidate, from the cache
    E, okq = _candidates(r, kind, d, hs[:, None], j, n, xa, beta0, k, b)
    nh = hs.size
    rows = np.arange(nh)
    best = np.argmin(E, axis=1)
    okb = np.isfinite(E[rows, best])
    # branch neighbours of each best member: same turns, adjacent column, nearest theta10
    step = THCF_GRID[1] - THCF_GRID[0]
    nb = np.full((nh, 2), -1)
    for q, sgn in enumerate((-1, 1)):
        same = (n[None, :] == n[best][:, None]) & (j[None, :] == (j[best] + sgn)[:, None])
        dist = np.where(same, np.abs(xa[None, :] - xa[best][:, None]), np.inf)
        c = np.argmin(dist, axis=1)
        nb[:, q] = np.where(dist[rows, c] < 0.15, c, -1)
    have = okb & (nb[:, 0] >= 0) & (nb[:, 1] >= 0)
    Em = np.where(have, E[rows, np.maximum(nb[:, 0], 0)], np.inf)
    Ep = np.where(have, E[rows, np.maximum(nb[:, 1], 0)], np.inf)
    E0 = E[rows, best]
    with np.errstate(invalid="ignore"):
        curv = Em - 2 * E0 + Ep
        t = np.where(have & np.isfinite(curv) & (curv > 0), 0.5 * (Em - Ep) / curv, 0.0)
    t = np.clip(np.nan_to_num(t), -0.5, 0.5)
    xm, x0, xp = xa[np.maximum(nb[:, 0], 0)], xa[best], xa[np.maximum(nb[:, 1], 0)]
    guess = x0 + 0.5 * t * (xp - xm) + 0.5 * t * t * (xm - 2 * x0 + xp)
    # accurate solve of both targets (grid member, vertex) for every h at once
    tcf = np.concatenate([THCF_GRID[j[best]], THCF_GRID[j[best]] + t * step])
    Lv = _landing(r, tcf[nh:], k, b)
    L2 = {key: np.concatenate([Lc[key][best], Lv[key]]) for key in Lc}
    nn = np.concatenate([n[best], n[best]])
    x, conv, S2 = _newton_th10(r, d, L2, np.concatenate([x0, guess]), beta0, k, b, kind, 2 * math.pi * nn)
    hh = np.concatenate([hs, hs])
    kin2 = _kinematics(r, S2, hh, beta0)
    ok2 = conv & np.concatenate([okb, okb]) & _limits_ok(r, kind, S2, kin2, nn)
    E2 = np.where(ok2, kin2["E"], np.inf)
    res = [None] * nh
    cols = _plan_columns(S2, kin2)
    for q, h in enumerate(hs):
        c = q if E2[q] <= E2[q + nh] else q + nh
        if np.isfinite(E2[c]):
            res[q] = _plan_from("default", kind, d, float(h), k, b, beta0, cols, c, int(nn[c]))
        else:
            res[q] = _default_slow(r, kind, d, float(h), beta0, k, b, okq, q)
    return res


def _candidates(r, kind, d, hs, j, n, xa, beta0, k, b, lazy=False):
    """Take-off energy above rest (inf where a joint limit or a plan range is broken) and parabola existence of the
    candidate members theta10 = xa at the grid columns j with turns n, for every h of hs (shape (nh, 1)): the
    selection step of the default mode. The same numbers as _combine + _kinematics + _limits_ok to rounding, fused
    (the candidates' own e is not needed here). lazy: return (E, ok without the flight limits, okq, the arguments of
    _flight_ok) so that the caller samples the flight only for the members it looks at."""
    C = ncp_scalar.consts(r)
    F = _grid_fixed(r, k, b, beta0, kind)
    th2f, sf, lcfc = F["th2f_j"][j], F["sf_j"][j], F["lcfc_j"][j]
    P, Q, M = C.P, C.Q, C.M
    th20 = k * xa + b
    e1 = np.exp(1j * xa)                        # u(theta10) and u(theta10 + theta20) as complex numbers
    e2 = np.exp(1j * th20)
    cs = e2.real
    q12 = Q * (e1 * e2)
    pq = P * e1 + q12
    a, c, bb, dd = pq.real, pq.imag, q12.real, q12.imag
    cb, sb = F["cb"], math.sin(beta0)
    det = (a * dd - bb * c) / M
    a1 = (dd * cb - bb * sb) / det
    a2 = (a * sb - c * cb) / det
    eta = C.c1 * ((C.c2 + C.c3 * cs) * a1 + (C.c4 + C.c5 * cs) * a2)
    dx = d - sf - c / M                         # the CoM at release is (c, -a) / M
    D = dx / cb
    q = dx * math.tan(beta0) - (hs - lcfc + a / M)     # (nh, N)
    with np.errstate(invalid="ignore", divide="ignore"):
        tf = np.sqrt(2.0 * q / r.g)
        v0 = D / tf
    dth10, dth20 = v0 * a1, v0 * a2
    w3c = C.w3 * cs
    # kinetic energy = v0^2 (a1, a2) D(theta20) (a1, a2) / 2, potential -g (P cos theta10 + Q cos theta12)
    E = v0 * v0 * (0.5 * ((C.w1 + C.w2 + 2 * w3c) * a1 * a1 + 2 * (C.w2 + w3c) * a1 * a2 + C.w2 * a2 * a2)) - (
        r.g * a + C.e_rest)
    okq = q > 0
    ok = (okq & (np.abs(dth10) <= DTH1_MAX) & (v0 <= V0_MAX) & (np.abs(v0 * eta) <= H0_MAX) & (tf >= TF_RANGE[0])
          & (tf <= TF_RANGE[1]) & (np.abs(xa) <= math.pi) & F["th1f_ok"][n - min(TURNS), j])
    flight = (th20, th2f, dth20 * tf, tf, dth20)
    if lazy:
        return E, ok, okq, flight
    ok &= _flight_ok(r, kind, *flight)
    return np.where(ok, E, np.inf), okq


def _flight_ok(r, kind, th20, th2f, w, tf, dth20):
    """The joint-angle and joint-rate limits over the whole flight, sampled as in _limits_ok (profiles.extrema's
    65 phases, their trigonometric factors precomputed)."""
    mx, rate_s = ncp_scalar.extrema_arrays(kind, th20, th2f, w)
    return (mx <= r.theta2_max) & (np.maximum(rate_s / tf, np.abs(dth20)) <= r.rate_max)


def _default_one(r, kind, d, h, beta0, k, b):
    """_default_row for a single h, with the per-member work on floats (ncp_scalar): the same steps and the same
    numbers to rounding. Anything but the common case (no bracket, no feasible member at the estimates, neither
    accurate target feasible) goes to _default_row, which then gives its plan or its reason."""
    j, i, n, xa, _, _ = _brackets(r, d, beta0, k, b, kind, TURNS)
    slow = lambda: _default_row(r, kind, d, np.array([h]), beta0, k, b)[0]
    if j.size == 0:
        return slow()
    Er, okc, _, flight = _candidates(r, kind, d, np.array([[h]]), j, n, xa, beta0, k, b, lazy=True)
    E = np.where(okc[0], Er[0], np.inf)
    flight = np.concatenate([flight[0][None], flight[1][None], *flight[2:]])   # (5, N): _flight_ok's arguments
    Ef = E.tolist()
    known = {}

    def energy(cs):
        """E of members cs with the flight limits applied (inf where broken), sampling each member once."""
        new = [c for c in cs if c not in known and Ef[c] < math.inf]
        if new:
            known.update(zip(new, _flight_ok(r, kind, *flight[:, new]).tolist()))
        return [Ef[c] if known.get(c, False) else math.inf for c in cs]

    jl, nl, xl = j.tolist(), n.tolist(), xa.tolist()

    def neighbours(c):
        """Its branch neighbours on the grid: same turns, adjacent column, nearest theta10 (within 0.15), or -1."""
        out = []
        for jn in (jl[c] - 1, jl[c] + 1):
            dist = [(abs(xl[m] - xl[c]), m) for m in range(len(jl)) if jl[m] == jn and nl[m] == nl[c]]
            m = min(dist) if dist else (math.inf, -1)        # (ties: the first index, as np.argmin)
            out.append(m[1] if m[0] < 0.15 else -1)
        return out

    # the least-energy feasible member = the first feasible one in ascending order (stable: argmin's tie rule);
    # the first batch of flight checks includes the likely winner's neighbours, which the vertex step needs
    order = np.argsort(E, kind="stable").tolist()
    nbs0 = neighbours(order[0])
    energy(order[:4] + nbs0)
    best = -1
    for start in range(0, len(order), 4):
        cs = [c for c in order[start:start + 4] if Ef[c] < math.inf]
        ok = [c for c, v in zip(cs, energy(cs)) if math.isfinite(v)]
        if ok or len(cs) < 4:
            best = ok[0] if ok else -1
            break
    if best < 0:
        return slow()
    E0 = Ef[best]
    # the parabola through the energies of the member and its branch neighbours: its vertex in theta_cf
    nbs = nbs0 if best == order[0] else neighbours(best)
    t = 0.0
    if nbs[0] >= 0 and nbs[1] >= 0:
        Em, Ep = energy(nbs)
        curv = Em - 2 * E0 + Ep
        if math.isfinite(curv) and curv > 0:
            t = min(max(0.5 * (Em - Ep) / curv, -0.5), 0.5)
    xm, x0, xp = (float(xa[max(c, 0)]) for c in (nbs[0], best, nbs[1]))
    guess = x0 + 0.5 * t * (xp - xm) + 0.5 * t * t * (xm - 2 * x0 + xp)
    # the two targets (grid member, vertex): Newton in theta10 exactly as _newton_th10, in lockstep
    C = ncp_scalar.consts(r)
    quad = ncp_scalar.quadrature(kind)
    cb, sb, tb = math.cos(beta0), math.sin(beta0), math.tan(beta0)
    Lg = _grid_parts(r, k, b, beta0, kind)[1]
    jb = int(j[best])
    lands = [ncp_scalar.land(C, *(float(Lg[key][0, jb]) for key in ("th1f", "th2f", "lcf", "okf", "sf", "thcf")))]
    xs = [x0]
    if t != 0.0:          # (at t = 0 the vertex is the grid member itself)
        lands.append(ncp_scalar.landing(C, float(THCF_GRID[jb]) + t * float(THCF_GRID[1] - THCF_GRID[0]), k, b))
        xs.append(guess)
    turns = int(n[best])
    shift = 2 * math.pi * turns
    hstep = 1e-7
    nt = len(xs)
    done, at_x = [False] * nt, [None] * nt     # at_x: (e, parts) once |e| < E_TOL (x then stays)
    for _ in range(8):
        act = [q for q in range(nt) if at_x[q] is None]
        es, parts = ncp_scalar.residuals(C, quad, d, cb, k, b, sb, [xs[q] for q in act] + [xs[q] + hstep for q in act],
                                         [lands[q] for q in act] * 2)
        for m, q in enumerate(act):
            fx = es[m] - shift
            slope = (es[m + len(act)] - shift - fx) / hstep
            step = fx / slope if slope != 0.0 else math.inf
            step = min(max(step, -0.05), 0.05) if math.isfinite(step) else 0.0
            done[q] = math.isfinite(fx) and (abs(fx) < E_TOL or abs(step) < 1e-8)
            if abs(fx) < E_TOL:
                at_x[q] = (es[m], parts[m])
            else:
                xs[q] -= step
        if all(done):
            break
    act = [q for q in range(nt) if at_x[q] is None]
    if act:
        es, parts = ncp_scalar.residuals(C, quad, d, cb, k, b, sb, [xs[q] for q in act], [lands[q] for q in act])
        for m, q in enumerate(act):
            at_x[q] = (es[m], parts[m])
    es, parts = [v[0] for v in at_x], [v[1] for v in at_x]
    kins = [ncp_scalar.kinematics(C, h, tb, parts[q][0], lands[q], parts[q][1], parts[q][2])
            if done[q] and abs(es[q] - shift) < 1e-9 else None for q in range(nt)]
    live = [q for q in range(nt) if kins[q] is not None]
    found = [math.inf] * nt
    if live:
        mx, rs = ncp_scalar.extrema(kind, [parts[q][0][0] for q in live], [lands[q][1] for q in live],
                                    [kins[q][3] * kins[q][0] for q in live])
        for m, q in enumerate(live):
            tf, v0, dth10, dth20, H0, Ej = kins[q]
            th1f = lands[q][0] + shift
            if (mx[m] <= r.theta2_max and max(rs[m] / tf, abs(dth20)) <= r.rate_max and abs(dth10) <= DTH1_MAX
                    and v0 <= V0_MAX and abs(H0) <= H0_MAX and TF_RANGE[0] <= tf <= TF_RANGE[1]
                    and abs(xs[q]) <= math.pi and -2 * math.pi <= th1f <= 4 * math.pi):
                found[q] = Ej
    q = 0 if nt == 1 or found[0] <= found[1] else 1
    if not math.isfinite(found[q]):
        return slow()
    T, L = parts[q][0], lands[q]
    tf, v0, dth10, dth20, H0, Ej = kins[q]
    return Plan(mode="default", profile=kind, d=d, h=h, k=float(k), b=float(b), beta0=float(beta0), turns=turns,
                theta_c0=T[1], l_c0=T[2], theta_cf=L[5], l_cf=L[2], v0=v0, tf=tf, theta10=xs[q], theta20=T[0],
                dtheta10=dth10, dtheta20=dth20, theta1f=L[0] + shift, theta2f=L[1], H0=H0, e=es[q] - shift,
                e_pump=Ej, x0=T[3], y0=T[4])


_PLAN_COLUMNS = {"theta_c0": "thc0", "l_c0": "lc0", "theta_cf": "thcf", "l_cf": "lcf", "v0": "v0", "tf": "tf",
                 "theta10": "th10", "theta20": "th20", "dtheta10": "dth10", "dtheta20": "dth20", "theta1f": "th1f",
                 "theta2f": "th2f", "H0": "H0", "e": "e", "e_pump": "E", "x0": "x0", "y0": "y0"}


def _plan_columns(S, kin):
    """The Plan fields of vectorised shape and kinematics dicts as lists (one conversion per field, not per plan)."""
    shape = np.broadcast_shapes(*(np.shape(v) for v in (S["e"], kin["tf"])))
    both = {**S, **kin}
    return {f: np.broadcast_to(both[key], shape).tolist() for f, key in _PLAN_COLUMNS.items()}


def _plan_from(mode, kind, d, h, k, b, beta0, cols, c, turns):
    """A Plan from element c of _plan_columns."""
    v = {f: cols[f][c] for f in _PLAN_COLUMNS}
    v["theta1f"] += 2 * math.pi * turns
    v["e"] -= 2 * math.pi * turns
    return Plan(mode=mode, profile=kind, d=float(d), h=float(h), k=float(k), b=float(b), beta0=float(beta0),
                turns=int(turns), **v)


def _default_slow(r, kind, d, h, beta0, k, b, okq_coarse, q):
    """Every bracket solved accurately, the least-energy feasible member (no refinement): the fallback."""
    thcf, th10, n = _family(r, d, beta0, k, b, kind, TURNS)
    if th10.size:
        S = _shape(r, d, th10, thcf, beta0, k, b, kind)
        kin = _kinematics(r, S, h, beta0)
        E = np.where(_limits_ok(r, kind, S, kin, n), kin["E"], np.inf)
        c = int(np.argmin(E))
        if np.isfinite(E[c]):
            return _make_plan(r, "default", kind, d, h, k, b, beta0, float(th10[c]), float(thcf[c]), int(n[c]))
    return Infeasible(_why_infeasible(r, d, h, beta0, okq_coarse, q))


def _why_infeasible(r, d, h, beta0, okq, j):
    if not okq[j].any():
        return f"no parabola at beta0 = {beta0:.4f} reaches bar B at (d, h) = ({d}, {h}) from any family member"
    return (f"every member of the NCP family for (d, h) = ({d}, {h}) at beta0 = {beta0:.4f} breaks a joint limit "
            f"(|theta2| <= {r.theta2_max:.3f} rad, |dtheta2| <= {r.rate_max:g} rad/s) or a plan range")
