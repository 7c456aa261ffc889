"""The traverse report's course figures (ricochet.report.traverse): course speed, time per leap, time to the first
release and the shoulder's work per metre, on a synthetic SIL log and summary whose answers are known in closed
form. The same figures on a real traverse's files are checked in tests/sil/test_traverse.py."""
import json
import math

import numpy as np
import pytest

from ricochet.report import traverse as report
from ricochet.sim import sil

HEADER = ("t,phase,fault,leap,holding,bar,phi_a,q,dphi_a,dq,theta1,theta2,dtheta1,dtheta2,tau_cmd,tau,com_x,com_y,"
          "vcom_x,vcom_y,tip_a_x,tip_a_y,tip_b_x,tip_b_y,grip_a,grip_b,on_bar_a,on_bar_b,energy,H").split(",")
DT = 1e-3
W = math.pi / 2   # tau = 3 sin(W t), dq = 2 cos(W t): tau dq = 3 sin(pi t), 6/pi J per half-period of 1 s


def tau_dq(t):
    """[0, 4] s: the sine pair; (4, 6] s: 1.5 N m at 2 rad/s (3 W in); (6, 10] s: -2 N m at 1 rad/s (2 W out)."""
    tau = np.where(t <= 4, 3 * np.sin(W * t), np.where(t <= 6, 1.5, -2.0))
    dq = np.where(t <= 4, 2 * np.cos(W * t), np.where(t <= 6, 2.0, 1.0))
    return tau, dq


def write_log(path, t_end=10.0):
    t = np.round(np.arange(0.0, t_end + DT / 2, DT), 6)
    tau, dq = tau_dq(t)
    cols = {h: np.zeros_like(t) for h in HEADER}
    cols.update(t=t, tau=tau, tau_cmd=tau, dq=dq, tip_b_y=np.full_like(t, -2.0), com_y=np.full_like(t, -1.0),
                holding=np.zeros_like(t), phase=np.full_like(t, sil.PHASES.index("SWING")))
    with open(path, "w") as f:
        f.write(",".join(HEADER) + "\n")
        np.savetxt(f, np.column_stack([cols[h] for h in HEADER]), delimiter=",", fmt="%.7f")


def sil_leap(i, t_arm, t_rel, t_catch):
    return {"index": i, "from_bar": i, "to_bar": i + 1, "plan_id": 0x7A000001 + i, "caught": t_catch is not None,
            "outcome": "caught" if t_catch is not None else "missed (MISSED_CATCH)", "miss_mm": 5.0,
            "catch_speed": 2.0, "t_arm": t_arm, "t_release": t_rel, "t_catch": t_catch,
            "pump_time_s": t_rel - t_arm, "flight_time_s": None if t_catch is None else t_catch - t_rel,
            "peak_torque": 10.0, "peak_rate": 5.0, "phase_at_end": "SWING", "fault_at_end": "NONE",
            "release_err": [0.0, 0.0, 0.0, 0.0], "correction": 0.0, "stable": True}


COURSE = sil.Course("synthetic", [(0.0, 0.0), (2.5, 0.0), (6.5, 0.5)])


def test_the_figures_of_a_synthetic_traverse(tmp_path):
    write_log(tmp_path / "sil_log.csv")
    log = report.read_log(tmp_path / "sil_log.csv")
    s = {"leaps": [sil_leap(0, 0.5, 3.0, 3.5), sil_leap(1, 3.5, 7.0, 8.0)]}
    rows = report.leap_timing(report.leap_rows(COURSE, [], None, {}, s, log), log)
    m = report.course_metrics(COURSE, rows, log)
    # 6.5 m from bar 0 to bar 2, first release 3.0 s, last catch 8.0 s
    assert m["complete"] and m["bars_reached"] == 2 and m["distance_m"] == 6.5
    assert m["t_first_release_s"] == 3.0 and m["first_release_after_arm_s"] == 2.5 and m["t_first_arm_s"] == 0.5
    assert m["traverse_s"] == 5.0 and m["course_speed_m_s"] == pytest.approx(1.3)
    # work from the start to the last catch: the sine's 4 half-periods (24/pi, half in, half out), 6 J in, 4 J out
    w = m["shoulder_work"]
    assert w["t0_s"] == 0.0 and w["t1_s"] == 8.0
    assert w["positive_J"] == pytest.approx(12 / math.pi + 6, abs=5e-3)
    assert w["negative_J"] == pytest.approx(12 / math.pi + 4, abs=5e-3)
    assert w["abs_J"] == pytest.approx(24 / math.pi + 10, abs=5e-3)
    # the torque counts as held over the tick that ends at its row (the SIL's): for these continuous signals that
    # is first order in the 1 ms step, 8e-3 J over the 10 s
    assert w["net_J"] == pytest.approx(2.0, abs=1e-2)
    assert m["shoulder_work_J_per_m"]["abs_J"] == pytest.approx((24 / math.pi + 10) / 6.5, abs=1e-3)
    assert m["shoulder_work_J_per_m"]["positive_J"] == pytest.approx((12 / math.pi + 6) / 6.5, abs=1e-3)
    # per leap: on the bar 3.0 s (from the start) and 3.5 s (from the catch at 3.5 s), release to release 4.0 s
    a1, a2 = rows[0]["achieved"], rows[1]["achieved"]
    assert a1["on_bar_s"] == 3.0 and a1["release_to_release_s"] is None
    assert a2["on_bar_s"] == 3.5 and a2["release_to_release_s"] == 4.0
    # leap 1's work over [0, 3.5]: 3.5 half-periods (in, out, in, half out); leap 2's over [3.5, 8]
    assert a1["shoulder_work"]["positive_J"] == pytest.approx(12 / math.pi, abs=5e-3)
    assert a1["shoulder_work"]["negative_J"] == pytest.approx(9 / math.pi, abs=5e-3)
    assert a2["shoulder_work"]["positive_J"] == pytest.approx(6.0, abs=5e-3)
    assert a2["shoulder_work"]["negative_J"] == pytest.approx(3 / math.pi + 4, abs=5e-3)
    md = "\n".join(report.metrics_markdown(m) + report.timing_markdown(rows))
    assert "Course speed **1.300 m/s**: 6.5 m from bar 0 to bar 2 in 5.00 s" in md
    assert "First release **3.00 s** after the start" in md
    assert f"**{(24 / math.pi + 10) / 6.5:.2f} J/m**" in md
    assert "| 2 | 3.50 | 7.00 | 8.00 | 3.50 | 4.00 | 1.000 |" in md


