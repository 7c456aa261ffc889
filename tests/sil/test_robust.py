"""Issue 11: a SIL plant that can differ from the firmware's belief, perturbation profiles and the campaign.
Through the real path: the SIL binary with --plant, `ricochet robust` and its report."""
import json
import subprocess
from pathlib import Path

import pytest

from ricochet.params import PARAMS_FILE
from ricochet.sim import campaign, perturb

REPO = Path(__file__).resolve().parents[2]
BELIEF = json.loads(Path(PARAMS_FILE).read_text())


def _sil(sil_bin, *args):
    return subprocess.run([str(sil_bin), *map(str, args)], capture_output=True, text=True, timeout=300)


def test_a_plant_file_that_repeats_robot_json_flies_bit_for_bit(sil_bin, planned, tmp_path):
    plan = planned(4.0, 0.0)
    same = tmp_path / "same.json"
    same.write_text(json.dumps(BELIEF))
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    ra = _sil(sil_bin, "--plan", plan, "--log", a, "--duration", 30, "--quiet")
    rb = _sil(sil_bin, "--plan", plan, "--log", b, "--duration", 30, "--quiet", "--plant", same)
    assert ra.returncode == rb.returncode == 0, ra.stderr + rb.stderr
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("change,why", [
    ({"bogus": 1}, "unknown key 'bogus'"),
    ({"m1": -1.0}, "m1 = -1 must be >"),
    ({"latency_s": 1.0}, "latency_s = 1 must be"),
    ({"imu_noise_rad": "big"}, "imu_noise_rad must be a number"),
    ({"encoder_counts_per_rev": 1000.5}, "whole number"),
    ({"lc2": 1.5}, "must lie on the link"),
    ({"version": 2}, "version must be 1"),
])
def test_a_bad_plant_file_is_refused_with_its_reason(sil_bin, tmp_path, change, why):
    p = tmp_path / "plant.json"
    p.write_text(json.dumps(dict(BELIEF, **change)))
    r = _sil(sil_bin, "--plant", p, "--duration", 1)
    assert r.returncode == 2
    assert why in r.stderr, r.stderr


def test_a_plant_file_that_is_not_json_is_refused(sil_bin, tmp_path):
    p = tmp_path / "plant.json"
    p.write_text("{ m1: 1 ")
    r = _sil(sil_bin, "--plant", p, "--duration", 1)
    assert r.returncode == 2 and "plant file rejected" in r.stderr


def test_the_summary_carries_the_simulated_robot(sil_bin, planned, tmp_path):
    p = tmp_path / "plant.json"
    p.write_text(json.dumps({"m1": 1.04, "lc2": 0.48, "latency_s": 0.0015, "can_loss": 0.01}))
    s = tmp_path / "s.json"
    r = _sil(sil_bin, "--plan", planned(3.0, 0.0), "--plant", p, "--summary", s, "--duration", 2, "--quiet")
    assert r.returncode in (0, 1), r.stderr
    plant = json.loads(s.read_text())["plant"]
    assert plant["m1"] == 1.04 and plant["lc2"] == pytest.approx(0.48) and plant["latency_s"] == 0.0015
    assert plant["m2"] == BELIEF["m2"] and plant["grip_close_s"] == BELIEF["grip_close_s"]


