"""The catch impact prediction (ricochet.plan.catch) against the ODE SIL: each leap planned, flown from rest through
the firmware, and the swing energy on bar B just after the catch compared with what the plan predicts.

The SIL's energy just after the impact comes from its per-tick log: the tick of the catch and the one after it
still carry the impact (the measured energy falls from the flight's level over those two ticks: 74 -> 63 -> 48 J
at d = 8, h = 0.5); from the second tick on it is smooth (the landing's torque work), so a line through ticks
2..12 after the catch, taken back to the catch tick, is the energy the impact left. The summary's
energy_after_catch is the peak over the first second after the catch and so includes the impact's ticks: it is
an upper bound, not the impact's result. Tolerances: what was measured over 12 gaps (docs/takeoff.md, 'The
catch')."""
import numpy as np
import pytest

from ricochet.cli.fly import fly
from ricochet.params import load
from ricochet.plan import catch
from ricochet.sim import sil

R = load()
GAPS = [(2.5, 0.5), (4.0, 0.0), (5.0, 0.0), (6.0, 0.0), (8.0, 0.5)]


def sil_energy_after_impact(log):
    """(index of the catch tick, the pre-catch flying state, energy on bar B just after the impact) from a log."""
    L = sil.read_log(log)
    t, hold, e = np.array(L["t"]), np.array(L["holding"]), np.array(L["energy"])
    caught = np.flatnonzero((hold == 1) & (np.array(L["on_bar_b"]) == 1))
    assert len(caught), "the log has no catch of bar B by gripper 2"
    kc = int(caught[0])
    fit = np.polyfit(t[kc + 2:kc + 13] - t[kc], e[kc + 2:kc + 13], 1)
    pre = [L[k][kc - 1] for k in ("theta1", "theta2", "dtheta1", "dtheta2", "vcom_x", "vcom_y")]
    post = [L[k][kc + 2] for k in ("theta1", "theta2", "dtheta1", "dtheta2")]
    return kc, pre, post, float(np.polyval(fit, 0.0))


@pytest.mark.parametrize("d,h", GAPS)
def test_the_predicted_swing_after_the_catch_is_the_sils(d, h, sil_bin, tmp_path):
    log = tmp_path / "log.csv"
    plan, r = fly(d, h, log=log, settle=1.0, duration=60.0)
    leap = r.summary["leaps"][0]
    assert leap["caught"], leap["outcome"]
    kc, pre, post, e_sil = sil_energy_after_impact(log)
    # from the plan alone (its flight's end, before any of it is flown): within 5 % + 0.3 J (measured: 2.5 J at
    # d = 5, h = 0, where the in-flight correction moved theta2 at the catch by 0.18 rad; median 0.4 J)
    c = catch.after_plan(R, plan)
    assert abs(c.energy - e_sil) <= 0.05 * e_sil + 0.3, (c.energy, e_sil)
    # the impact alone, from the SIL's flying state one tick before the catch: within 2 % + 0.2 J (measured 0.7 J)
    ci = catch.impact(R, *pre)
    assert abs(ci.energy - e_sil) <= 0.02 * e_sil + 0.2, (ci.energy, e_sil)
    # the state in bar B's frame: the posture (angles mod 2 pi, two ticks on) and the rates, which the landing's
    # torque has had two ticks to move (measured <= 0.8 rad/s)
    assert abs(np.angle(np.exp(1j * (post[0] - ci.theta1)))) < 0.05 and abs(post[1] - ci.theta2) < 0.05
    assert abs(post[2] - ci.dtheta1) < 1.0 and abs(post[3] - ci.dtheta2) < 1.0
    # the summary's figure is the first second's peak, which the impact's own ticks are part of
    assert leap["energy_after_catch"] >= e_sil - 0.05


def test_a_course_planned_leap_by_leap_from_each_catch_flies(sil_bin, tmp_path):
    # the continuous ricochet: three leaps, each after the first planned from the swing level the previous plan's
    # catch leaves (catch.pump_start_level of catch.after_plan), flown as one course through the firmware
    from ricochet.plan.takeoff import encode_container, plan_takeoff
    gaps = [(4.3, 0.2), (6.1, -0.3), (3.2, 0.4)]
    bars = [(0.0, 0.0)]
    for d, h in gaps:
        bars.append((bars[-1][0] + d, bars[-1][1] + h))
    e, files = None, []
    for i, (d, h) in enumerate(gaps):
        p = plan_takeoff(d, h, robot=R, e_start=e)
        assert p.robust and (e is None or p.e_start == e)
        f = tmp_path / f"leap{i}.bin"
        f.write_bytes(encode_container(p.fields(), plan_id=i + 1))
        files.append(f)
        e = catch.pump_start_level(R, catch.after_plan(R, p))
    r = sil.run(plans=files, course=sil.Course("chain", bars), settle=3.0, duration=200.0)
    s = r.summary
    assert s["leaps_attempted"] == 3 and s["leaps_caught"] == 3, s["leaps"]
    for leap in s["leaps"]:
        assert leap["caught"] and leap["stable"] and leap["miss_mm"] <= 20.0, leap


@pytest.mark.parametrize("d,h,latency", [(6.5, 0.0, None), (7.5, 0.0, None), (8.0, 0.0, None), (8.0, 0.5, 0.002)])
def test_no_torque_until_the_rates_after_the_impact_are_known(d, h, latency, sil_bin, tmp_path):
    """The catch tick's sample straddles the impact: the landing law, fed its rates, answered with a full-scale tick
    of the wrong sign (+40 N m, then -16 N m) on the long leaps. Until a sample from after the impact arrives
    (sample age included) the firmware commands nothing; then the landing law, within its own budget."""
    log = tmp_path / "log.csv"
    plan, r = fly(d, h, log=log, settle=1.0, duration=60.0, latency=latency)
    leap = r.summary["leaps"][0]
    assert leap["caught"] and leap["stable"], leap["outcome"]
    L = sil.read_log(log)
    kc = int(np.flatnonzero((np.array(L["holding"]) == 1) & (np.array(L["on_bar_b"]) == 1))[0])
    tau = np.array(L["tau_cmd"][kc - 1:kc + 30])
    held = 2 + int((latency or 0.0) / 1e-3)
    # the log's row carries the command the row's tick answered with, a tick or two after the plant shows the catch
    first = int(np.flatnonzero(tau == 0.0)[0])
    assert first <= 3 and np.all(tau[first:first + held] == 0.0), tau[:8]
    assert np.max(np.abs(tau[first + held:])) <= 0.875 * R.tau_max + 1e-6, tau
