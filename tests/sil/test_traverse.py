"""`ricochet traverse` end to end (docs/demo.md): the planner, the SIL on its embedded socketcand bus, the plan
downloads and arms over CAN, the report folder. Each run uses its own free port, so these run beside other tests."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from ricochet.sim import sil  # noqa: E402

# three leaps that catch in the SIL today (level, up, down); the default course's longer leaps are the demo's
CATCHING = [(0.0, 0.0), (2.5, 0.0), (5.5, 0.5), (9.5, 0.0)]


def traverse(tmp_path, bars, *extra):
    course = tmp_path / "course.json"
    sil.write_course(sil.Course("test", bars), course)
    rep = tmp_path / "report"
    p = subprocess.run([sys.executable, "-m", "ricochet", "traverse", "--course", str(course), "--report", str(rep),
                        *extra], capture_output=True, text=True, cwd=REPO, timeout=600,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": "/usr/bin:/bin"})
    summ = json.loads((rep / "summary.json").read_text()) if (rep / "summary.json").exists() else None
    return p, rep, summ


def test_three_leaps_caught_and_the_report(sil_bin, tmp_path):
    p, rep, s = traverse(tmp_path, CATCHING)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.strip().splitlines()[-1] == "3/3 leaps caught"
    assert f"report: {rep}" in p.stdout
    assert s["all_caught"] and s["leaps_caught"] == 3 and s["leaps_total"] == 3
    assert s["holding_bar"] == 3 and s["sil_stop_reason"] == "course done"
    for r in s["leaps"]:
        a, pl = r["achieved"], r["planned"]
        assert r["status"] == "caught"
        assert a["miss_mm"] <= 20.0 and a["catch_speed"] > 0 and a["flight_time_s"] > 0
        assert abs(a["flight_time_s"] - pl["flight_time_s"]) < 0.1
        # a take-off on the way (the swing a catch leaves, the arm moving) releases with the shoulder's rate up to
        # about 0.5 rad/s off; the in-flight correction takes it
        tol = (0.2, 0.2, 0.2, 1.0) if pl["strategy"] == "ricochet" else (0.2,) * 4
        assert all(abs(x - y) < t for x, y, t in zip(a["release"], pl["release"], tol)), (a["release"], pl)
        assert 0 < a["peak_torque"] <= 40.0 + 1e-6
        assert a["energy_at_release"] > a["energy_at_arm"]
    # continuous: each leap after the first was armed on the swing of the bar just caught (well above rest), at
    # the catch (no dwell by default: the first Status frame after it, well under 0.5 s of robot time at 20x)
    assert all(r["achieved"]["energy_at_arm"] > 1.0 for r in s["leaps"][1:])
    assert s["dwell_s"] == 0.0
    # (a take-off on the way the robot gives back is flown from a back extreme, armed on the bar a little later)
    swapped = [e[1] for e in s["events"] if "back extreme instead" in e[1]]
    for prev, r in zip(s["leaps"], s["leaps"][1:]):
        late = any(e.startswith(f"plan {r['leap']}:") for e in swapped)
        assert 0.0 <= r["achieved"]["t_arm"] - prev["achieved"]["t_catch"] < (3.0 if late else 0.5), \
            (prev["achieved"], r["achieved"], swapped)
    # the plans went over CAN: three downloads, three arms, in order
    ev = [e[1] for e in s["events"] if e[1].startswith("plan ") and e[1].split()[2] in ("downloaded", "armed")]
    if not swapped:
        assert [e.split()[1:3] for e in ev] == [["1", "downloaded"], ["1", "armed"], ["2", "downloaded"],
                                                 ["2", "armed"], ["3", "downloaded"], ["3", "armed"]]
    else:   # the swapped leap's plan is downloaded and armed once more
        assert [e.split()[1] for e in ev if e.split()[2] == "armed"][-1] == "3" and len(ev) > 6
    for f in ("summary.md", "sil_log.csv", "sil_summary.json", "can_log.asc", "course.png", "states.png",
              "energy_torque.png", "traverse.gif"):
        assert (rep / f).stat().st_size > 0, f
    for f in ("course.png", "states.png", "energy_torque.png"):
        with Image.open(rep / f) as im:
            assert im.format == "PNG" and im.size[0] > 300
            im.load()
    with Image.open(rep / "traverse.gif") as im:
        assert im.format == "GIF" and im.n_frames > 50
        im.seek(im.n_frames - 1)
        im.load()
    # the SIL's own summary agrees with the report, and the CAN log holds the downloads and the telemetry
    ss = json.loads((rep / "sil_summary.json").read_text())
    assert ss["leaps_caught"] == 3 and [lp["plan_id"] for lp in ss["leaps"]] == \
        [0x7A000001, 0x7A000002, 0x7A000003]
    import can
    ids = {m.arbitration_id for m in can.ASCReader(str(rep / "can_log.asc"))}
    assert {0x100, 0x600, 0x580, 0x120, 0x110, 0x140, 0x150, 0x160} <= ids   # commands, ISO-TP both ways, acks
    md = (rep / "summary.md").read_text()
    assert "3/3 leaps caught" in md and md.count("| caught |") == 3
    # the course figures, against the SIL's own summary: 9.5 m from the first release to the last catch
    m, sl = s["metrics"], ss["leaps"]
    assert m["complete"] and m["bars_reached"] == 3 and m["distance_m"] == 9.5
    assert m["t_first_release_s"] == pytest.approx(sl[0]["t_release"], abs=1e-3)
    assert m["traverse_s"] == pytest.approx(sl[2]["t_catch"] - sl[0]["t_release"], abs=2e-3)
    assert m["course_speed_m_s"] == pytest.approx(9.5 / m["traverse_s"], rel=1e-3)
    for i, r in enumerate(s["leaps"]):
        a = r["achieved"]
        prev_catch = sl[i - 1]["t_catch"] if i else 0.0
        assert a["on_bar_s"] == pytest.approx(sl[i]["t_release"] - prev_catch, abs=2e-3)
        if i:
            assert a["release_to_release_s"] == pytest.approx(sl[i]["t_release"] - sl[i - 1]["t_release"], abs=2e-3)
            assert a["on_bar_s"] < a["release_to_release_s"]   # the flight before it is in the second
        w = a["shoulder_work"]
        assert w["abs_J"] == pytest.approx(w["positive_J"] + w["negative_J"], abs=2e-3) and w["positive_J"] > 0
    w = m["shoulder_work"]
    assert w["abs_J"] == pytest.approx(sum(r["achieved"]["shoulder_work"]["abs_J"] for r in s["leaps"]), rel=1e-3)
    assert m["shoulder_work_J_per_m"]["abs_J"] == pytest.approx(w["abs_J"] / 9.5, abs=1e-3)
    # the work's sign and scale are the plant's: on bar 0 (no friction in robot.json, nothing lost before the
    # release) the shoulder's net work up to the release is the energy the swing gained, to 2 %
    from ricochet.report.traverse import read_log, shoulder_work
    log = read_log(rep / "sil_log.csv")
    k = int(np.searchsorted(log["t"], sl[0]["t_release"])) - 1
    w0 = shoulder_work(log, 0.0, log["t"][k])
    assert w0["net_J"] == pytest.approx(log["energy"][k] - log["energy"][0], rel=0.02), w0
    assert "Course speed **" in md and "| leap | armed at | released at | caught at |" in md


def test_a_short_course_on_a_robot_that_is_not_the_model(sil_bin, tmp_path):
    """Issue 12: the same course on a robot whose jaws, IMU and sensor timing differ from robot.json (the
    firmware measures its jaws and its IMU offset and predicts the late samples away); the report puts what it
    found beside what the SIL simulated."""
    belief = json.loads((REPO / "firmware" / "config" / "robot.json").read_text())
    plant = tmp_path / "plant.json"
    plant.write_text(json.dumps(dict(belief, grip_close_s=0.0175, imu_bias_rad=-0.004, latency_s=0.0015,
                                     can_loss=0.002)))
    p, rep, s = traverse(tmp_path, CATCHING, "--plant", str(plant), "--no-animation")
    assert p.returncode == 0, p.stdout + p.stderr
    assert s["all_caught"] and s["leaps_caught"] == 3
    found = {v["name"]: v for v in s["robot"]["values"]}
    assert found["jaw_time_b_s"]["plant"] == 0.0175
    assert 0.0175 <= found["jaw_time_b_s"]["identified"] <= 0.0185   # measured within a period above the truth
    # gripper a, free after the first catch: its jaws are timed while the robot pumps on bar 1; a take-off on the
    # way leaves no pump there (the catch then closes on robot.json's time: control.md, "What is not done")
    if s["leaps"][1]["achieved"]["on_the_way"]:
        assert found["jaw_time_a_s"]["identified"] is None
    else:
        assert 0.0175 <= found["jaw_time_a_s"]["identified"] <= 0.0185
    assert abs(found["imu_bias_rad"]["identified"] + 0.004) < 2e-4
    # "found" is the identification's own estimate (its last solve, on the pump of leap 3 from bar 2, gripper a),
    # "flown" the belief the firmware kept (id_apply is off); a trusted estimate is within 1 % of the plant
    ident = json.loads((rep / "sil_summary.json").read_text())["firmware_estimates"]["identified"]
    assert s["robot"]["frame"] == "gripper a" and s["robot"]["rows"] == ident["rows"] > 0
    assert s["robot"]["trusted"] == ident["trusted"] and not s["robot"]["applied"]
    # "flown" is the belief with the total mass the flights' accelerometer found (the plant's, within 0.1 %)
    for k in ("A", "C", "P", "Q"):
        assert found[k]["identified"] == ident[k], k
        assert found[k]["flown"] == pytest.approx(found[k]["belief"], rel=2e-3), k
        if ident["trusted"]:
            assert abs(found[k]["identified"] / found[k]["plant"] - 1) < 0.01, k
    md = (rep / "summary.md").read_text()
    assert "The robot the firmware found" in md and "| jaw_time_b_s | 0.0150 |" in md
    assert "| quantity | robot.json | found | flown | simulated |" in md


def test_the_host_plans_again_for_the_robot_the_firmware_identified(sil_bin, tmp_path):
    """Issue 12, "plan for the robot that exists": a robot whose link b has its CoM nearer the shoulder than
    robot.json says (lc2 0.45 m, I2 0.075). The firmware identifies it on bar 0 and flies that model; with
    --replan the host reads the identification (TelIdent, TelIdentFit) and, before arming the second leap, plans
    it for the identified robot hanging from gripper b (ricochet.params.from_identified, swapped): the robot takes
    that plan (no refusal) and flies it. Whether it then catches is not asserted: on this robot the belief's plan
    caught 4 of 4 and the re-made one 0 of 4 at 5b6390c+ (docs/demo.md), which is why --replan is off by default."""
    belief = json.loads((REPO / "firmware" / "config" / "robot.json").read_text())
    plant = tmp_path / "plant.json"
    plant.write_text(json.dumps(dict(belief, lc2=0.45, I2=0.075)))
    p, rep, s = traverse(tmp_path, [(0.0, 0.0), (2.5, 0.0), (10.5, 0.0)], "--plant", str(plant), "--replan",
                         "--no-animation")
    assert s["leaps_caught"] >= 1, p.stdout + p.stderr
    assert any("plan 2 made again for the identified robot" in e[1] for e in s["events"]), s["events"]
    assert any("plan 2 armed" in e[1] for e in s["events"]), s["events"]
    assert s["robot"]["applied"]
    leap2 = json.loads((rep / "sil_summary.json").read_text())["leaps"][1]
    assert leap2["plan_id"] == 0x7A001002 and leap2["t_release"] is not None, leap2


def test_a_refused_plan_is_made_again_below_the_barrier_and_flown(sil_bin, tmp_path):
    """A robot whose link a has its CoM 5 % further out than robot.json says (lc1 0.526 m) with the IMU's noise
    (the identification on bar 0 is not trusted after the first leap's short pump): the first flight's
    accelerometer reads the CoM's offset P/M and, with robot.json's P, implies a total mass about 1.2 % low, so the
    firmware's model hanging from gripper b has its over-the-bar energy lower than the belief's and it refuses to
    arm the belief's plan 2 (ERR_RANGE: its pump target is at the planner's 0.95 of that barrier). The host plans
    leap 2 again below 0.92 of the barrier (traverse.REFUSED_ENERGY_FRAC) and the robot arms and flies it. The
    catch is not asserted: on this robot the firmware flies a model 5 % off in lc1 that it did not identify."""
    belief = json.loads((REPO / "firmware" / "config" / "robot.json").read_text())
    plant = tmp_path / "plant.json"
    plant.write_text(json.dumps(dict(belief, lc1=0.526)))
    # (--no-ricochet: leap 2's plan on the way pumps to 24.5 J, well below that barrier; the one from a back extreme
    # to 34.1 J is refused)
    p, rep, s = traverse(tmp_path, [(0.0, 0.0), (2.5, -0.5), (6.5, 0.0)], "--plant", str(plant), "--noise",
                         "0.002:0.05", "--seed", "2", "--no-animation", "--no-ricochet")
    assert s["leaps_caught"] >= 1, p.stdout + p.stderr
    ev = [e[1] for e in s["events"]]
    again = [e for e in ev if e.startswith("plan 2 made again for the belief, pump target")]
    assert len(again) == 1 and "below 0.92 of going over the bar" in again[0], ev
    assert ev.index(again[0]) < ev.index("plan 2 armed"), ev
    leap2 = json.loads((rep / "sil_summary.json").read_text())["leaps"][1]
    assert leap2["plan_id"] == 0x7A002002 and leap2["t_release"] is not None, leap2
    assert leap2["start_energy"]["plan_J"] < 0.92 * 36.0, leap2


def test_a_climb_from_the_swing_that_settles_short_still_takes_off(sil_bin, tmp_path):
    """Realistic plant 34 of the 50 (perturb.draw("realistic", 34, 7, robot.json)), the default course's first two
    leaps, seed 1034: the robot does not arm the belief's plan 2, queued for bar 1, at the catch (its model, with the
    mass leap 1 measured, puts the plan above 0.97 of its barrier); the host sees none armed on the bar, arms it
    there, gets ERR_RANGE and plans it again, and the climb from the landing swing settles 0.3 J short of that plan's
    start (friction its level law does not see): before the climb's integral action (swing.c CLIMB_SETTLED) it
    pumped there until the SIL's 103 s ran out, never releasing and never faulting. Now leap 2 is released (caught or
    missed, a defined end either way)."""
    from ricochet.sim import perturb
    belief = json.loads((REPO / "firmware" / "config" / "robot.json").read_text())
    plant = tmp_path / "plant.json"
    plant.write_text(json.dumps(perturb.draw("realistic", 34, 7, belief)[0]))
    # (--no-ricochet: the plan from a back extreme, which this robot refuses; its plan on the way it would fly)
    p, rep, s = traverse(tmp_path, [(0.0, 0.0), (2.5, -0.5), (6.5, 0.0)], "--plant", str(plant), "--seed", "1034",
                         "--no-animation", "--no-ricochet")
    leaps = json.loads((rep / "sil_summary.json").read_text())["leaps"]
    assert len(leaps) == 2, p.stdout + p.stderr
    ev = [e[1] for e in s["events"]]
    assert any("made again" in e for e in ev), ev   # refused, planned again (not left queued and unarmed)
    assert leaps[1]["t_release"] is not None, leaps[1]
    # (a miss: the firmware's MISSED_CATCH, or the SIL's own "falling" when the CoM drops 5 m before its grace for
    # naming the fault is over)
    assert leaps[1]["outcome"] == "caught" or leaps[1]["outcome"].startswith("missed"), leaps[1]


def test_infeasible_leap_stops_safely_on_the_last_bar(sil_bin, tmp_path):
    # leap 2 (10 m) is beyond any take-off the planner can find: leap 1 flies, the robot stays on bar 1
    p, rep, s = traverse(tmp_path, [(0.0, 0.0), (2.5, 0.0), (12.5, 0.0)], "--no-animation")
    assert p.returncode == 1, p.stdout + p.stderr
    assert "1/2 leaps caught: leap 2" in p.stdout.strip().splitlines()[-1]
    assert not s["all_caught"] and s["leaps_caught"] == 1
    assert s["stopped"]["leap"] == 2 and s["stopped"]["status"] == "not planned"
    assert "cannot be planned" in s["stopped"]["reason"] and "d = 10.0" in s["stopped"]["reason"]
    assert s["holding_bar"] == 1 and s["phase_at_end"] in ("SWING", "HANG")
    assert s["leaps"][0]["status"] == "caught"
    assert "the robot stays hanging on bar 1" in s["result"]
    assert "not planned" in (rep / "summary.md").read_text()
    with Image.open(rep / "course.png") as im:
        assert im.format == "PNG"


def test_a_miss_stops_the_traverse_and_is_reported_as_a_miss(sil_bin, tmp_path):
    # a capture tolerance of 1 um: the gripper closes but no catch forms; the next leap is never armed
    p, rep, s = traverse(tmp_path, [(0.0, 0.0), (2.5, -0.5), (5.0, -0.5)], "--catch-tol", "1e-6", "--no-animation")
    assert p.returncode == 1, p.stdout + p.stderr
    assert s["leaps_caught"] == 0 and s["stopped"] == {"leap": 1, "status": "missed",
                                                         "reason": "missed (MISSED_CATCH)"}
    # plan 2 went down during leap 1's pump (into the free slot) but was never armed
    assert s["leaps"][1]["status"] == "not flown" and "plan 2 armed" not in [e[1] for e in s["events"]]
    ss = json.loads((rep / "sil_summary.json").read_text())
    assert ss["leaps_attempted"] == 1 and ss["fault_at_end"] == "MISSED_CATCH"
    assert "0/2 leaps caught: leap 1" in p.stdout


def test_first_leap_infeasible_nothing_moves(sil_bin, tmp_path):
    p, rep, s = traverse(tmp_path, [(0.0, 0.0), (0.6, 0.0)], "--no-animation")
    assert p.returncode == 1, p.stdout + p.stderr
    assert s["leaps_caught"] == 0 and s["stopped"]["leap"] == 1 and "within the robot's reach" in s["stopped"]["reason"]
    ss = json.loads((rep / "sil_summary.json").read_text())
    assert ss["leaps_attempted"] == 0 and ss["holding_bar"] == 0 and ss["phase_at_end"] == "HANG"


def test_bad_course_is_refused(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"bars": [{"x": 0, "y": 0}, {"x": -3, "y": 0}]}')
    p = subprocess.run([sys.executable, "-m", "ricochet", "traverse", "--course", str(bad), "--report",
                        str(tmp_path / "r")], capture_output=True, text=True, cwd=REPO,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": "/usr/bin:/bin"})
    assert p.returncode == 2 and "gap 0" in p.stderr


@pytest.mark.parametrize("spec", ["socketcand:127.0.0.1:99999", "udp:x"])
def test_bad_bus_spec_is_refused(tmp_path, spec):
    p = subprocess.run([sys.executable, "-m", "ricochet", "traverse", "--course", "short", "--bus", spec,
                        "--report", str(tmp_path / "r")], capture_output=True, text=True, cwd=REPO,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": "/usr/bin:/bin"})
    assert p.returncode == 2 and "bus spec" in p.stderr


def test_downloads_get_through_the_realistic_can_loss(sil_bin, tmp_path):
    """Issue 12: the realistic profile loses up to 1 % of the CAN frames each way, and a 1108 B plan (~170 frames)
    then gets through whole about one time in five; the robot refuses the spoiled ones (ERR_SEQUENCE) and keeps
    its previous good state, the traverse downloads them again (for up to TRANSPORT_RETRY_S of wall time), and the
    course is flown. The ten tries allowed before failed 4 of 25 realistic default-course traverses."""
    belief = json.loads((REPO / "firmware" / "config" / "robot.json").read_text())
    plant = tmp_path / "plant.json"
    plant.write_text(json.dumps(dict(belief, can_loss=0.01)))
    p, rep, s = traverse(tmp_path, CATCHING, "--plant", str(plant), "--seed", "3", "--no-animation")
    assert p.returncode == 0, p.stdout + p.stderr
    assert s["all_caught"] and s["leaps_caught"] == 3
    again = [e for _, e in s["events"] if "again after a transport failure" in e]
    assert again, s["events"]


def test_a_leap_from_gripper_b_measures_the_link_lengths(sil_bin, tmp_path):
    """Issue 12: robot.json's link lengths are measured to 0.1-0.2 %; the take-off from gripper b fits the free
    end's motion (the IMU's accelerometer) against the angles and finds the lengths' errors, and after that leap
    both frames' models are rebuilt with them. A robot whose links are 0.2 % long and 0.2 % short, two leaps (the
    second from gripper b): the model flown at the end (gripper a holds again) has the plant's lengths."""
    belief = json.loads((REPO / "firmware" / "config" / "robot.json").read_text())
    plant = tmp_path / "plant.json"
    la, lb = belief["l1"] * 1.002, belief["l2"] * 0.998
    plant.write_text(json.dumps(dict(belief, l1=la, l2=lb, lc1=belief["lc1"] * 1.002)))
    p, rep, s = traverse(tmp_path, CATCHING[:3], "--plant", str(plant), "--no-animation")
    assert p.returncode == 0, p.stdout + p.stderr
    flown = json.loads((rep / "sil_summary.json").read_text())["firmware_estimates"]["flown"]
    assert flown["holding"] == "a"
    assert abs(flown["l1"] / la - 1) < 5e-4 and abs(flown["l2"] / lb - 1) < 5e-4, (flown["l1"], la, flown["l2"], lb)
