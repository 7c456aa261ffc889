"""The two-link robot's model, general in (m1, m2, l1, l2, lc1, lc2, I1, I2): CoM geometry, angular momentum about
the CoM, the pinned CoM Jacobian (paper eqs. 25-26), the free-flight rotation (6) and its integral, energy.

Conventions (docs/ncp.md): bar A at the origin, x towards bar B, y up; angles from the downward vertical,
counter-clockwise positive; u(phi) = (sin phi, -cos phi). theta1 is the absolute angle of link 1 (gripper 1 ->
shoulder), theta2 the relative shoulder angle. Every function takes a ricochet.params.Robot first and broadcasts
over numpy arrays of angles and rates.
"""
import math

import numpy as np

from ricochet.params import Robot


def u(phi):
    """Unit vector at angle phi from the downward vertical: (sin phi, -cos phi), stacked on the last axis."""
    phi = np.asarray(phi, dtype=float)
    return np.stack([np.sin(phi), -np.cos(phi)], axis=-1)


def momentum_coeffs(r: Robot):
    """c1..c5 of H = c1[(c2 + c3 cos th2) th1' + (c4 + c5 cos th2) th2'] (paper eq. 5, corrected c2)."""
    M = r.m1 + r.m2
    a = r.l1 - r.lc1          # from the link-1 CoM to the shoulder
    mu = r.m1 * r.m2
    c1 = 1.0 / M
    c2 = M * (r.I1 + r.I2) + mu * (a * a + r.lc2 * r.lc2)
    c3 = 2.0 * mu * a * r.lc2
    c4 = M * r.I2 + mu * r.lc2 * r.lc2
    c5 = mu * a * r.lc2
    return c1, c2, c3, c4, c5


# ---------------------------------------------------------------- geometry

def points(r: Robot, th1, th2, base=(0.0, 0.0)):
    """Positions of gripper 1 (base), link-1 CoM, shoulder, link-2 CoM, gripper 2 and the system CoM.
    Returns a dict of arrays with a trailing axis of 2 (x, y)."""
    th1 = np.asarray(th1, float)
    th2 = np.asarray(th2, float)
    g1 = np.broadcast_to(np.asarray(base, float), np.broadcast_shapes(th1.shape, th2.shape) + (2,))
    u1, u12 = u(th1), u(th1 + th2)
    shoulder = g1 + r.l1 * u1
    c1 = g1 + r.lc1 * u1
    c2 = shoulder + r.lc2 * u12
    return {"g1": g1, "c1": c1, "shoulder": shoulder, "c2": c2, "g2": shoulder + r.l2 * u12,
            "com": (r.m1 * c1 + r.m2 * c2) / (r.m1 + r.m2)}


def com(r: Robot, th1, th2):
    """CoM relative to gripper 1: (P u(th1) + Q u(th1 + th2)) / M, shape (..., 2)."""
    th1, th2 = np.asarray(th1, float), np.asarray(th2, float)
    return (r.P * u(th1) + r.Q * u(th1 + th2)) / r.M


def lc_of(r: Robot, th2):
    """Distance gripper 1 -> CoM: sqrt(P^2 + Q^2 + 2 P Q cos th2) / M (the general form of paper eq. 15)."""
    th2 = np.asarray(th2, float)
    return np.sqrt(r.P ** 2 + r.Q ** 2 + 2.0 * r.P * r.Q * np.cos(th2)) / r.M


def ftheta(r: Robot, th2):
    """Angle from link 1 to the gripper-1 -> CoM line: atan2(Q sin th2, P + Q cos th2) (general (13), atan not tan)."""
    th2 = np.asarray(th2, float)
    return np.arctan2(r.Q * np.sin(th2), r.P + r.Q * np.cos(th2))


def dftheta(r: Robot, th2):
    """d ftheta / d th2 = Q (Q + P cos th2) / (P^2 + Q^2 + 2 P Q cos th2)."""
    c = np.cos(np.asarray(th2, float))
    return r.Q * (r.Q + r.P * c) / (r.P ** 2 + r.Q ** 2 + 2 * r.P * r.Q * c)


def theta_c(r: Robot, th1, th2):
    """CoM angle seen from gripper 1 (from the downward vertical, CCW): th1 + ftheta(th2) (general (14))."""
    return np.asarray(th1, float) + ftheta(r, th2)