def test_profiles_draw_within_their_stated_ranges():
    for i in range(200):
        plant, label, sev = perturb.draw("realistic", i, 7, BELIEF)
        assert label == "realistic"
        for k, r in (("lc1", .03), ("lc2", .03), ("I1", .10), ("I2", .10), ("l1", .002), ("l2", .002)):
            assert abs(plant[k] / BELIEF[k] - 1) <= r + 1e-12, k
        total = plant["m1"] + plant["m2"]
        assert abs(total / (BELIEF["m1"] + BELIEF["m2"]) - 1) <= 0.005 + 1e-12
        assert abs(plant["m1"] / BELIEF["m1"] - 1) <= 0.056 and abs(plant["m2"] / BELIEF["m2"] - 1) <= 0.056
        assert 0 <= plant["shoulder_viscous"] <= 0.05 and 0 <= plant["shoulder_coulomb"] <= 0.3
        assert 0 <= plant["bar_viscous"] <= 0.02 and 0.001 <= plant["motor_lag_s"] <= 0.003
        assert 0 <= plant["latency_s"] <= 0.002 and plant["encoder_counts_per_rev"] == 16384
        assert plant["imu_noise_rad"] == 0.002 and plant["imu_rate_noise_rad_s"] == 0.05
        assert abs(plant["imu_bias_rad"]) <= 0.005 and 0 <= plant["can_loss"] <= 0.01
        assert plant["imu_acc_noise_m_s2"] == 0.08
        assert abs(plant["imu_acc_bias_x_m_s2"]) <= 0.5 and abs(plant["imu_acc_bias_y_m_s2"]) <= 0.5
        assert abs(plant["imu_acc_scale_x"]) <= 0.03 and abs(plant["imu_acc_scale_y"]) <= 0.03
        assert abs(plant["grip_close_s"] - BELIEF["grip_close_s"]) <= 0.003 + 1e-12
        assert "torque_ripple" not in plant and max(sev.values()) <= 1.0 + 1e-9
    # the same (seed, run) gives the same plant; a magnitude scales the range
    assert perturb.draw("delay@2", 3, 5, BELIEF) == perturb.draw("delay@2", 3, 5, BELIEF)
    assert max(perturb.draw("delay@2", i, 5, BELIEF)[0]["latency_s"] for i in range(50)) > 0.002
    assert [perturb.draw("classes", i, 1, BELIEF)[1] for i in range(8)] == list(perturb.CLASSES)
    # an ablation: the class left out goes back to the belief, every other class draws what it draws in realistic
    for i in range(20):
        full, _, sev = perturb.draw("realistic", i, 7, BELIEF)
        abl, label, sev_abl = perturb.draw("realistic-noise-model", i, 7, BELIEF)
        assert label == "realistic-noise-model" and set(sev_abl) == set(sev) - {"noise", "model"}
        assert "imu_noise_rad" not in abl and "imu_acc_noise_m_s2" not in abl
        assert all(abl[k] == BELIEF[k] for k in perturb.ROBOT_KEYS)
        assert all(abl[k] == full[k] for k in ("latency_s", "motor_lag_s", "shoulder_viscous", "grip_close_s"))
    with pytest.raises(perturb.ProfileError, match="not a class of realistic"):
        perturb.parse_profile("realistic-torque_noise")
    with pytest.raises(perturb.ProfileError, match="unknown profile"):
        perturb.parse_profile("gentle")
    with pytest.raises(perturb.ProfileError, match="magnitude"):
        perturb.parse_profile("delay@x")


def _robust(tmp_path, name, *args):
    r = subprocess.run([str(REPO / ".venv" / "bin" / "ricochet"), "robust", "--report", str(tmp_path / name),
                        "--json", *map(str, args)], capture_output=True, text=True, timeout=900)
    return r


def test_the_campaign_gives_the_same_result_for_any_number_of_workers(tmp_path):
    common = ("--profile", "classes@2", "--runs", 8, "--seed", 11, "--d-range", 3, 4, "--h-range", 0, 0.2)
    one = _robust(tmp_path, "one", *common, "--workers", 1)
    two = _robust(tmp_path, "two", *common, "--workers", 2)
    assert one.returncode == 0 and two.returncode == 0, one.stderr + two.stderr
    a, b = json.loads(one.stdout), json.loads(two.stdout)
    for k in ("runs", "caught", "success_rate", "by_class", "never_released"):
        assert a[k] == b[k], k
    assert a["runs"] == 8 and set(a["by_class"]) <= set(perturb.CLASSES)
    da = json.loads((tmp_path / "one" / "summary.json").read_text())["runs_detail"]
    db = json.loads((tmp_path / "two" / "summary.json").read_text())["runs_detail"]
    assert [(r["d"], r["h"], r["caught"], r["miss_mm"]) for r in da] == \
        [(r["d"], r["h"], r["caught"], r["miss_mm"]) for r in db]
    for f in ("summary.md", "success_vs_magnitude.png", "miss_histogram.png"):
        assert (tmp_path / "one" / f).stat().st_size > 0


