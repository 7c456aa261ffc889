"""The landing with a target (docs/control.md, "Catch and landing"), through the real path: `ricochet traverse`
plans the course, downloads and arms each plan over CAN at the catch, the SIL flies it.

The course is the first three leaps of the random course R101 (docs/course.md): leaps 1 and 2 catch with 42-52 J,
above e_wrap (29.4 J, a landing) and 14-24 J above the next leap's e_pump (26.5-28.8 J). Before this change the
landing took the swing to 0.9 e_wrap or below (its last fold: 39.6 -> 20.4 J in 0.15 s), waited 0.6 s and the
pump then missed the first back extreme: 6.63 s and 6.28 s from the catch to the next release (firmware at
0d43074, `ricochet traverse --course R101`). Now the landing hands straight to the next leap's pump as soon as
the swing is one the pump can take (below the target with the arm out of a fold, or below e_pump), and the pump
takes off at the first back extreme.

What is asserted is physics, not tuned figures: the landing ends no further below e_pump than two ticks of the
landing's largest power take (its torque budget, 0.875 tau_max, times the rate limit, times the tick: the
firmware tests this tick's energy, and the torque it commands acts over the next tick; mid-fold, at 18 rad/s,
the random courses' landings ended 0.9-1.1 J below e_pump) and no
higher than the pump's ceiling (0.99 of the constraint's over-the-bar energy); no back extreme of the swing
passes between the landing's end and the take-off (each would cost a swing's period); the take-off starts within
the pump's tolerance of e_pump and releases without stalling."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from ricochet.params import load  # noqa: E402
from ricochet.plan import model as rm  # noqa: E402
from ricochet.sim import sil  # noqa: E402

R = load()
BARS = [(0.0, 0.0), (7.16, 0.41), (12.63, 0.27), (15.40, 0.27)]   # R101's first three leaps (rounded)
PUMP, TAKEOFF, FLIGHT, SWING = 1, 2, 3, 5
PERIOD = 1e-3
LAND_BUDGET = 0.875 * R.tau_max                                   # rc_land_cfg_default: s_max + d_max


def barrier(robot, k, b):
    """The least energy that carries a swing on theta2 = k theta1 + b over the bar (rc_swing_barrier)."""
    e0 = rm.energy_rest(robot)
    sides = []
    for d in (1.0, -1.0):
        th = d * np.linspace(0.0, math.pi, 2001)
        sides.append(float(np.max(rm.energy(robot, th, k * th + b, 0.0 * th, 0.0 * th) - e0)))
    return min(sides)


def p1_about_bar(robot, th2, dth1, dth2):
    """The angular momentum about the bar, d11 theta1' + d12 theta2' (its rate is the gravity torque alone, so the
    plant's is smooth through the shoulder's flips)."""
    c = np.cos(th2)
    d11 = robot.I1 + robot.I2 + robot.m1 * robot.lc1 ** 2 + robot.m2 * (robot.l1 ** 2 + robot.lc2 ** 2
                                                                       + 2 * robot.l1 * robot.lc2 * c)
    d12 = robot.I2 + robot.m2 * (robot.lc2 ** 2 + robot.l1 * robot.lc2 * c)
    return d11 * dth1 + d12 * dth2


@pytest.fixture(scope="module")
def flown(tmp_path_factory, sil_bin):
    tmp = tmp_path_factory.mktemp("landing")
    course = tmp / "course.json"
    sil.write_course(sil.Course("R101-3", BARS), course)
    rep = tmp / "report"
    p = subprocess.run([sys.executable, "-m", "ricochet", "traverse", "--course", str(course), "--report", str(rep),
                        "--no-animation", "--quiet", "--no-catch-band"],   # the catches above e_wrap land first
                       capture_output=True, text=True, cwd=REPO, timeout=900,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": "/usr/bin:/bin",
                            **({"RICOCHET_SIL": str(sil.SIL_BIN)} if "RICOCHET_SIL" in os.environ else {})})
    assert p.returncode == 0, p.stdout + p.stderr
    s = json.loads((rep / "summary.json").read_text())
    return s, sil.read_log(rep / "sil_log.csv")


def test_the_landing_stops_near_the_next_take_off(flown):
    s, L = flown
    assert s["all_caught"] and s["leaps_caught"] == len(BARS) - 1, s["result"]
    t = np.array(L["t"])
    ph = np.array(L["phase"]).astype(int)
    hold = np.array(L["holding"]).astype(int)
    e = np.array(L["energy"])
    th1, th2, w1, w2 = (np.array(L[k]) for k in ("theta1", "theta2", "dtheta1", "dtheta2"))
    landed = 0
    for i, (lp, nx) in enumerate(zip(s["leaps"], s["leaps"][1:])):
        tc, e_pump = lp["achieved"]["t_catch"], nx["planned"]["e_pump"]
        robot = R.swapped() if hold[np.searchsorted(t, tc + 0.01)] == 1 else R
        ew = float(rm.energy(robot, math.pi, math.pi, 0.0, 0.0) - rm.energy_rest(robot))   # e_wrap = V(pi, pi)
        bar = barrier(robot, 0.5, 0.0)                        # the planner's constraint, k = 0.5, b = 0
        k0 = int(np.searchsorted(t, tc + 0.003))             # past the impact's own ticks (test_catch_sil.py)
        e_caught = float(e[k0])
        kh = k0 + int(np.flatnonzero(ph[k0:] == PUMP)[0])     # the landing's end: SWING -> PUMP
        kt = kh + int(np.flatnonzero(ph[kh:] == TAKEOFF)[0])
        kr = kh + int(np.flatnonzero(ph[kh:] == FLIGHT)[0])
        assert np.all(ph[k0:kh] == SWING), f"leap {i + 2}: the phases between the catch and the pump"
        # from the take-off to the release no stall back to the pump (a stall costs a period)
        assert np.all(ph[kt:kr] == TAKEOFF), f"leap {i + 2}: the take-off stalled"
        # back extremes (p1 crossing zero upwards, link 1 behind the bar) after the landing's end, before the
        # take-off's own (the firmware's p1 is filtered: its crossing may lag the plant's by a few ticks)
        p1 = p1_about_bar(robot, th2[kh:kt], w1[kh:kt], w2[kh:kt])
        back = [j for j in range(1, len(p1)) if p1[j - 1] < 0.0 <= p1[j]
                and math.remainder(th1[kh + j], 2 * math.pi) < 0.0 and t[kt] - t[kh + j] > 0.1]
        e_h, on_bar = float(e[kh]), nx["achieved"]["t_release"] - tc
        print(f"leap {i + 1} caught with {e_caught:.1f} J (e_wrap {ew:.1f}, barrier {bar:.1f}); next e_pump "
              f"{e_pump:.1f} J: landing over after {t[kh] - tc:.2f} s at {e_h:.1f} J, take-off at "
              f"{t[kt] - tc:.2f} s with {e[kt]:.2f} J, release {on_bar:.2f} s after the catch; back extremes "
              f"missed: {len(back)}")
        if not e_caught > max(ew, e_pump + 3.0):
            continue
        landed += 1
        # the landing stops near the next take-off's energy: not below it by more than two ticks of its largest
        # power, not above what the pump can take without going over the bar
        assert e_h >= e_pump - 2 * LAND_BUDGET * R.rate_max * PERIOD, (e_h, e_pump)
        assert e_h <= 0.99 * bar, (e_h, bar)
        # ... and the pump takes off at the first back extreme after it, at e_pump (its tolerance is 0.15 J on the
        # firmware's estimate)
        assert not back, f"leap {i + 2}: {len(back)} back extreme(s) passed at {[round(t[kh + j], 3) for j in back]}"
        assert abs(float(e[kt]) - e_pump) < 0.5, (float(e[kt]), e_pump)
        # the shoulder's limits held through the landing and the pump
        assert np.max(np.abs(np.array(L["tau"])[k0:kr])) <= R.tau_max + 1e-6
        assert np.max(np.abs(w2[k0:kr])) <= R.rate_max
    assert landed >= 1, "no catch on this course left more than the next leap needs: the test tests nothing"
