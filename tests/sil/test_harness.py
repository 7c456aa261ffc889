"""The harness itself through the binary: determinism, rejection of bad plans and courses before anything moves,
hanging at rest, the log's shape, and a miss reported as a miss."""
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ricochet.sim import sil

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).resolve().parents[2]


def sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_same_inputs_and_seed_give_a_bit_identical_log(sil_bin, planned, tmp_path):
    plan = planned(2.5, -0.5)
    runs = []
    for i, seed in enumerate((7, 7, 8)):
        log = tmp_path / f"run{i}.csv"
        r = sil.run(plans=[plan], log=log, noise="0.001:0.01", latency=0.002, seed=seed, duration=20)
        assert r.summary is not None, r.stderr
        runs.append(sha(log))
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]   # the seed does reach the noise: the comparison can fail


def test_corrupt_plan_is_rejected_with_the_robot_still_hanging(sil_bin, planned, tmp_path):
    blob = bytearray(Path(planned(2.5, -0.5)).read_bytes())
    blob[40] ^= 0x01   # one bit of theta10: the CRC no longer matches
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(blob))
    r = sil.run(plans=[bad])
    assert r.returncode == 3
    assert "CRC" in r.summary["rejected"] and "CRC" in r.stderr
    assert r.summary["phase_at_end"] == "HANG" and r.summary["holding_bar"] == 0
    assert r.summary["leaps_attempted"] == 0


def test_plan_for_another_gap_is_rejected_before_take_off(sil_bin, planned, tmp_path):
    course = sil.Course("mismatch", [(0, 0), (3.0, 0.0)])
    r = sil.run(plans=[planned(2.5, -0.5)], course=course)
    assert r.returncode == 3
    assert "gap 0 of the course is d = 3.000" in r.summary["rejected"]
    assert r.summary["leaps_attempted"] == 0 and r.summary["holding_bar"] == 0


@pytest.mark.parametrize("name,why", [("gap_too_long", "d = 12.000 m outside"),
                                      ("bars_backwards", "d = -3.000 m outside")])
def test_infeasible_course_file_rejected(sil_bin, name, why):
    r = sil.run(course=DATA / f"{name}.json")
    assert r.returncode == 2 and r.summary is None
    assert why in r.stderr
    with pytest.raises(sil.CourseError, match=why.split(" outside")[0]):
        sil.load_course(DATA / f"{name}.json")


def test_infeasible_leap_rejected_before_take_off(sil_bin):
    # bar B within the robot's reach: the planner refuses, nothing flies
    for d, h in ((1.5, 0.2), (12.0, 0.0)):
        p = subprocess.run([sys.executable, "-m", "ricochet", "fly", "--d", str(d), "--h", str(h)],
                           capture_output=True, text=True, cwd=REPO, env={"PYTHONPATH": str(REPO / "tools")})
        assert p.returncode == 2, p.stdout + p.stderr
        assert "rejected before take-off" in p.stderr


def test_hanging_at_rest_without_a_plan_stays_at_rest(sil_bin, tmp_path):
    log = tmp_path / "hang.csv"
    r = sil.run(log=log, duration=5)
    assert r.returncode == 0
    s = r.summary
    assert s["phase_at_end"] == "HANG" and s["holding_bar"] == 0 and s["leaps_attempted"] == 0
    cols = sil.read_log(log)
    assert len(cols["t"]) == 5000   # one row per 1 kHz tick
    assert abs(cols["t"][-1] - 5.0) < 1e-9
    assert max(abs(v) for v in cols["energy"]) < 1e-6
    assert max(abs(v) for v in cols["theta1"]) < 1e-6
    assert set(cols["on_bar_a"]) == {1.0}


def test_shipped_courses_are_valid_and_the_default_spans_the_range():
    for f in sorted(sil.COURSES.glob("*.json")):
        sil.load_course(f)
    gaps = sil.load_course(sil.COURSES / "default.json").gaps()
    assert len(gaps) >= 6
    ds = [d for d, _ in gaps]
    hs = [h for _, h in gaps]
    assert min(ds) == pytest.approx(2.5) and max(ds) == pytest.approx(8.0)
    assert min(hs) == pytest.approx(-0.5) and max(hs) == pytest.approx(0.5)


def test_a_miss_is_reported_as_a_miss(sil_bin, planned):
    # a 1 um capture tolerance: the tip passes the bar (the in-flight correction brings it within ~0.05 mm) but
    # not that close, so the leap must not count
    r = sil.run(plans=[planned(2.5, -0.5)], catch_tol=1e-6, duration=60)
    s = r.summary
    assert s["leaps_attempted"] == 1
    leap = s["leaps"][0]
    if leap["t_release"] is None:
        pytest.fail(f"never took off: {leap['outcome']}")
    assert leap["caught"] is False and s["leaps_caught"] == 0
    assert leap["miss_mm"] > 1e-3 and leap["outcome"].startswith("missed")
    assert r.returncode == 1
    assert s["holding_bar"] != 1