def test_a_thinned_log_integrates_to_the_same_work(tmp_path):
    """--log-every thins the log: the trapezoid over the rows left still gives the integral (to its resolution)."""
    write_log(tmp_path / "full.csv")
    full = report.read_log(tmp_path / "full.csv")
    thin = {c: v[::10] for c, v in full.items()}
    a, b = report.shoulder_work(full, 0.0, 4.0), report.shoulder_work(thin, 0.0, 4.0)
    assert a["abs_J"] == pytest.approx(24 / math.pi, abs=2e-3) and b["abs_J"] == pytest.approx(24 / math.pi, abs=0.03)


def test_a_traverse_that_stops_counts_only_the_caught_leaps(tmp_path):
    write_log(tmp_path / "sil_log.csv")
    log = report.read_log(tmp_path / "sil_log.csv")
    s = {"leaps": [sil_leap(0, 0.5, 3.0, 3.5), sil_leap(1, 3.5, 7.0, None)]}
    rows = report.leap_timing(report.leap_rows(COURSE, [], None, {}, s, log), log)
    m = report.course_metrics(COURSE, rows, log)
    assert not m["complete"] and m["bars_reached"] == 1 and m["distance_m"] == 2.5
    assert m["traverse_s"] == 0.5 and m["course_speed_m_s"] == pytest.approx(5.0)
    assert m["shoulder_work"]["t1_s"] == 3.5   # to the last catch, not the fall after the miss
    assert rows[1]["achieved"]["shoulder_work"]["t1_s"] == 10.0   # the missed leap: to the end of the log
    assert "the course was not finished" in "\n".join(report.metrics_markdown(m))
    # nothing caught, nothing released: no speed, and the markdown says so instead of failing
    s = {"leaps": [dict(sil_leap(0, 0.5, 3.0, None), t_release=None, pump_time_s=None)]}
    rows = report.leap_timing(report.leap_rows(COURSE, [], None, {}, s, log), log)
    m = report.course_metrics(COURSE, rows, log)
    assert m["course_speed_m_s"] is None and m["t_first_release_s"] is None and m["distance_m"] == 0.0
    assert m["shoulder_work"]["t1_s"] == 10.0 and m["shoulder_work_J_per_m"] is None
    md = "\n".join(report.metrics_markdown(m))
    assert "Course speed: - (no leap caught)" in md and "First release: - (none)" in md


def test_a_log_without_the_torque_or_rate_is_a_clear_error(tmp_path):
    write_log(tmp_path / "sil_log.csv")
    log = report.read_log(tmp_path / "sil_log.csv")
    del log["dq"]
    with pytest.raises(ValueError, match="no dq column"):
        report.shoulder_work(log, 0.0, 1.0)


def test_the_report_folder_carries_the_figures(tmp_path):
    """report.write on the synthetic files: summary.json holds the metrics, summary.md the lines."""
    write_log(tmp_path / "sil_log.csv")
    s = {"leaps": [sil_leap(0, 0.5, 3.0, 3.5), sil_leap(1, 3.5, 7.0, 8.0)], "sim_time_s": 10.0,
         "holding_bar": 2, "phase_at_end": "SWING", "stop_reason": "course done"}
    (tmp_path / "sil_summary.json").write_text(json.dumps(s))
    res = {"bus": "socketcand:127.0.0.1:1", "realtime": 20.0, "dwell": 0.0, "plan_s": 1.0, "wall_fly_s": 1.0}
    summ = report.write(tmp_path, COURSE, [], None, res, animation=False)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["metrics"]["course_speed_m_s"] == pytest.approx(1.3) and on_disk["dwell_s"] == 0.0
    assert on_disk["leaps"][1]["achieved"]["on_bar_s"] == 3.5 and summ["result"] == "2/2 leaps caught"
    assert "Course speed **1.300 m/s**" in (tmp_path / "summary.md").read_text()
