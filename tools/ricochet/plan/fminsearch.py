"""A faithful re-implementation of MATLAB's fminsearch (Lagarias et al. Nelder-Mead, as shipped since MATLAB 5).

Why not NLopt's NELDERMEAD: its initial simplex, acceptance rules and stopping tests differ, so from the same start it
walks a different path and lands elsewhere on a flat valley (here: elsewhere on the NCP's one-parameter family). The
paper's TABLE III is tied to fminsearch's path, so paper mode needs fminsearch itself. Every rule below is the
documented fminsearch rule; tests/python/test_ncp.py checks the iteration and evaluation counts that MATLAB (and
Scilab's MATLAB-compatible fminsearch, whose test suite records them) report on Rosenbrock's function.

- initial simplex: x0 plus, per coordinate j, x0 with x0[j] *= 1.05, or x0[j] = 0.00025 where it is zero (Pfeffer)
- coefficients: reflection rho = 1, expansion chi = 2, contraction psi = 0.5, shrink sigma = 0.5
- greedy-minimisation rules: expand only if f(xe) < f(xr); outside contraction accepted if f(xc) <= f(xr);
  inside contraction accepted if f(xcc) < f(worst); otherwise shrink towards the best vertex
- ordering: a stable sort of the vertex values after every iteration (ties keep their previous order)
- stop: max|f_i - f_1| <= max(TolFun, 10 eps(f_1)) AND max|x_i - x_1|_inf <= max(TolX, 10 eps(max x_1)),
  or func_evals >= MaxFunEvals, or iterations >= MaxIter (defaults 200 n each; TolX = TolFun = 1e-4)
"""
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Result:
    x: np.ndarray
    fval: float
    exitflag: int          # 1 converged, 0 hit MaxIter / MaxFunEvals
    iterations: int
    func_count: int
    path: list = field(default_factory=list)  # best vertex after each iteration (with the step name)


def _eps(x):
    return float(np.spacing(abs(float(x))))


def fminsearch(fun, x0, tol_x=1e-4, tol_fun=1e-4, max_iter=None, max_fun_evals=None, record=False):
    """Minimise fun (R^n -> R) from x0 with MATLAB fminsearch's algorithm and default options."""
    x0 = np.asarray(x0, dtype=float).ravel()
    n = x0.size
    max_iter = 200 * n if max_iter is None else int(max_iter)
    max_fun_evals = 200 * n if max_fun_evals is None else int(max_fun_evals)
    rho, chi, psi, sigma = 1.0, 2.0, 0.5, 0.5

    v = np.empty((n + 1, n))
    fv = np.empty(n + 1)
    v[0] = x0
    fv[0] = fun(x0.copy())
    for j in range(n):
        y = x0.copy()
        y[j] = (1.0 + 0.05) * y[j] if y[j] != 0.0 else 0.00025
        v[j + 1] = y
        fv[j + 1] = fun(y.copy())
    order = np.argsort(fv, kind="stable")
    v, fv = v[order], fv[order]
    itercount, func_evals = 1, n + 1
    path = [(v[0].copy(), float(fv[0]), "initial simplex")] if record else []

    while func_evals < max_fun_evals and itercount < max_iter:
        if (np.max(np.abs(fv[0] - fv[1:])) <= max(tol_fun, 10 * _eps(fv[0]))
                and np.max(np.abs(v[1:] - v[0])) <= max(tol_x, 10 * _eps(np.max(v[0])))):
            break
        xbar = v[:n].sum(axis=0) / n
        xr = (1 + rho) * xbar - rho * v[-1]
        fxr = fun(xr.copy())
        func_evals += 1
        if fxr < fv[0]:
            xe = (1 + rho * chi) * xbar - rho * chi * v[-1]
            fxe = fun(xe.copy())
            func_evals += 1
            if fxe < fxr:
                v[-1], fv[-1], how = xe, fxe, "expand"
            else:
                v[-1], fv[-1], how = xr, fxr, "reflect"
        elif fxr < fv[n - 1]:
            v[-1], fv[-1], how = xr, fxr, "reflect"
        else:
            if fxr < fv[-1]:
                xc = (1 + psi * rho) * xbar - psi * rho * v[-1]
                fxc = fun(xc.copy())
                func_evals += 1
                if fxc <= fxr:
                    v[-1], fv[-1], how = xc, fxc, "contract outside"
                else:
                    how = "shrink"
            else:
                xcc = (1 - psi) * xbar + psi * v[-1]
                fxcc = fun(xcc.copy())
                func_evals += 1
                if fxcc < fv[-1]:
                    v[-1], fv[-1], how = xcc, fxcc, "contract inside"
                else:
                    how = "shrink"
            if how == "shrink":
                for j in range(1, n + 1):
                    v[j] = v[0] + sigma * (v[j] - v[0])
                    fv[j] = fun(v[j].copy())
                func_evals += n
        order = np.argsort(fv, kind="stable")
        v, fv = v[order], fv[order]
        itercount += 1
        if record:
            path.append((v[0].copy(), float(fv[0]), how))

    # As MATLAB: hitting a limit is exit flag 0 even if the tolerances happen to hold there too.
    exitflag = 0 if func_evals >= max_fun_evals or itercount >= max_iter else 1
    return Result(x=v[0].copy(), fval=float(fv[0]), exitflag=exitflag, iterations=itercount,
                  func_count=func_evals, path=path)