def test_the_campaign_on_a_dask_cluster_matches_the_local_one(tmp_path):
    from dask.distributed import Client, LocalCluster
    common = dict(profile="delay@1.5", n_runs=4, seed=3, d_range=(3.0, 3.5), h_range=(0.0, 0.0), step=0.1,
                  progress_stream=None)
    local = campaign.run_campaign(workers=1, **common)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            Client(lc) as client:
        remote = campaign.run_campaign(dask=client, **common)
    strip = lambda rows: [(r["index"], r["d"], r["h"], r["caught"], r["miss_mm"]) for r in rows]  # noqa: E731
    assert strip(local["runs_detail"]) == strip(remote["runs_detail"])
    assert local["caught"] == remote["caught"]


def test_the_nominal_robot_is_caught_and_a_failure_re_flies_from_its_command(tmp_path):
    nominal = _robust(tmp_path, "nominal", "--profile", "nominal", "--runs", 3, "--seed", 2, "--d-range", 2.5, 5,
                      "--h-range", -0.5, 0.5, "--workers", 2)
    assert nominal.returncode == 0, nominal.stderr
    res = json.loads(nominal.stdout)
    assert res["caught"] == res["runs"] == 3
    # a robot 20 % off in its masses, CoM and inertias (the model class at four times its range; at twice it, 10 %,
    # the firmware now catches all six since the take-off's start follows the identified robot): leaps miss; each
    # miss is listed with the command that re-flies it
    bad = _robust(tmp_path, "bad", "--profile", "model@4", "--runs", 6, "--seed", 5, "--d-range", 5, 8,
                  "--h-range", 0, 0, "--workers", 2)
    assert bad.returncode == 0, bad.stderr
    rows = json.loads((tmp_path / "bad" / "summary.json").read_text())["runs_detail"]
    fails = [r for r in rows if not r["caught"]]
    assert fails, "a robot 20 % off its model should make some leaps miss"
    md = (tmp_path / "bad" / "summary.md").read_text()
    f = fails[0]
    cmd = campaign.refly_command(f, tmp_path / "bad" / "plants" / f"run-{f['index']:05d}.json")
    assert cmd in md
    r = subprocess.run(cmd.replace(".venv/bin/ricochet", str(REPO / ".venv" / "bin" / "ricochet")) + " --json",
                       shell=True, capture_output=True, text=True, timeout=300, cwd=REPO)
    leap = json.loads(r.stdout.strip().splitlines()[-1])["leaps"][0]
    assert not (leap["caught"] and leap["stable"]) and leap["miss_mm"] == f["miss_mm"]


def test_bad_campaign_arguments_are_refused(tmp_path):
    for args, why in ((("--profile", "gentle"), "unknown profile"), (("--runs", 0), "--runs"),
                      (("--d-range", 5, 3), "--d-range")):
        r = _robust(tmp_path, "x", *args)
        assert r.returncode == 2 and why in r.stderr, r.stderr


def test_a_seeded_realistic_campaign_holds_its_level(tmp_path):
    """Issue 12's make-test campaign: 60 leaps of the realistic profile (every class at once, d 2.5..8 m, h
    -0.5..0.5 m) must catch at least 57 (the firmware catches 60, 60, 60, 60, 59, 59 over seeds 1-6), and every
    miss must end in a defined fault."""
    r = _robust(tmp_path, "realistic", "--profile", "realistic", "--runs", 60, "--seed", 1, "--workers", 2)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["runs"] == 60 and res["never_released"] == 0 and res["not_planned"] == 0
    assert res["misses_ending_in_fault"] == res["runs"] - res["caught"]
    assert res["caught"] >= 57, res["caught"]
