"""Perturbation profiles: seeded draws of plant files (sil/plant_file.h) around the firmware's belief (robot.json).

One class per row of the DFKI double_pendulum robustness benchmark (model parameters per link, measurement noise,
torque noise, torque response, time delay) plus this robot's own (joint friction, gripper timing, CAN loss). Each
class has a magnitude: 1 is the `realistic` profile's range for that class (docs/robustness.md), 2 twice it.
Profile names: `nominal` (the belief itself), `realistic` (every class of the realistic profile at once), a class
name (that class alone), `classes` (run i draws class i mod 8 alone), each optionally `NAME@MAGNITUDE`.
`realistic-CLASS[-CLASS...]` is the realistic profile with those classes put back to the belief: every other class
draws exactly what it draws in `realistic`, so the two campaigns differ only by what was left out (an ablation).
"""
import math

import numpy as np

# class -> what one draw at magnitude s changes (docs/robustness.md lists the same ranges)
CLASSES = ("model", "noise", "torque_noise", "torque_response", "delay", "friction", "gripper", "can")
REALISTIC = ("model", "noise", "torque_response", "delay", "friction", "gripper", "can")   # no ripple row
PROFILES = ("nominal", "realistic", "classes") + CLASSES
ROBOT_KEYS = ("m1", "l1", "lc1", "I1", "m2", "l2", "lc2", "I2")


class ProfileError(ValueError):
    pass


def parse_profile(name):
    """'realistic', 'delay@2', ... -> (profile, magnitude); ProfileError naming the choices."""
    base, _, mag = str(name).partition("@")
    if base.startswith("realistic-"):
        for c in base.split("-")[1:]:
            if c not in REALISTIC:
                raise ProfileError(f"profile {name!r}: {c!r} is not a class of realistic: one of {', '.join(REALISTIC)}")
    elif base not in PROFILES:
        raise ProfileError(f"unknown profile {base!r}: one of {', '.join(PROFILES)} (optionally NAME@MAGNITUDE)")
    try:
        s = float(mag) if mag else 1.0
    except ValueError:
        raise ProfileError(f"profile {name!r}: magnitude {mag!r} is not a number") from None
    if not (math.isfinite(s) and 0 <= s <= 4):
        raise ProfileError(f"profile {name!r}: magnitude {s} outside 0..4")
    return base, s


