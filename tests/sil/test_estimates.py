"""Issue 12, the firmware finds out the robot it has: each gripper's closing time, measured by closing the free
gripper once while pumping, the IMU's angle offset, calibrated hanging still before the first leap, and the
sample age the port reports, predicted away. Through the real path: the SIL binary with plant files."""
import json
import subprocess
from dataclasses import replace

import pytest

from ricochet.params import PARAMS_FILE, from_identified, load

BELIEF = json.loads(open(PARAMS_FILE).read())


def fly(sil_bin, plan, tmp_path, seed=4, **plant):
    p = tmp_path / "plant.json"
    p.write_text(json.dumps(dict(BELIEF, **plant)))
    s = tmp_path / "s.json"
    subprocess.run([str(sil_bin), "--plan", str(plan), "--plant", str(p), "--summary", str(s), "--duration", "45",
                    "--seed", str(seed), "--quiet"], capture_output=True, text=True, timeout=300)
    return json.loads(s.read_text())


@pytest.mark.parametrize("close_s", [0.012, 0.0172, 0.018])
def test_the_free_grippers_closing_time_is_measured_and_used(sil_bin, planned, tmp_path, close_s):
    s = fly(sil_bin, planned(6.0, 0.0), tmp_path, grip_close_s=close_s)
    est = s["firmware_estimates"]["jaw_time_b_s"]
    # the closed feedback comes at the first tick after the jaws close: within one period above the truth
    assert close_s - 1e-6 <= est <= close_s + s["period_s"] + 1e-6, est
    leap = s["leaps"][0]
    assert leap["caught"] and leap["stable"], leap["outcome"]


@pytest.mark.parametrize("bias", [-0.005, 0.004])
def test_the_imu_offset_is_calibrated_hanging_still(sil_bin, planned, tmp_path, bias):
    s = fly(sil_bin, planned(6.0, 0.0), tmp_path, imu_bias_rad=bias)
    e = s["firmware_estimates"]
    assert e["imu_calibrated"] and abs(e["imu_bias_rad"] - bias) < 2e-4, e   # the swing law moves it a hair
    assert s["leaps"][0]["caught"] and s["leaps"][0]["stable"], s["leaps"][0]["outcome"]
    # under 2 mrad of noise per sample the 0.3 s of hanging still average it to well under a milliradian
    s = fly(sil_bin, planned(6.0, 0.0), tmp_path, imu_bias_rad=bias, imu_noise_rad=0.002)
    e = s["firmware_estimates"]
    assert e["imu_calibrated"] and abs(e["imu_bias_rad"] - bias) < 5e-4, e


# the noise class's sensors (perturb.py "noise" at magnitude 1): a 14-bit shoulder encoder, the IMU's 2 mrad and
# 0.05 rad/s, the accelerometer's 0.08 m/s^2; per case the IMU's offset, the accelerometer's offsets and gains,
# the SIL's seed
NOISY_IMU = dict(encoder_counts_per_rev=16384.0, imu_noise_rad=0.002, imu_rate_noise_rad_s=0.05,
                 imu_acc_noise_m_s2=0.08)
NOISY_CASES = [   # runs 530, 629, 308, 155 of `ricochet robust --profile noise --runs 1000 --seed 1`
    (0.003709, 0.324713, 0.180153, 0.027206, 0.010326, 1613356883),
    (0.004087, -0.282463, 0.224495, -0.02091, -0.007878, 314012990),
    (0.003773, -0.106774, -0.146188, -0.026421, 0.007394, 49031078),
    (-0.003302, -0.302728, 0.298254, 0.012662, -0.005782, 1449034160),
    (0.004, 0.3, -0.2, 0.02, -0.01, 4), (-0.004, -0.3, 0.2, -0.02, 0.01, 5)]


@pytest.mark.parametrize("bias, ax, ay, sx, sy, seed", NOISY_CASES)
def test_the_imu_offset_is_calibrated_under_the_rates_noise(sil_bin, planned, tmp_path, bias, ax, ay, sx, sy, seed):
    """Stillness is the rates' RMS over 0.1 s below 0.05 rad/s (phase.c calibrate_imu). With each tick's rate
    tested instead, the rates' noise (the gyro's, the quantised encoder's) restarted the still stretch: the first four cases (that
    campaign's runs, its 17 misses among 1000 leaps) never found 0.3 s still, gave up after 3.3 s and flew with
    the offset uncalibrated (3-4 mrad), here too (bias 0, a 6 m leap pumping 11.9 s on the first)."""
    s = fly(sil_bin, planned(6.0, 0.0), tmp_path, imu_bias_rad=bias, imu_acc_bias_x_m_s2=ax, imu_acc_bias_y_m_s2=ay,
            imu_acc_scale_x=sx, imu_acc_scale_y=sy, seed=seed, **NOISY_IMU)
    e = s["firmware_estimates"]
    assert e["imu_calibrated"] and abs(e["imu_bias_rad"] - bias) < 5e-4, e
    assert s["leaps"][0]["pump_time_s"] < 9.0, s["leaps"][0]   # (no 3 s wait for a stretch that never came)


