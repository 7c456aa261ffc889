"""The report folder of a traverse (docs/demo.md): the per-leap summary (JSON and markdown), PNG figures (the course
with the robot drawn along its path as in the paper's Fig. 7; the state variables against time as in Fig. 8;
energy and torque), the animated GIF (ricochet.report.animate), beside the SIL's CSV log and summary and the CAN log
that the traverse wrote there. Everything is computed from those files and the plans: nothing is assumed."""
import json
import math
from pathlib import Path

import numpy as np

from ricochet.sim import sil
from ricochet.params import load

FILES = ("summary.json", "summary.md", "course.png", "states.png", "energy_torque.png", "traverse.gif",
         "sil_log.csv", "sil_summary.json", "sil_stdout.txt", "can_log.asc", "course.json")
PHASE_COLOURS = {"PUMP": "#fde9c4", "TAKEOFF": "#f9c58d", "FLIGHT": "#c9e4f6", "CATCH": "#9fd0a8", "FAULT": "#f4a3a3"}
PLANNED_STATE = ("theta10", "theta20", "dtheta10", "dtheta20")
TAKEOFF_FLIGHT = [sil.PHASES.index("TAKEOFF"), sil.PHASES.index("FLIGHT")]
PUMP = sil.PHASES.index("PUMP")
# s after the catch the energy is read on the new bar: past the impact's 1-2 ticks (test_catch_sil.py)
CATCH_SETTLE_S = 0.003