def _u(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def draw_class(cls, s, rng, belief, out):
    """Adds one class's draw at magnitude s to the plant dict out; returns its severity (0..~1 at s = 1: the
    largest deviation over the realistic range, so runs can be binned by how far off they were)."""
    if cls == "model":
        f = {k: 1.0 for k in ROBOT_KEYS}
        f["m1"], f["m2"] = 1 + _u(rng, -.05, .05) * s, 1 + _u(rng, -.05, .05) * s
        # the total mass is weighed: rescale the pair so it lands within 0.5 % x s of the belief's total
        total = belief["m1"] + belief["m2"]
        want = total * (1 + _u(rng, -.005, .005) * s)
        k = want / (belief["m1"] * f["m1"] + belief["m2"] * f["m2"])
        f["m1"] *= k
        f["m2"] *= k
        for n, r in (("lc1", .03), ("lc2", .03), ("I1", .10), ("I2", .10), ("l1", .002), ("l2", .002)):
            f[n] = 1 + _u(rng, -r, r) * s
        for n in ROBOT_KEYS:
            out[n] = belief[n] * f[n]
        out["lc1"] = min(out["lc1"], out["l1"])
        out["lc2"] = min(out["lc2"], out["l2"])
        sev = max(abs(f["m1"] - 1) / .05, abs(f["m2"] - 1) / .05, abs(f["lc1"] - 1) / .03, abs(f["lc2"] - 1) / .03,
                  abs(f["I1"] - 1) / .10, abs(f["I2"] - 1) / .10)
        return sev
    if cls == "noise":
        bits = 14 - math.log2(s) if s > 0 else None
        if bits is not None:
            out["encoder_counts_per_rev"] = float(round(2 ** bits))
        out["imu_noise_rad"] = 0.002 * s
        out["imu_rate_noise_rad_s"] = 0.05 * s
        out["imu_bias_rad"] = _u(rng, -0.005, 0.005) * s
        # the IMU's accelerometer (an MPU-6000-class part at 1 kHz): 0.08 m/s^2 of noise, offsets up to 0.5 m/s^2
        # (50 mg) and gains up to 3 % off per axis, as its datasheet allows before calibration
        out["imu_acc_noise_m_s2"] = 0.08 * s
        out["imu_acc_bias_x_m_s2"] = _u(rng, -0.5, 0.5) * s
        out["imu_acc_bias_y_m_s2"] = _u(rng, -0.5, 0.5) * s
        out["imu_acc_scale_x"] = _u(rng, -0.03, 0.03) * s
        out["imu_acc_scale_y"] = _u(rng, -0.03, 0.03) * s
        return max(s, abs(out["imu_bias_rad"]) / 0.005)
    if cls == "torque_noise":
        out["torque_ripple"] = _u(rng, 0, 0.05) * s
        return out["torque_ripple"] / 0.05
    if cls == "torque_response":
        out["motor_lag_s"] = _u(rng, 0.001, 0.003) * s
        return out["motor_lag_s"] / 0.003
    if cls == "delay":
        out["latency_s"] = _u(rng, 0, 0.002) * s
        return out["latency_s"] / 0.002
    if cls == "friction":
        out["shoulder_viscous"] = _u(rng, 0, 0.05) * s
        out["shoulder_coulomb"] = _u(rng, 0, 0.3) * s
        out["bar_viscous"] = _u(rng, 0, 0.02) * s
        return max(out["shoulder_viscous"] / 0.05, out["shoulder_coulomb"] / 0.3, out["bar_viscous"] / 0.02)
    if cls == "gripper":
        nominal = belief.get("grip_close_s", 0.0)
        out["grip_close_s"] = max(0.0, nominal + _u(rng, -0.003, 0.003) * s)
        return abs(out["grip_close_s"] - nominal) / 0.003
    if cls == "can":
        out["can_loss"] = _u(rng, 0, 0.01) * s
        return out["can_loss"] / 0.01
    raise ProfileError(f"unknown class {cls!r}")


def draw(profile, run_index, seed, belief):
    """The plant of run `run_index` of a campaign: (plant dict, class label, {class: severity}). Seeded by
    (seed, run_index) alone, so a run's plant does not depend on which worker draws it or in which order."""
    base, s = parse_profile(profile)
    rng = np.random.default_rng([int(seed), int(run_index), 1])
    plant = {k: v for k, v in belief.items() if not k.startswith("_")}
    if base == "nominal":
        return plant, "nominal", {}
    if base == "realistic" or base.startswith("realistic-"):
        classes, label = REALISTIC, base
    elif base == "classes":
        classes = (CLASSES[run_index % len(CLASSES)],)
        label = classes[0]
    else:
        classes, label = (base,), base
    sev = {c: draw_class(c, s, rng, belief, plant) for c in classes}
    for c in base.split("-")[1:]:           # an ablation: the class drew (so the others match), then goes back
        sev.pop(c)
        for k in _CLASS_KEYS[c]:
            if k in belief:
                plant[k] = belief[k]
            else:
                plant.pop(k, None)
    return plant, label, sev


# the plant keys each class sets (an ablation puts them back to the belief's)
_CLASS_KEYS = {"model": ROBOT_KEYS,
               "noise": ("encoder_counts_per_rev", "imu_noise_rad", "imu_rate_noise_rad_s", "imu_bias_rad",
                         "imu_acc_noise_m_s2", "imu_acc_bias_x_m_s2", "imu_acc_bias_y_m_s2", "imu_acc_scale_x",
                         "imu_acc_scale_y"),
               "torque_noise": ("torque_ripple",), "torque_response": ("motor_lag_s",), "delay": ("latency_s",),
               "friction": ("shoulder_viscous", "shoulder_coulomb", "bar_viscous"),
               "gripper": ("grip_close_s",), "can": ("can_loss",)}