@pytest.mark.parametrize("age", [0.001, 0.0015, 0.002])
def test_a_late_sample_is_predicted_to_the_tick(sil_bin, planned, tmp_path, age):
    for d, h in ((6.0, 0.0), (8.0, -0.5)):
        s = fly(sil_bin, planned(d, h), tmp_path, latency_s=age)
        leap = s["leaps"][0]
        assert leap["caught"] and leap["stable"], (d, h, age, leap["outcome"], leap["miss_mm"])


def test_the_summary_reports_what_the_identification_found_not_the_belief(sil_bin, planned, tmp_path):
    """Issue 12: a robot whose link a is heavier towards the shoulder than robot.json says (lc1 0.55 m, I1 0.1 kg
    m^2). The summary's "identified" is the identification's own estimate, which sees the heavier link; the
    belief is more than 1 % off, so the firmware flies that estimate (id_apply, on by default): "flown"."""
    s = fly(sil_bin, planned(6.0, 0.0), tmp_path, lc1=0.55, I1=0.1)
    ident, flown = s["firmware_estimates"]["identified"], s["firmware_estimates"]["flown"]
    assert ident["holding"] == "a" and ident["rows"] >= 20 and ident["trusted"], ident
    assert ident["applied"]
    # A = I1 + m1 lc1^2 + m2 l1^2 + C, P = m1 lc1 + m2 l1 of robot.json and of the plant
    c = BELIEF["I2"] + BELIEF["m2"] * BELIEF["lc2"] ** 2
    belief = {"A": BELIEF["I1"] + BELIEF["m1"] * BELIEF["lc1"] ** 2 + BELIEF["m2"] * BELIEF["l1"] ** 2 + c,
              "P": BELIEF["m1"] * BELIEF["lc1"] + BELIEF["m2"] * BELIEF["l1"], "C": c,
              "Q": BELIEF["m2"] * BELIEF["lc2"]}
    plant = {"A": 0.1 + 0.55 ** 2 + 1.0 + c, "P": 0.55 + 1.0, "C": c, "Q": belief["Q"]}
    # the model flown is the estimate's robot; at the end it hangs from bar B, so "flown" is in gripper b's frame,
    # where link 2 is link a (lc2 measured from the shoulder)
    # after the flight the total mass is the one its accelerometer found (the plant's 2 kg, within 0.1 %), so the
    # robot flown is the estimate's A, C, P, Q with that mass (the host's from_identified on a belief that weighs it)
    mass = s["firmware_estimates"]["mass_kg"]
    assert abs(mass / (BELIEF["m1"] + BELIEF["m2"]) - 1) < 0.001, mass
    b0 = load()
    m2 = b0.m2 * mass / b0.M
    r = vars(from_identified(replace(b0, m1=mass - m2, m2=m2), ident["A"], ident["C"], ident["P"], ident["Q"]))
    assert flown["holding"] == "b"
    for fk, v in (("m2", r["m1"]), ("m1", r["m2"]), ("I2", r["I1"]), ("I1", r["I2"]),
                  ("lc2", BELIEF["l1"] - r["lc1"]), ("lc1", BELIEF["l2"] - r["lc2"])):
        assert abs(flown[fk] - v) < 1e-4, (fk, flown[fk], v)
    r = ident["robot"]
    assert s["leaps"][0]["caught"] and s["leaps"][0]["stable"], s["leaps"][0]["outcome"]
    # the estimate moved off the belief towards the plant (A +4.1 %, P +3.3 %) and lands within 0.5 % of it
    for k in ("A", "P"):
        assert ident[k] > belief[k] * 1.02, (k, ident[k], belief[k])
        assert abs(ident[k] / plant[k] - 1) < 0.005, (k, ident[k], plant[k])
    for k in ("C", "Q"):   # link b is as robot.json says
        assert abs(ident[k] / plant[k] - 1) < 0.01, (k, ident[k], plant[k])
    # lc1 = (P - m2 l1) / m1: P within 0.5 % is lc1 within 0.0078 m (the pump from rest climbs in 3.5 s now: P
    # +0.33 %, lc1 +5.2 mm; the 17 s pump before it left P +0.1 %)
    # the host's ricochet.params.from_identified builds the same robot from the same A, C, P, Q and the mass the
    # firmware weighs it with (the traverse plans for it)
    host = from_identified(replace(b0, m1=mass - m2, m2=m2), ident["A"], ident["C"], ident["P"], ident["Q"])
    for k in ("m1", "m2", "lc1", "lc2", "I1", "I2"):
        assert abs(getattr(host, k) - r[k]) < 2e-5 * max(1.0, abs(r[k])), (k, getattr(host, k), r[k])
    assert abs(ident["robot"]["lc1"] - 0.55) < 0.008 and abs(ident["robot"]["I1"] - 0.1) < 0.005, ident["robot"]


def test_before_any_solve_the_estimate_is_empty(sil_bin, tmp_path):
    """No plan, no pumping: nothing was identified, and the summary says so (null), not the belief."""
    s = tmp_path / "s.json"
    subprocess.run([str(sil_bin), "--summary", str(s), "--duration", "1", "--quiet"], capture_output=True,
                   text=True, timeout=60)
    ident = json.loads(s.read_text())["firmware_estimates"]["identified"]
    assert ident["rows"] == 0 and not ident["trusted"] and not ident["applied"]
    assert all(ident[k] is None for k in ("A", "C", "P", "Q", "bar_viscous")) and ident["robot"] is None
