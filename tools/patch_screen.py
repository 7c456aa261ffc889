import numpy as np, nlopt, os
from ricochet.plan import takeoff
SCREEN = float(os.environ.get("SCREEN", "0.3"))
NEAR = float(os.environ.get("NEAR", "0.05"))
STATS = {"solves": 0, "resolves": 0, "rows": 0, "kept": 0}
def solve(self, x0, maxeval=400, ftol=1e-7, xtol=1e-7, ctol=(1e-10, 1e-8)):
    lo, hi = self.bounds()
    j = 2 + self.nc
    if x0[j] >= 0: lo[j] = self.mg.catch_bend
    else: hi[j] = -self.mg.catch_bend
    x = np.clip(np.asarray(x0, float), lo, hi)
    in0 = self.constraints(x)[1]
    keep = np.zeros(len(in0), bool)
    keep[self.ntau:] |= False
    budget = maxeval
    for attempt in range(4):
        keep |= in0 > -SCREEN
        idx = np.flatnonzero(keep)
        STATS["solves"] += 1; STATS["rows"] += len(in0); STATS["kept"] += len(idx)
        opt = nlopt.opt(nlopt.LD_SLSQP, self.nx)
        opt.set_lower_bounds(lo); opt.set_upper_bounds(hi)
        last = [x]; n = [0]
        def fobj(xx, grad):
            last[0] = xx.copy(); n[0] += 1
            f0 = self.objective(xx)
            if grad.size:
                grad[:] = 0.0; grad[-1] = 1.0
                if self.ns: grad[4 + self.nc] = self.start_weight
                else:
                    hs = 1e-7 * max(1.0, abs(xx[0])); xp = xx.copy(); xp[0] += hs
                    grad[0] = (self.objective(xp) - f0) / hs
            return f0
        def feq(result, xx, grad):
            eq0, _, Je, _ = self._jac(xx)
            result[:] = eq0 * 10.0
            if grad.size: grad[:] = Je * 10.0
        def fin(result, xx, grad):
            _, i0, _, Ji = self._jac(xx)
            result[:] = i0[idx]
            if grad.size: grad[:] = Ji[idx]
        opt.set_min_objective(fobj)
        opt.add_equality_mconstraint(feq, [ctol[0]] * 2)
        opt.add_inequality_mconstraint(fin, [ctol[1]] * len(idx))
        opt.set_xtol_rel(xtol); opt.set_ftol_abs(ftol); opt.set_maxeval(max(budget, 10))
        try:
            xn = opt.optimize(x)
        except (nlopt.RoundoffLimited, nlopt.runtime_error, RuntimeError, ValueError):
            xn = last[0]
        budget -= n[0]
        xn = np.asarray(xn)
        in1 = self.constraints(xn)[1]
        missed = (~keep) & (in1 > -NEAR)
        if not missed.any() or budget <= 0:
            return xn
        STATS["resolves"] += 1
        x, in0 = xn, in1
    return xn
takeoff._Problem.solve = solve
import atexit
atexit.register(lambda: print("screen", SCREEN, STATS, "kept frac", STATS["kept"] / max(1, STATS["rows"])))
