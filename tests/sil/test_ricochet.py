"""The take-off on the way end to end (issue 13: the landing swing is the next take-off): `ricochet traverse`
plans each leap after a catch below e_wrap from the state that catch leaves, queues it with ARM_NEXT, and the
firmware takes off on the catch's forward swing; one that heads off its release is flown from a back extreme on its
own table instead (the firmware's fallback), and --no-ricochet flies every leap from a back extreme."""
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from ricochet.sim import campaign, sil  # noqa: E402

STAIRS = [(0.0, 0.0), (2.5, 0.5), (5.0, 1.0), (7.5, 1.5), (10.0, 2.0)]   # four short leaps up, 2.5 m each


def traverse(tmp_path, bars, *extra):
    course = tmp_path / "course.json"
    sil.write_course(sil.Course("ricochet", bars), course)
    rep = tmp_path / "report"
    p = subprocess.run([sys.executable, "-m", "ricochet", "traverse", "--course", str(course), "--report", str(rep),
                        "--no-animation", *extra], capture_output=True, text=True, cwd=REPO, timeout=600,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": "/usr/bin:/bin"})
    summ = json.loads((rep / "summary.json").read_text()) if (rep / "summary.json").exists() else None
    return p, summ


def test_short_leaps_take_off_on_the_swing_the_catch_leaves(sil_bin, tmp_path):
    # paced at 5x real time: the host has a catch's robot time four times over for its downloads and arms (at the
    # default 20x a loaded CI machine sometimes has the next plan in place only after the catch, and the leap is
    # flown from a back extreme; that path is the next test's)
    p, s = traverse(tmp_path, STAIRS, "--realtime", "5")
    assert p.returncode == 0 and s["all_caught"], p.stdout + p.stderr
    on_bar = [r["achieved"]["on_bar_s"] for r in s["leaps"][1:]]
    # a take-off from a back extreme waits out the swing to its front extreme and back: 2.8-3.3 s on these bars
    # (4792085: 3.02-3.23 s, 0.848 m/s); on the way it releases 0.3-0.6 s after the catch
    quick = [t for t in on_bar if t < 1.0]
    assert len(quick) >= 2, (on_bar, [e for e in s["events"] if "plan" in e[1]])
    assert sum(bool(r["achieved"]["on_the_way"]) for r in s["leaps"][1:]) == len(quick)   # the report says which
    assert s["metrics"]["course_speed_m_s"] >= 1.0, s["metrics"]
    assert any("armed for bar" in e[1] for e in s["events"])   # queued during the leap before (ARM_NEXT)
    # the same course with every leap from a back extreme
    (tmp_path / "b").mkdir()
    p2, s2 = traverse(tmp_path / "b", STAIRS, "--no-ricochet")
    assert s2["all_caught"], p2.stdout + p2.stderr
    assert min(r["achieved"]["on_bar_s"] for r in s2["leaps"][1:]) > 2.0
    assert s2["metrics"]["course_speed_m_s"] < s["metrics"]["course_speed_m_s"]


def _start_energy(tmp_path, leap):
    return json.loads((tmp_path / "report" / "sil_summary.json").read_text())["leaps"][leap]["start_energy"]


def test_a_take_off_on_the_way_that_heads_off_is_flown_from_a_back_extreme_on_its_own_table(sil_bin, tmp_path):
    # three 3 m leaps on the level, flown by a robot whose bar bearing has friction the parameter file does not
    # know (0.02 N m s, seven times the realistic profile's most): leap 3 is planned on the way from the catch the
    # belief predicts, queued in time (5x real time), entered, and the swing that catch really leaves heads for a
    # release further off than the steering can take out, so the firmware flies the same plan from a back extreme
    # instead (phase.c rico_fall_back): its table goes on below the catch back to the pump constraint, the start
    # pass finds its rest start there for the robot it identified, and the leap is caught with no word from the
    # host. (On the parameter file's robot, and with 0.015-0.03 N m s, leap 2 is flown on the way; with the belief's
    # friction leap 3 is too.) Without the catch band: the plans with it take off on the way to the end here
    plant = {k: v for k, v in campaign.belief().items() if not k.startswith("_")}
    plant["bar_viscous"] = 0.02
    (tmp_path / "plant.json").write_text(json.dumps(dict(plant, version=1)))
    p, s = traverse(tmp_path, [(0.0, 0.0), (3.0, 0.0), (6.0, 0.0), (9.0, 0.0)], "--realtime", "5", "--no-catch-band",
                    "--plant", str(tmp_path / "plant.json"))
    assert p.returncode == 0 and s["all_caught"], p.stdout + p.stderr
    ev = [e[1] for e in s["events"]]
    assert s["leaps"][2]["planned"]["strategy"] == "ricochet"   # the plan flown is the one made on the way
    assert "plan 3 armed for bar 2 (at its catch)" in ev, ev
    fell = [e for e in ev if e.startswith("plan 3: its take-off on the way flown from a back extreme instead")]
    assert fell and s["leaps"][2]["achieved"]["on_the_way"] is False, ev
    after = ev[ev.index(fell[0]):]
    assert not any(e.startswith("plan 3 ") and "armed" in e for e in after), after   # nothing re-armed
    # the pump's target is the plan's rest start: the firmware's pass finds the planner's
    se = _start_energy(tmp_path, 2)
    assert abs(se["flown_J"] - se["plan_J"]) < 0.1, se
    assert s["leaps"][1]["achieved"]["on_the_way"] is True   # (leap 2 took off on the way)


def test_a_take_off_on_the_way_armed_too_late_is_pumped_for_on_the_same_plan(sil_bin, tmp_path):
    # --dwell 1: each plan armed after 1 s on its bar, when the swing the catch left has turned back: the plan made
    # on the way is flown from a back extreme on its own table, caught, and the course goes on
    p, s = traverse(tmp_path, [(0.0, 0.0), (3.0, 0.5), (6.0, 1.0)], "--dwell", "1")
    assert p.returncode == 0 and s["all_caught"], p.stdout + p.stderr
    assert s["leaps"][1]["planned"]["strategy"] == "ricochet"
    assert s["leaps"][1]["achieved"]["on_the_way"] is False and s["leaps"][1]["achieved"]["on_bar_s"] > 1.0
    se = _start_energy(tmp_path, 1)
    assert abs(se["flown_J"] - se["plan_J"]) < 0.1, se