def th2_of_lc(r: Robot, lc):
    """|th2| that puts the CoM at distance lc from gripper 1 (general (23), with (M lc)^2 where the paper printed 2 lc^2).
    Raises ValueError outside the reachable range."""
    cs = ((r.M * np.asarray(lc, float)) ** 2 - r.P ** 2 - r.Q ** 2) / (2.0 * r.P * r.Q)
    if np.any(np.abs(cs) > 1.0 + 1e-12):
        raise ValueError("CoM distance out of the reachable range")
    return np.arccos(np.clip(cs, -1.0, 1.0))


# ---------------------------------------------------------------- natural constraint th2 = k th1 + b

def natural_theta1(r: Robot, thc, k, b, iters=30):
    """th1 with th1 + ftheta(k th1 + b) = thc (vectorised Newton from th1 = thc - ftheta(k thc + b), stopped once
    every residual is below 1e-15). Returns (th1, ok) where ok is False where the map is not monotone
    (1 + k ftheta' <= 0.05) or Newton failed."""
    thc = np.asarray(thc, float)
    P, Q = r.P, r.Q
    th1 = thc - ftheta(r, k * thc + b)
    for _ in range(iters):
        t2 = k * th1 + b
        c = np.cos(t2)
        g = th1 + np.arctan2(Q * np.sin(t2), P + Q * c) - thc
        dg = 1.0 + k * Q * (Q + P * c) / (P * P + Q * Q + 2 * P * Q * c)
        th1 = th1 - g / dg
        if not np.any(np.abs(g) > 1e-15):
            break
    res = th1 + ftheta(r, k * th1 + b) - thc
    ok = (dg > 0.05) & (np.abs(res) < 1e-10)
    return th1, ok


def natural_posture(r: Robot, thc, k, b):
    """Posture on the natural constraint with CoM angle thc: (th1, th2, lc, ok)."""
    th1, ok = natural_theta1(r, thc, k, b)
    th2 = k * th1 + b
    return th1, th2, lc_of(r, th2), ok


def landing_posture(r: Robot, thcf, k, b):
    """The catch posture of the NCP (paper eq. 24, corrected), in the frame of gripper 1.

    thcf is the CoM angle seen from bar B, from the downward vertical, positive towards -x. The posture is the
    natural-constraint posture of the robot hanging from gripper 2 (r.swapped()) at that CoM angle, mirrored about
    the bar-CoM line (the paper's th2f = -s). Returns (th1f, th2f, lcf, ok) with th1f on the branch near pi."""
    rs = r.swapped()
    _, s, lcf, ok = natural_posture(rs, thcf, k, b)
    # Seen from gripper 2 the relative angle is -th2 (links swap roles); the mirror flips it again: th2f = -s.
    th2f = -s
    # Direction gripper 2 -> CoM is u(-thcf); that direction equals th1 + th2 + pi - ftheta_swapped(th2).
    th1f = math.pi - thcf - th2f + ftheta(rs, th2f)
    return th1f, th2f, lcf, ok


# ---------------------------------------------------------------- velocities and momentum

def com_jacobian(r: Robot, th1, th2):
    """d(CoM)/d(th1, th2) of the pinned chain (paper eq. 26), shape (..., 2, 2)."""
    th1, th2 = np.broadcast_arrays(np.asarray(th1, float), np.asarray(th2, float))
    C1, S1, C12, S12 = np.cos(th1), np.sin(th1), np.cos(th1 + th2), np.sin(th1 + th2)
    J = np.empty(th1.shape + (2, 2))
    J[..., 0, 0] = r.P * C1 + r.Q * C12
    J[..., 0, 1] = r.Q * C12
    J[..., 1, 0] = r.P * S1 + r.Q * S12
    J[..., 1, 1] = r.Q * S12
    return J / r.M


def com_velocity(r: Robot, th1, th2, dth1, dth2):
    """CoM velocity of the pinned chain, shape (..., 2)."""
    J = com_jacobian(r, th1, th2)
    q = np.stack(np.broadcast_arrays(np.asarray(dth1, float), np.asarray(dth2, float)), axis=-1)
    return np.einsum("...ij,...j->...i", J, q)


def release_rates(r: Robot, th1, th2, v0, beta0):
    """(dth1, dth2) of the pinned chain that give the CoM the velocity v0 (cos beta0, sin beta0) (paper eq. 25),
    by the explicit 2x2 inverse. det J = P Q sin th2 / M^2: singular at th2 = 0 (the caller checks)."""
    th1, th2 = np.asarray(th1, float), np.asarray(th2, float)
    vx, vy = v0 * np.cos(beta0), v0 * np.sin(beta0)
    C1, S1, C12, S12 = np.cos(th1), np.sin(th1), np.cos(th1 + th2), np.sin(th1 + th2)
    a, bb = r.P * C1 + r.Q * C12, r.Q * C12
    c, dd = r.P * S1 + r.Q * S12, r.Q * S12
    det = (a * dd - bb * c) / r.M  # = P Q sin(th2) / M, times 1/M from J itself
    dth1 = (dd * vx - bb * vy) / det
    dth2 = (-c * vx + a * vy) / det
    return dth1, dth2