def read_log(path):
    """The SIL's CSV log (docs/sil.md) as a dict of column -> numpy array; None when absent or empty."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return None
    with open(path) as f:
        head = f.readline().strip().split(",")
        n = sum(1 for _ in f)
    with open(path, "rb") as f:   # a run that was killed can leave a half-written last row: leave it out
        f.seek(max(0, path.stat().st_size - 4096))
        last = f.read().rstrip(b"\n").split(b"\n")[-1]
    if last.count(b",") != len(head) - 1:
        n -= 1
    if n <= 0:
        return None
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, max_rows=n)
    if a.shape[0] == 0:
        return None
    return {h: a[:, j] for j, h in enumerate(head)}


def shoulder(log, robot):
    """Shoulder positions from gripper a's tip and link a's angle (hal.h: phi_a from the downward vertical)."""
    return (log["tip_a_x"] + robot.l1 * np.sin(log["phi_a"]), log["tip_a_y"] - robot.l1 * np.cos(log["phi_a"]))


def _at(log, t):
    """Index of the first log row at or after time t."""
    return int(min(np.searchsorted(log["t"], t), log["t"].size - 1))


def window(log, rows, lead=1.0):
    """The log from `lead` s before the first arming on: the SIL hangs at rest while the tools connect."""
    arms = [r["achieved"]["t_arm"] for r in rows if r.get("achieved") and r["achieved"].get("t_arm") is not None]
    if not arms:
        return log
    k = _at(log, max(0.0, min(arms) - lead))
    return {c: v[k:] for c, v in log.items()}


def _r(v, nd=4):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else round(float(v), nd)


def leap_rows(course, plans, plan_failure, res, s, log):
    """One row per leap of the course: planned and achieved take-off state, flight time, miss, catch speed,
    energy pumped, peak torque, and what happened."""
    gaps = course.gaps()
    sil_leaps = {lp["index"]: lp for lp in (s or {}).get("leaps", [])}
    rows = []
    for i, (d, h) in enumerate(gaps):
        row = {"leap": i + 1, "from_bar": i, "to_bar": i + 1, "d": _r(d, 3), "h": _r(h, 3)}
        plan = plans[i] if i < len(plans) else None
        if plan:
            row["planned"] = {"strategy": plan["strategy"], "e_pump": _r(plan["e_pump"], 3),
                              "release": [_r(plan[k]) for k in PLANNED_STATE], "flight_time_s": _r(plan["tf"]),
                              "catch_speed": _r(plan["catch_speed"], 3), "peak_torque": _r(plan["peak_torque"], 2),
                              "body_turns": plan["body_turns"], "catch_energy": _r(plan.get("catch_energy"), 3),
                              "catch_band": plan.get("catch_band")}   # asked of its catch and kept, or None
        lp = sil_leaps.get(i)
        if plan_failure and plan_failure[0] == i:
            row.update(status="not planned", reason=f"cannot be planned: {plan_failure[1]}")
        elif res.get("failure") and res["failure"][0] == i and not (lp and lp["caught"]):
            row.update(status="refused", reason=res["failure"][1])
        elif s is None and res.get("telemetry"):
            # the SIL ended without its summary (killed): what the robot's own telemetry said is all there is
            tel, code = res["telemetry"], res.get("sil_exit")
            how = f"killed by signal {-code}" if isinstance(code, int) and code < 0 else f"exit status {code}"
            if i < tel["leaps_done"]:
                row.update(status="caught", reason="caught (the robot's telemetry; the SIL wrote no summary)")
            elif i < tel["armed"]:
                row.update(status="not finished", reason=f"the SIL ended ({how}) during this leap, robot in "
                                                         f"{tel['phase']}")
            else:
                row.update(status="not flown", reason=f"the SIL ended ({how}) before it")
        elif lp is None:
            # after a caught leap nothing stopped the traverse but the SIL itself (its time limit, say)
            before_ok = i == 0 or rows[i - 1]["status"] == "caught"
            row.update(status="not flown", reason=f"the SIL stopped before it was armed "
                       f"({(s or {}).get('stop_reason', 'no summary')})" if before_ok else
                       "an earlier leap stopped the traverse")
        else:
            status = "caught" if lp["caught"] else "missed" if lp.get("t_release") is not None else \
                "fault before take-off"
            row.update(status=status, reason=lp["outcome"])
        if lp is not None:
            rel = None
            if plan and lp.get("t_release") is not None and all(v is not None for v in lp["release_err"]):
                rel = [_r(plan[k] + e) for k, e in zip(PLANNED_STATE, lp["release_err"])]
            e_arm = e_rel = e_catch = peak_tf = on_the_way = None
            if log is not None:
                e_arm = float(log["energy"][_at(log, lp["t_arm"])])
                if lp.get("t_catch") is not None and lp["caught"]:
                    # on the new bar, past the impact's own ticks (the SIL's catch takes 1-2 of them)
                    e_catch = float(log["energy"][_at(log, lp["t_catch"] + CATCH_SETTLE_S)])
                if lp.get("t_release") is not None:
                    e_rel = float(log["energy"][_at(log, lp["t_release"]) - 1])
                # the planner's peak torque covers the take-off and the flight (the pump is the firmware's)
                t1 = lp["t_catch"] if lp.get("t_catch") is not None else (lp.get("t_end") or log["t"][-1])
                sel = (log["t"] >= lp["t_arm"]) & (log["t"] <= t1) & np.isin(log["phase"], TAKEOFF_FLIGHT)
                peak_tf = float(np.abs(log["tau"][sel]).max()) if sel.any() else None
                if plan and plan.get("start") and lp.get("t_release") is not None:
                    # a plan on the way flown so: no pump between its arm (the catch) and its release (the firmware
                    # pumps for it from a back extreme when it heads off its release, or was armed too late)
                    on = (log["t"] >= lp["t_arm"]) & (log["t"] <= lp["t_release"])
                    on_the_way = not bool(np.any(log["phase"][on] == PUMP))
            row["achieved"] = {"release": rel, "release_err": [_r(v) for v in lp["release_err"]],
                               "pump_time_s": _r(lp["pump_time_s"], 3), "flight_time_s": _r(lp["flight_time_s"]),
                               "miss_mm": _r(lp["miss_mm"], 2), "catch_speed": _r(lp["catch_speed"], 3),
                               "energy_at_arm": _r(e_arm, 3), "energy_at_release": _r(e_rel, 3),
                               "energy_pumped": _r(None if e_rel is None else e_rel - e_arm, 3),
                               "catch_energy": _r(e_catch, 3),
                               "peak_torque": _r(lp["peak_torque"], 2), "peak_torque_takeoff_flight": _r(peak_tf, 2),
                               "peak_rate": _r(lp["peak_rate"], 2), "correction": _r(lp["correction"]),
                               "t_arm": lp["t_arm"], "t_release": lp["t_release"], "t_catch": lp["t_catch"],
                               "stable": lp["stable"], "phase_at_end": lp["phase_at_end"], "on_the_way": on_the_way,
                               "fault_at_end": lp["fault_at_end"]}
        rows.append(row)
    return rows


def shoulder_work(log, t0, t1):
    """The shoulder's mechanical work over [t0, t1] from the SIL log (docs/sil.md): tau, the torque the drive
    applied between the links (N m) over the tick that ends at its row, times the shoulder's increment over that
    tick, dq (rad/s) by the trapezoidal rule between the rows. (The SIL holds the torque over a tick: the trapezoid
    of tau dq itself was 2-3 % off the energy the swing gained under a pump whose torque changes by tens of N m
    within a few ticks.) Returns {"abs_J": int |tau dq|, "positive_J": the work the drive put in, "negative_J": the
    work it took out (>= 0; abs = positive + negative), "net_J"} or None when the window holds fewer than two
    rows."""
    if log is None:
        return None
    missing = [c for c in ("t", "tau", "dq") if c not in log]
    if missing:
        raise ValueError(f"the SIL log has no {', '.join(missing)} column(s) (docs/sil.md): cannot integrate the "
                         "shoulder's work")
    sel = (log["t"] >= t0) & (log["t"] <= t1)
    if np.count_nonzero(sel) < 2:
        return None
    t, tau, dq = log["t"][sel], log["tau"][sel], log["dq"][sel]
    w = tau[1:] * 0.5 * (dq[1:] + dq[:-1]) * np.diff(t)
    pos = float(np.sum(np.maximum(w, 0.0)))
    neg = float(-np.sum(np.minimum(w, 0.0)))
    return {"t0_s": _r(t[0]), "t1_s": _r(t[-1]), "abs_J": _r(pos + neg, 3), "positive_J": _r(pos, 3),
            "negative_J": _r(neg, 3), "net_J": _r(pos - neg, 3)}


def leap_timing(rows, log):
    """Adds to each flown leap's "achieved": on_bar_s, the time it swung on the bar it leaps from before its
    release (from the catch of that bar; leap 1 from the start, the robot at rest on bar 0 at t = 0),
    release_to_release_s (from the previous leap's release), and shoulder_work, the shoulder's work from that
    catch (or the start) to its own catch (or the end of the log)."""
    prev_catch, prev_rel = 0.0, None
    for r in rows:
        a = r.get("achieved")
        if not a:
            break
        rel, cat = a.get("t_release"), a.get("t_catch")
        a["on_bar_s"] = _r(rel - prev_catch, 3) if rel is not None and prev_catch is not None else None
        a["release_to_release_s"] = _r(rel - prev_rel, 3) if rel is not None and prev_rel is not None else None
        t_end = cat if cat is not None else (log["t"][-1] if log is not None else None)
        a["shoulder_work"] = shoulder_work(log, prev_catch, t_end) if t_end is not None and prev_catch is not None \
            else None
        prev_catch, prev_rel = cat, rel
    return rows


def course_metrics(course, rows, log):
    """The traverse as a whole: course speed = horizontal distance from bar 0 to the last bar caught over the time
    from the first release to that catch (m/s); the time from the start (t = 0, at rest on bar 0) to the first
    release; the shoulder's work from the start to the last catch (the end of the log when nothing was caught),
    per metre of course covered. Only the caught leaps from leap 1 on count (a traverse stops at its first miss)."""
    m = {"complete": bool(rows) and all(r["status"] == "caught" for r in rows), "bars_reached": 0,
         "distance_m": 0.0, "t_first_arm_s": None, "t_first_release_s": None, "first_release_after_arm_s": None,
         "t_last_catch_s": None, "traverse_s": None, "course_speed_m_s": None, "shoulder_work": None,
         "shoulder_work_J_per_m": None}
    a0 = rows[0].get("achieved") if rows else None
    if a0:
        m["t_first_arm_s"] = _r(a0.get("t_arm"), 3)
        if a0.get("t_release") is not None:
            m["t_first_release_s"] = _r(a0["t_release"], 3)
            m["first_release_after_arm_s"] = _r(a0["t_release"] - a0["t_arm"], 3)
    last = None
    for r in rows:
        if r["status"] != "caught":
            break
        last = r
    # a leap known caught only from the robot's telemetry (the SIL was ended before its summary) has no timing
    if last is not None and last.get("achieved") and last["achieved"].get("t_catch") is not None and a0 \
            and a0.get("t_release") is not None:
        bar = last["to_bar"]
        m["bars_reached"] = bar
        m["distance_m"] = _r(course.bars[bar][0] - course.bars[0][0], 3)
        m["t_last_catch_s"] = _r(last["achieved"]["t_catch"], 3)
        m["traverse_s"] = _r(last["achieved"]["t_catch"] - a0["t_release"], 3)
        if m["traverse_s"] and m["traverse_s"] > 0:
            m["course_speed_m_s"] = _r(m["distance_m"] / m["traverse_s"], 4)
    t_end = m["t_last_catch_s"] if m["t_last_catch_s"] is not None else (log["t"][-1] if log is not None else None)
    if t_end is not None:
        w = shoulder_work(log, 0.0, t_end)
        m["shoulder_work"] = w
        if w is not None and m["distance_m"] > 0:
            m["shoulder_work_J_per_m"] = {k: _r(w[k] / m["distance_m"], 3)
                                          for k in ("abs_J", "positive_J", "negative_J")}
    return m


def _why(r):
    """status: reason, without saying the status twice ("missed: missed (MISSED_CATCH)")."""
    return r["reason"] if r["reason"].startswith(r["status"]) else f"{r['status']}: {r['reason']}"


def result_line(rows, s):
    n = len(rows)
    caught = sum(r["status"] == "caught" for r in rows)
    line = f"{caught}/{n} leaps caught"
    bad = next((r for r in rows if r["status"] != "caught"), None)
    if bad:
        line += f": leap {bad['leap']} (bar {bad['from_bar']} -> {bad['to_bar']}, d {bad['d']:g} m, " \
                f"h {bad['h']:+g} m) {_why(bad)}"
        hb = (s or {}).get("holding_bar")
        line += f"; the robot stays hanging on bar {hb}" if hb is not None and hb >= 0 else \
            ("; the robot is not on a bar" if s else "")
    return line, caught == n, bad


def _fmt(v, f="{:.2f}"):
    return "-" if v is None else f.format(v)


def metrics_markdown(m):
    """The course-level figures (course_metrics) as a few lines."""
    if not m:
        return []
    if m["course_speed_m_s"] is not None:
        speed = (f"Course speed **{m['course_speed_m_s']:.3f} m/s**: {m['distance_m']:g} m from bar 0 to bar "
                 f"{m['bars_reached']}{'' if m['complete'] else ' (the last bar caught: the course was not finished)'}"
                 f" in {m['traverse_s']:.2f} s from the first release ({m['t_first_release_s']:.2f} s) to the last "
                 f"catch ({m['t_last_catch_s']:.2f} s).")
    else:
        speed = "Course speed: - (no leap caught)."
    first = ("First release: - (none)." if m["t_first_release_s"] is None else
             f"First release **{m['t_first_release_s']:.2f} s** after the start at rest on bar 0 "
             f"({m['first_release_after_arm_s']:.2f} s after the first plan was armed at {m['t_first_arm_s']:.2f} s).")
    w, wm = m.get("shoulder_work"), m.get("shoulder_work_J_per_m")
    if w is None:
        work = "Shoulder work: - (no log)."
    else:
        work = (f"Shoulder work from the start to {w['t1_s']:.2f} s: int |tau dq| = {w['abs_J']:.1f} J (put in "
                f"{w['positive_J']:.1f} J, taken out {w['negative_J']:.1f} J)")
        work += (f", **{wm['abs_J']:.2f} J/m** ({wm['positive_J']:.2f} J/m in, {wm['negative_J']:.2f} J/m out)."
                 if wm else ".")
    return [speed, "", first, "", work, ""]


def timing_markdown(rows):
    """Per leap: when it was armed, released and caught, how long it swung on its bar, the shoulder's work."""
    out = ["", "Time per leap (simulated s; on the bar = from the catch of the bar it leaps from, or from the start "
           "for leap 1, to its release; shoulder work from that catch to its own):", "",
           "| leap | armed at | released at | caught at | on the bar before release | release to release | flight | "
           "shoulder work J: abs (in, out) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a = r.get("achieved")
        if not a:
            continue
        w = a.get("shoulder_work")
        ws = "-" if not w else f"{w['abs_J']:.1f} ({w['positive_J']:.1f}, {w['negative_J']:.1f})"
        out.append(f"| {r['leap']} | {_fmt(a.get('t_arm'))} | {_fmt(a.get('t_release'))} | {_fmt(a.get('t_catch'))} "
                   f"| {_fmt(a.get('on_bar_s'))} | {_fmt(a.get('release_to_release_s'))} | "
                   f"{_fmt(a.get('flight_time_s'), '{:.3f}')} | {ws} |")
    return out


def markdown(summ):
    rows = summ["leaps"]
    out = [f"# Traverse of course `{summ['course']}`", "", f"**{summ['result']}**", "",
           f"Bus `{summ['bus']}`, SIL paced at {summ['realtime']:g}x real time; {summ['sim_time_s']} s simulated; "
           f"wall time: planning {summ['timing']['plan_s']:.1f} s, flying {summ['timing']['fly_s']:.1f} s.", "",
           *metrics_markdown(summ.get("metrics")),
           "| leap | gap d, h (m) | result | take-off planned: theta1, theta2 (rad); rates (rad/s) | take-off "
           "achieved | flight s (plan) | miss mm | catch speed m/s (plan) | energy J at arm -> release (plan pump "
           "target) | catch energy J (plan; * kept in the catch band) | peak torque N m: whole leap; take-off + "
           "flight (plan) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        p, a = r.get("planned") or {}, r.get("achieved") or {}
        st = lambda v: "-" if not v or any(x is None for x in v) else "%.3f, %.3f; %.2f, %.2f" % tuple(v)  # noqa
        out.append(f"| {r['leap']} | {r['d']:g}, {r['h']:+g} | {r['status']} | {st(p.get('release'))} | "
                   f"{st(a.get('release'))} | {_fmt(a.get('flight_time_s'), '{:.3f}')} "
                   f"({_fmt(p.get('flight_time_s'), '{:.3f}')}) | {_fmt(a.get('miss_mm'))} | "
                   f"{_fmt(a.get('catch_speed'))} ({_fmt(p.get('catch_speed'))}) | "
                   f"{_fmt(a.get('energy_at_arm'), '{:.1f}')} -> {_fmt(a.get('energy_at_release'), '{:.1f}')} "
                   f"({_fmt(p.get('e_pump'), '{:.1f}')}) | {_fmt(a.get('catch_energy'), '{:.1f}')} "
                   f"({_fmt(p.get('catch_energy'), '{:.1f}')}{'*' if p.get('catch_band') else ''}) | "
                   f"{_fmt(a.get('peak_torque'), '{:.1f}')}; "
                   f"{_fmt(a.get('peak_torque_takeoff_flight'), '{:.1f}')} ({_fmt(p.get('peak_torque'), '{:.1f}')}) |")
    out += timing_markdown(rows)
    out += ["", "Per leap, what happened:", ""]
    for r in rows:
        out.append(f"- leap {r['leap']} (bar {r['from_bar']} -> {r['to_bar']}): {_why(r)}")
    out += robot_markdown(summ.get("robot"))
    out += ["", "Files: " + ", ".join(f"[{f}]({f})" for f in summ["files"]), "",
            "Achieved take-off = planned + the firmware's measured release error (its telemetry, in the SIL "
            "summary); energy above hanging at rest on the bar held, at arming and just before the release (SIL "
            "log); miss = tip-to-bar distance when the gripper closed (caught) or the closest approach after the "
            "release (missed); catch speed = tip speed relative to the bar at the impact. The plan's peak torque "
            "covers its take-off and flight; the whole leap's includes the firmware's pumping and the catch.", ""]
    return "\n".join(out)


def _base(p):
    """(A, C, P, Q) of a robot in robot.json's terms, hanging from gripper 1 (model.h)."""
    C = p["I2"] + p["m2"] * p["lc2"] ** 2
    return {"A": p["I1"] + p["m1"] * p["lc1"] ** 2 + p["m2"] * p["l1"] ** 2 + C, "C": C,
            "P": p["m1"] * p["lc1"] + p["m2"] * p["l1"], "Q": p["m2"] * p["lc2"]}


def _swap(p):
    return dict(p, m1=p["m2"], l1=p["l2"], lc1=p["l2"] - p["lc2"], I1=p["I2"], m2=p["m1"], l2=p["l1"],
                lc2=p["l1"] - p["lc1"], I2=p["I1"])


def _frame(p, grip):
    """A robot in robot.json's terms seen from the gripper that holds: gripper a is robot.json's link 1."""
    return _swap(p) if grip == "b" else p


def robot_found(s, belief):
    """What the firmware found out (SIL summary firmware_estimates) beside the robot the SIL simulated, the
    firmware's belief and the model it flew: base parameters and friction as the identification solved them, in
    the frame of the gripper that held while it was solved; jaw times; IMU offset. None before any solve."""
    est = s.get("firmware_estimates") or {}
    ident, plant = est.get("identified") or {}, s.get("plant") or {}
    if not ident or not plant or not ident.get("rows"):
        return None
    grip = ident.get("holding", "a")
    truth = _base(_frame(plant, grip))
    keys = ("m1", "l1", "lc1", "I1", "m2", "l2", "lc2", "I2")
    bel_p = {k: getattr(belief, k) for k in keys}
    bel = _base(_frame(bel_p, grip))
    flown = est.get("flown") or {}
    fl = None
    if flown and all(k in flown for k in ("m1", "lc1", "I1", "m2", "lc2", "I2")):
        # the flown model is in the frame of the gripper that held at the end: its lengths are the belief's
        fp = dict(_frame(bel_p, flown.get("holding", "a")), **{k: flown[k] for k in ("m1", "lc1", "I1", "m2",
                                                                                      "lc2", "I2")})
        fl = _base(fp if flown.get("holding", "a") == grip else _swap(fp))
    rows = [{"name": k, "belief": bel[k], "identified": ident.get(k), "flown": None if fl is None else fl[k],
             "plant": truth[k]} for k in ("A", "C", "P", "Q")]
    rows += [{"name": k, "belief": 0.0, "identified": ident.get(k), "flown": flown.get(k), "plant": plant.get(k)}
             for k in ("shoulder_viscous", "shoulder_coulomb")]
    rows += [{"name": "bar_viscous", "belief": 0.0, "identified": ident.get("bar_viscous"), "flown": 0.0,
              "plant": plant.get("bar_viscous")}]
    jaw = lambda g: est.get(f"jaw_time_{g}_s") if (est.get(f"jaw_time_{g}_s") or 0) > 0 else None  # noqa: E731
    rows += [{"name": f"jaw_time_{g}_s", "belief": belief.grip_close_s, "identified": jaw(g),
              "flown": jaw(g) if jaw(g) is not None else belief.grip_close_s, "plant": plant.get("grip_close_s")}
             for g in ("a", "b")]
    rows += [{"name": "imu_bias_rad", "belief": 0.0, "identified": est.get("imu_bias_rad"),
              "flown": est.get("imu_bias_rad"), "plant": plant.get("imu_bias_rad")}]
    return {"frame": f"gripper {grip}", "rows": ident.get("rows"), "trusted": ident.get("trusted"),
            "resid_rel": ident.get("resid_rel"), "se_rel": ident.get("se_rel"), "applied": ident.get("applied"),
            "values": rows}


def robot_markdown(rb):
    if not rb:
        return []
    trusted = {True: "trusted", False: "not trusted"}.get(rb.get("trusted"), "trust not reported")
    out = ["", f"The robot the firmware found (its last identification on the bar, frame of {rb['frame']}: "
           f"{rb['rows']} rows, residual {_fmt(rb['resid_rel'], '{:.4f}')}, standard error "
           f"{_fmt(rb['se_rel'], '{:.4f}')}, {trusted}; "
           f"{'applied: the firmware flies it' if rb['applied'] else 'not applied: the firmware flies its belief'}"
           "), beside robot.json, the model the firmware flew at the end and the robot the SIL simulated "
           "(friction flown: the identified shoulder friction it compensates; jaws, IMU: measured on the robot):", "",
           "| quantity | robot.json | found | flown | simulated |", "|---|---|---|---|---|"]
    for v in rb["values"]:
        out.append(f"| {v['name']} | {_fmt(v['belief'], '{:.4f}')} | {_fmt(v['identified'], '{:.4f}')} | "
                   f"{_fmt(v.get('flown'), '{:.4f}')} | {_fmt(v['plant'], '{:.4f}')} |")
    return out


# ---------------------------------------------------------------------------------------------------- figures
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _phase_spans(log):
    """[(t0, t1, phase name)] of runs of the same phase."""
    ph = log["phase"].astype(int)
    cut = np.flatnonzero(np.diff(ph)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [ph.size]]) - 1
    return [(log["t"][a], log["t"][b], sil.PHASES[ph[a]] if 0 <= ph[a] < len(sil.PHASES) else "?")
            for a, b in zip(starts, ends)]


def fig_course(path, course, rows, log, robot):
    """The whole course, the robot drawn along its path (snapshots in flight, as in the paper's Fig. 7)."""
    plt = _plt()
    bars = np.array(course.bars)
    span = bars[:, 0].max() - bars[:, 0].min() + 4.0
    y0, y1 = bars[:, 1].min() - 2.6, bars[:, 1].max() + 2.0   # hanging below the lowest bar, flights above
    w = min(18.0, 3.0 + span * 0.42)
    fig, ax = plt.subplots(figsize=(w, 1.5 + (w - 0.8) * (y1 - y0) / span))
    if log is not None:
        sx, sy = shoulder(log, robot)
        ax.plot(log["com_x"], log["com_y"], "-", color="0.6", lw=0.8, label="CoM path")
        for r in rows:
            a = r.get("achieved")
            if not a or a.get("t_release") is None:
                continue
            t0 = a["t_release"]
            t1 = a["t_catch"] if a.get("t_catch") is not None else t0 + (a.get("flight_time_s") or 1.0)
            ts = np.linspace(t0, t1, 9)
            for q, t in enumerate(ts):
                k = _at(log, t)
                alpha = 0.3 + 0.7 * q / (len(ts) - 1)
                ax.plot([log["tip_a_x"][k], sx[k]], [log["tip_a_y"][k], sy[k]], "-", color="tab:blue", lw=2.2,
                        alpha=alpha, solid_capstyle="round")
                ax.plot([sx[k], log["tip_b_x"][k]], [sy[k], log["tip_b_y"][k]], "-", color="tab:orange", lw=2.2,
                        alpha=alpha, solid_capstyle="round")
                ax.plot(log["com_x"][k], log["com_y"][k], "k.", ms=3)
        k = log["t"].size - 1
        ax.plot([log["tip_a_x"][k], sx[k], log["tip_b_x"][k]], [log["tip_a_y"][k], sy[k], log["tip_b_y"][k]],
                "-", color="k", lw=2.5, label="robot at the end")
    ax.plot(bars[:, 0], bars[:, 1], "ks", ms=8, label="bars", zorder=5)
    for j, (x, y) in enumerate(course.bars):
        ax.annotate(str(j), (x, y), textcoords="offset points", xytext=(0, 7), ha="center", fontsize=8)
    for r in rows:
        if r["status"] != "caught":
            x, y = course.bars[r["to_bar"]]
            ax.plot(x, y, "rx", ms=14, mew=2.5, zorder=6)
            ax.annotate(f"leap {r['leap']}: {r['status']}", (x, y), textcoords="offset points", xytext=(0, -18),
                        ha="center", color="r", fontsize=8)
    ax.plot([], [], "-", color="tab:blue", lw=2.2, label="link a")
    ax.plot([], [], "-", color="tab:orange", lw=2.2, label="link b")
    ax.set_aspect("equal")
    ax.set_xlim(bars[:, 0].min() - 2, bars[:, 0].max() + 2)
    ax.set_ylim(y0, y1)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    caught = sum(r["status"] == "caught" for r in rows)
    ax.set_title(f"Course {course.name}: {caught}/{len(rows)} leaps caught (robot drawn every 1/8 of each flight)")
    ax.legend(loc="lower left", fontsize=7, ncol=5)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _shade(ax, spans):
    for t0, t1, ph in spans:
        c = PHASE_COLOURS.get(ph)
        if c:
            ax.axvspan(t0, t1, color=c, lw=0)


def fig_states(path, rows, log):
    """theta1, theta2, dtheta1, dtheta2 against time (model frame of the holding gripper), phases shaded, the
    planned take-off state marked at each release (as in the paper's Fig. 8)."""
    plt = _plt()
    spans = _phase_spans(log)
    fig, axs = plt.subplots(4, 1, figsize=(12, 8.5), sharex=True)
    for ax, (col, label, ik) in zip(axs, (("theta1", "theta1 (rad, to +-pi)", 0), ("theta2", "theta2 (rad)", 1),
                                          ("dtheta1", "dtheta1 (rad/s)", 2), ("dtheta2", "dtheta2 (rad/s)", 3))):
        _shade(ax, spans)
        y = log[col]
        if col == "theta1":   # whole turns (somersaults, circles round a bar) accumulate: show it as the plan does
            y = np.mod(y + np.pi, 2 * np.pi) - np.pi
            y = np.where(np.abs(np.diff(y, prepend=y[0])) > np.pi, np.nan, y)
        ax.plot(log["t"], y, "-", lw=0.8, color="k")
        for r in rows:
            p, a = r.get("planned"), r.get("achieved")
            if p and a and a.get("t_release") is not None:
                ax.plot(a["t_release"], p["release"][ik], "o", mfc="none", mec="r", ms=7)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axs[0].plot([], [], "o", mfc="none", mec="r", label="planned take-off state")
    for ph, c in PHASE_COLOURS.items():
        axs[0].fill_between([], [], color=c, label=ph)
    axs[0].legend(loc="upper left", fontsize=7, ncol=6)
    axs[-1].set_xlabel("t (s, simulated)")
    fig.suptitle("State variables against time (the holding gripper's model frame)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_energy_torque(path, rows, log, robot):
    plt = _plt()
    spans = _phase_spans(log)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(12, 6), sharex=True)
    _shade(ax1, spans)
    air = log["holding"] < 0
    e = np.where(air, np.nan, log["energy"])
    ax1.plot(log["t"], e, "k-", lw=0.9, label="energy above hanging at rest (on a bar)")
    for r in rows:
        p, a = r.get("planned"), r.get("achieved")
        if p and a and a.get("t_arm") is not None:
            t1 = a["t_release"] if a.get("t_release") is not None else log["t"][-1]
            ax1.plot([a["t_arm"], t1], [p["e_pump"]] * 2, "r--", lw=1)
    ax1.plot([], [], "r--", label="planned pump energy e_pump")
    ax1.set_ylabel("energy (J)")
    ax1.legend(loc="upper left", fontsize=8)
    ax1.grid(True, alpha=0.3)
    _shade(ax2, spans)
    ax2.plot(log["t"], log["tau"], "-", lw=0.7, color="tab:blue", label="applied")
    ax2.plot(log["t"], log["tau_cmd"], "-", lw=0.5, color="tab:orange", alpha=0.6, label="commanded")
    for v in (-robot.tau_max, robot.tau_max):
        ax2.axhline(v, color="r", ls=":", lw=1)
    ax2.set_ylabel("shoulder torque (N m)")
    ax2.set_xlabel("t (s, simulated)")
    ax2.legend(loc="upper left", fontsize=8)
    ax2.grid(True, alpha=0.3)
    fig.suptitle("Energy and shoulder torque (phases shaded as in states.png; red dotted: the torque limit)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------------- the folder
def write(out, course, plans, plan_failure, res, animation=True):
    """Writes the report into out (the SIL's log and summary and the CAN log are already there); returns the
    summary dict (also summary.json)."""
    out = Path(out)
    robot = load()
    sp = out / "sil_summary.json"
    s = json.loads(sp.read_text()) if sp.exists() and sp.stat().st_size else None
    log = read_log(out / "sil_log.csv")
    rows = leap_timing(leap_rows(course, plans, plan_failure, res, s, log), log)
    metrics = course_metrics(course, rows, log)
    line, all_caught, bad = result_line(rows, s)
    summ = {"course": course.name, "bars": [list(b) for b in course.bars], "result": line,
            "all_caught": all_caught, "leaps_total": len(rows),
            "leaps_caught": sum(r["status"] == "caught" for r in rows),
            "stopped": None if bad is None else {"leap": bad["leap"], "status": bad["status"], "reason": bad["reason"]},
            "holding_bar": (s or {}).get("holding_bar"), "phase_at_end": (s or {}).get("phase_at_end"),
            "sil_stop_reason": (s or {}).get("stop_reason"), "sil_exit": res.get("sil_exit"),
            "bus": res.get("bus"), "realtime": res.get("realtime"), "dwell_s": res.get("dwell"),
            "sim_time_s": (s or {}).get("sim_time_s"),
            "timing": {"plan_s": round(res.get("plan_s", 0.0), 2), "fly_s": round(res.get("wall_fly_s", 0.0), 2)},
            "downloads_ms": [round(v, 1) for v in res.get("download_ms", [])],
            "metrics": metrics, "events": res.get("events", []), "leaps": rows}
    if s is not None:
        summ["robot"] = robot_found(s, robot)
    if s is None:
        summ["note"] = "the SIL wrote no summary (it was stopped early): " + (res.get("sil_stderr") or "").strip()
    if log is not None:
        log = window(log, rows)
        fig_course(out / "course.png", course, rows, log, robot)
        fig_states(out / "states.png", rows, log)
        fig_energy_torque(out / "energy_torque.png", rows, log, robot)
        if animation:
            from ricochet.report import animate
            animate.write_gif(out / "traverse.gif", course, log, robot, n_leaps=len(rows))
    else:
        fig_course(out / "course.png", course, rows, None, robot)
    summ["files"] = [f for f in FILES if (out / f).exists()] + ["summary.json", "summary.md"]
    summ["files"] = list(dict.fromkeys(summ["files"]))
    if any((out / "plans").glob("leap*.bin")):
        summ["files"].append("plans/")
    (out / "summary.json").write_text(json.dumps(summ, indent=1) + "\n")
    (out / "summary.md").write_text(markdown(summ))
    return summ
