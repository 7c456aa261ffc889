"""Plots of a plan, after the paper's Fig. 7 (snapshots of the robot along the CoM parabola, both bars) and Fig. 8
(state variables against time). matplotlib with the Agg backend: files only, no display."""
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ricochet.plan import model, profiles  # noqa: E402


def trajectory(plan, robot, n=801):
    """The planned flight sampled on n times: t, CoM (x, y), theta1, theta2, dtheta2, gripper 1, shoulder, gripper 2.
    theta1 integrates eq. (6) (trapezoid on the fine grid) with the plan's H0 and profile."""
    t = np.linspace(0.0, plan.tf, n)
    th2, dth2, _ = profiles.evaluate(plan.profile, t / plan.tf, plan.tf, plan.theta20, plan.theta2f, plan.dtheta20)
    w1 = model.flight_dtheta1(robot, plan.H0, th2, dth2)
    th1 = plan.theta10 + np.concatenate([[0.0], np.cumsum(0.5 * (w1[1:] + w1[:-1]) * np.diff(t))])
    xc = plan.x0 + plan.v0 * math.cos(plan.beta0) * t
    yc = plan.y0 + plan.v0 * math.sin(plan.beta0) * t - 0.5 * robot.g * t ** 2
    com_rel = model.com(robot, th1, th2)
    g1 = np.stack([xc, yc], -1) - com_rel
    pts = model.points(robot, th1, th2, base=g1)
    return dict(t=t, xc=xc, yc=yc, th1=th1, th2=th2, dth2=dth2, g1=g1, shoulder=pts["shoulder"], g2=pts["g2"])


def fig7(plan, robot, path, snapshots=9):
    tr = trajectory(plan, robot)
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.plot(tr["xc"], tr["yc"], "k-", lw=1.5, label="CoM parabola")
    idx = np.linspace(0, tr["t"].size - 1, snapshots).round().astype(int)
    for q, i in enumerate(idx):
        alpha = 0.35 + 0.65 * q / max(1, snapshots - 1)
        g1, s, g2 = tr["g1"][i], tr["shoulder"][i], tr["g2"][i]
        ax.plot([g1[0], s[0]], [g1[1], s[1]], "-", color="tab:blue", lw=3, alpha=alpha)
        ax.plot([s[0], g2[0]], [s[1], g2[1]], "-", color="tab:orange", lw=3, alpha=alpha)
        ax.plot(tr["xc"][i], tr["yc"][i], "ko", ms=3)
    ax.plot([0, tr["xc"][0]], [0, tr["yc"][0]], "r--", lw=1, label="CoM vector at release")
    ax.plot([plan.d, tr["xc"][-1]], [plan.h, tr["yc"][-1]], "r:", lw=1.2, label="CoM vector at catch")
    ax.plot([0, plan.d], [0, plan.h], "ks", ms=9, label="bars A and B")
    ax.plot([], [], "-", color="tab:blue", lw=3, label="link 1")
    ax.plot([], [], "-", color="tab:orange", lw=3, label="link 2")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"NCP free flight ({plan.mode} mode, {plan.profile}): d = {plan.d:g} m, h = {plan.h:g} m, "
                 f"v0 = {plan.v0:.3f} m/s, tf = {plan.tf:.3f} s")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fig8(plan, robot, path):
    tr = trajectory(plan, robot)
    fig, axs = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    series = [("CoM x (m)", tr["xc"]), ("CoM y (m)", tr["yc"]), ("theta1 (rad)", tr["th1"]),
              ("theta2 (rad)", tr["th2"])]
    for ax, (name, y) in zip(axs.ravel(), series):
        ax.plot(tr["t"], y, "-")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axs[1, 0].axhline(plan.theta1f, color="r", ls=":", lw=1, label="theta1f")
    axs[1, 0].legend(fontsize=8)
    for ax in axs[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"State variables in flight ({plan.mode} mode, {plan.profile} profile)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_all(plan, out_dir, robot):
    os.makedirs(out_dir, exist_ok=True)
    return [fig7(plan, robot, os.path.join(out_dir, "fig7_snapshots.png")),
            fig8(plan, robot, os.path.join(out_dir, "fig8_states.png"))]