def angular_momentum(r: Robot, th2, dth1, dth2):
    """Angular momentum about the CoM (paper eq. 4 with the corrected c2); holds pinned or free."""
    c1, c2, c3, c4, c5 = momentum_coeffs(r)
    cs = np.cos(np.asarray(th2, float))
    return c1 * ((c2 + c3 * cs) * dth1 + (c4 + c5 * cs) * dth2)


def angular_momentum_direct(r: Robot, th1, th2, dth1, dth2, base_vel=(0.0, 0.0)):
    """The same, summed link by link: sum_i I_i w_i + m_i (r_i - r_c) x (v_i - v_c). For tests and the golden file."""
    th1, th2, dth1, dth2 = np.broadcast_arrays(*(np.asarray(a, float) for a in (th1, th2, dth1, dth2)))
    u1p = np.stack([np.cos(th1), np.sin(th1)], -1)          # d u(th1) / d th1
    u12p = np.stack([np.cos(th1 + th2), np.sin(th1 + th2)], -1)
    p = points(r, th1, th2)
    vb = np.asarray(base_vel, float)
    v1 = vb + r.lc1 * u1p * dth1[..., None]
    v2 = vb + r.l1 * u1p * dth1[..., None] + r.lc2 * u12p * (dth1 + dth2)[..., None]
    vc = (r.m1 * v1 + r.m2 * v2) / r.M

    def cross(a, bv):
        return a[..., 0] * bv[..., 1] - a[..., 1] * bv[..., 0]

    return (r.I1 * dth1 + r.I2 * (dth1 + dth2)
            + r.m1 * cross(p["c1"] - p["com"], v1 - vc) + r.m2 * cross(p["c2"] - p["com"], v2 - vc))


def flight_dtheta1(r: Robot, H0, th2, dth2):
    """Free-flight rate of link 1 for a given shoulder motion, from conservation of H (paper eq. 6)."""
    c1, c2, c3, c4, c5 = momentum_coeffs(r)
    cs = np.cos(np.asarray(th2, float))
    return (H0 / c1 - (c4 + c5 * cs) * dth2) / (c2 + c3 * cs)


def path_term(r: Robot, th2a, th2b):
    """Closed form of int_{th2a}^{th2b} (c4 + c5 cos x) / (c2 + c3 cos x) dx, the part of the free-flight rotation
    (20) that depends only on the shoulder's path (valid for |x| < pi, c2 > |c3|, which every real robot satisfies)."""
    _, c2, c3, c4, c5 = momentum_coeffs(r)
    th2a, th2b = np.asarray(th2a, float), np.asarray(th2b, float)
    if c3 == 0.0:
        return (c4 * (th2b - th2a) + c5 * (np.sin(th2b) - np.sin(th2a))) / c2
    w = math.sqrt(c2 * c2 - c3 * c3)
    t = math.sqrt((c2 - c3) / (c2 + c3))

    def G(x):  # antiderivative of 1 / (c2 + c3 cos x) on (-pi, pi)
        return 2.0 / w * np.arctan(t * np.tan(x / 2.0))

    ratio = c5 / c3
    return ratio * (th2b - th2a) + (c4 - ratio * c2) * (G(th2b) - G(th2a))


# ---------------------------------------------------------------- energy

def energy(r: Robot, th1, th2, dth1, dth2):
    """Mechanical energy of the pinned chain (kinetic + potential, zero potential at bar height), J."""
    th1, th2 = np.asarray(th1, float), np.asarray(th2, float)
    w1 = r.I1 + r.m1 * r.lc1 ** 2 + r.m2 * r.l1 ** 2
    w2 = r.I2 + r.m2 * r.lc2 ** 2
    w3 = r.m2 * r.l1 * r.lc2
    cs = np.cos(th2)
    d11 = w1 + w2 + 2 * w3 * cs
    d12 = w2 + w3 * cs
    kin = 0.5 * (d11 * dth1 * dth1 + 2 * d12 * dth1 * dth2 + w2 * dth2 * dth2)
    pot = -r.g * (r.P * np.cos(th1) + r.Q * np.cos(th1 + th2))
    return kin + pot


def energy_rest(r: Robot):
    """Energy hanging at rest (th1 = th2 = 0): the zero of the pumping energy e_pump."""
    return -r.g * (r.P + r.Q)


def energy_direct(r: Robot, th1, th2, dth1, dth2, base_vel=(0.0, 0.0)):
    """The same energy summed link by link (free chain, optional gripper-1 velocity). For tests."""
    th1, th2, dth1, dth2 = np.broadcast_arrays(*(np.asarray(a, float) for a in (th1, th2, dth1, dth2)))
    u1p = np.stack([np.cos(th1), np.sin(th1)], -1)
    u12p = np.stack([np.cos(th1 + th2), np.sin(th1 + th2)], -1)
    p = points(r, th1, th2)
    vb = np.asarray(base_vel, float)
    v1 = vb + r.lc1 * u1p * dth1[..., None]
    v2 = vb + r.l1 * u1p * dth1[..., None] + r.lc2 * u12p * (dth1 + dth2)[..., None]
    kin = 0.5 * (r.m1 * (v1 ** 2).sum(-1) + r.m2 * (v2 ** 2).sum(-1) + r.I1 * dth1 ** 2 + r.I2 * (dth1 + dth2) ** 2)
    return kin + r.g * (r.m1 * p["c1"][..., 1] + r.m2 * p["c2"][..., 1])


# ---------------------------------------------------------------- golden values for the C model tests

GOLDEN_UNEQUAL = dict(m1=1.3, l1=0.9, lc1=0.35, I1=0.07, m2=0.8, l2=1.1, lc2=0.6, I2=0.11)
GOLDEN_STATES = [(0.0, 0.0, 0.0, 0.0), (0.3, 0.15, 1.0, 0.5), (-0.7, -0.35, -2.0, -1.0), (1.2, 0.6, 4.5, -3.0),
                 (0.9, -1.4, 7.0, 12.0), (2.5, 2.0, -3.5, 9.0), (-2.9, 2.6, 0.25, -20.0), (3.1, -2.7, 15.0, 0.0),
                 (0.05, 1.0e-3, -0.5, 25.0), (1.57, -0.8, 10.0, -17.5)]


def golden_doc(table1: Robot):
    """The model's values on GOLDEN_STATES for the TABLE I robot and GOLDEN_UNEQUAL (same g and limits)."""
    from dataclasses import asdict, replace
    robots = {"table1": table1, "unequal": replace(table1, **GOLDEN_UNEQUAL)}
    out = {"_doc": "Golden values of ricochet.plan.model for the C model tests (firmware/src/model.c). For each robot "
                   "(its parameters under 'robot') and each state [theta1, theta2, dtheta1, dtheta2] (rad, rad/s; "
                   "theta1 absolute from the downward vertical, theta2 relative, gripper 1 pinned at the origin): "
                   "com = [x, y] of the CoM from gripper 1 (m), l_c = |com| (m), theta_c = CoM angle from the "
                   "downward vertical (rad), H = angular momentum about the CoM (kg m^2/s), v_com = CoM velocity "
                   "of the pinned chain (m/s), energy = kinetic + potential with zero at bar height (J), "
                   "c = [c1..c5] of H. Written by `python -m ricochet.plan.model --golden tests/golden/model_v1.json`.",
           "version": 1, "robots": {}}
    th = np.array(GOLDEN_STATES)
    for name, r in robots.items():
        c = com(r, th[:, 0], th[:, 1])
        rows = []
        for i, (a, bb, da, db) in enumerate(GOLDEN_STATES):
            rows.append({"state": [a, bb, da, db], "com": c[i].tolist(), "l_c": float(lc_of(r, bb)),
                         "theta_c": float(theta_c(r, a, bb)), "H": float(angular_momentum(r, bb, da, db)),
                         "v_com": com_velocity(r, a, bb, da, db).tolist(), "energy": float(energy(r, a, bb, da, db))})
        out["robots"][name] = {"robot": asdict(r), "c": list(momentum_coeffs(r)), "states": rows}
    return out


if __name__ == "__main__":
    import argparse
    import json
    from ricochet.params import load
    ap = argparse.ArgumentParser(description="model golden values")
    ap.add_argument("--golden", metavar="FILE", required=True)
    a = ap.parse_args()
    with open(a.golden, "w") as f:
        json.dump(golden_doc(load()), f, indent=1)
        f.write("\n")
    print(f"wrote {a.golden}")
