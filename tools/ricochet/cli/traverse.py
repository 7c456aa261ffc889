"""`ricochet traverse --course FILE [--bus SPEC] [--report DIR]`: fly a course of bars leap after leap over CAN, and
write a report (docs/demo.md).

1. Plans every leap of the course (ricochet.plan.takeoff, two processes). Planning stops at the first leap that cannot
   be planned: the robot then flies only the leaps before it and stays hanging on that leap's bar.
2. Starts the SIL on the bus (default: its embedded socketcand endpoint on 127.0.0.1, a free port) on the course
   it can fly, and a second client beside the commanding one that records every frame of the bus (the CAN log).
3. Follows the robot's telemetry. Plan i is downloaded (ISO-TP) once plan i - 1 is armed and the robot is in a
   phase that accepts a download (the firmware keeps the armed plan in the other slot), and armed as soon as the
   robot has caught bar i (after --dwell s of swing on it, 0 by default): each landing swing is the next take-off,
   without coming to rest.
4. When the SIL ends (course done, a miss, a fault) writes the report (ricochet.report.traverse) and prints where it
   is and the one-line result. Exit status: 0 every leap of the course caught; 1 a leap not planned, refused, missed
   or not flown; 2 bad arguments or course; 5 the bus or the SIL failed.
"""
import math
import os
import queue
import signal
import socket
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ricochet.can import bus as busmod
from ricochet.sim import sil

DEFAULT_COURSE = sil.COURSES / "default.json"
# Pacing of the SIL on the bus (simulated seconds per wall second). The robot's protocol clocks run on its own time
# (ISO-TP N_Cr 1 s: 50 ms of wall time at 20x), the host's on the wall (answers within 2 s), so any pace works for
# the protocol; what limits it is the telemetry, 320 frames per simulated second (6400 frames/s at 20x), that two
# Python clients (the commander and the CAN log) must read on a 2-core machine beside the SIL (docs/demo.md).
DEFAULT_REALTIME = 20.0
# Swing on a newly caught bar before the next leap is armed: none. Plan i + 1 is downloaded while the robot pumps
# for leap i and armed at the first Status frame that shows the robot swinging on bar i + 1 (a few ms after the
# catch), so the firmware starts the leap as soon as its landing allows (firmware/src/phase.c, HANG/SWING: a plan
# armed during a landing starts once the landing and its handover blend, 2 x 0.3 s, are over; after a catch below
# the wrap energy, at once). --dwell waits that long on the bar first (docs/demo.md has the measurements).
DEFAULT_DWELL = 0.0
PLAN_ID_BASE = 0x7A000000   # plan ids: base + leap number (1-based), distinct per leap, same on every run
REPLAN_ID = 0x1000          # ... plus this for a leap planned again for the identified robot
REFUSED_ID = 0x2000         # ... or this for one planned again, lower, after the robot refused it (ERR_RANGE)
ARM_NEXT_WAIT_S = 0.25      # wall seconds an ARM_NEXT waits for its answer before it is asked again
QUEUED_WAIT_S = 0.3         # robot seconds after a catch before a plan queued for it and not shown armed counts as
#                             refused there (the robot arms it on the catch's tick if it can fly it; else an ARM
#                             gets the reason, e.g. ERR_RANGE for the mass the flight measured)
# A plan the robot refuses to arm (ERR_RANGE: its model, with the mass its flight measured, puts the plan's pump
# target above 0.97 of going over the bar, phase.c E_CAP_FRAC; the planner keeps 0.95 of the belief's barrier,
# Margins.energy_frac) is made again below this fraction of the barrier: room for a barrier 5 % lower than the
# belief's (a mass measured 2 % low lowers the swapped frame's by about 3 %)
REFUSED_ENERGY_FRAC = 0.92
STALL_S = 15.0              # wall seconds without a frame from the robot: the SIL or the bus is stuck
EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_BUS = 0, 1, 2, 5
# the robot's answers that mean a frame of the download was lost on the way (ISO-TP sequence broken, the
# transfer timed out, a CRC spoiled), or that a download made again cut short the check of the one before it
# (ERR_BUSY: a plan queued for the next bar is checked at its catch, and a first leap that pumps 10 s for its
# identification kept that past the 2 s this side waits at 5x real time), not that the plan is bad: the download is
# made again
TRANSPORT_REASONS = ("ERR_SEQUENCE", "ERR_TIMEOUT", "ERR_CRC", "ERR_LENGTH", "ERR_BUSY")
DEFER_ROBOT_S = 20.0       # robot seconds from a download during a leap to its catch at most (a first pump that waits
#                            ID_WAIT_MAX, 8 s, for its identification, a take-off and a flight: about 14 s)
TRANSPORT_RETRY_S = 30.0  # wall seconds a plan's download (or arm) is made again after lost frames: the robot keeps
#                          swinging on its bar meanwhile. At the realistic profile's 1 % loss each way a 1108 B
#                          download (~170 frames) gets through 18 % of the time; the 10 tries allowed before failed
#                          a plan in 4 of 25 realistic traverses of the default course (ERR_SEQUENCE)
PHASES = sil.PHASES
FAULTS = ("NONE", "MISSED_CATCH", "NO_PLAN", "SENSOR", "SATURATION", "OVERRUN")


def add_arguments(p):
    p.add_argument("--course", default=str(DEFAULT_COURSE),
                   help="course file (docs/course.md) or a shipped course's name (default: sil/courses/default.json)")
    p.add_argument("--bus", help="bus spec for the SIL and the tools (default: the SIL's embedded socketcand "
                                 "endpoint on 127.0.0.1 at a free port; or socketcan:vcan0)")
    p.add_argument("--report", default="report", metavar="DIR", help="report folder (default report/)")
    p.add_argument("--realtime", type=float, default=DEFAULT_REALTIME,
                   help=f"pace the SIL at this many simulated seconds per wall second (default {DEFAULT_REALTIME:g})")
    p.add_argument("--dwell", type=float, default=DEFAULT_DWELL, help="swing on a newly caught bar before the next "
                   f"leap is armed, s of robot time (default {DEFAULT_DWELL:g}: armed at the catch)")
    p.add_argument("--settle", type=float, default=3.0, help="swing watched after the last catch, s (default 3)")
    sil.add_plant_arguments(p)
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="planner processes with --no-chain (default 2)")
    p.add_argument("--no-chain", action="store_true",
                   help="plan each leap alone, not from the swing the previous catch leaves")
    p.add_argument("--no-ricochet", action="store_true",
                   help="take every leap off from a back extreme, none on the way from the swing a catch leaves")
    p.add_argument("--no-catch-band", dest="catch_band", action="store_false",
                   help="plan each catch without asking it to leave the swing the next leap takes off on (by default "
                        "every catch but the last is asked to stay below e_wrap, swinging forwards, the arm nearly "
                        "still, where the planner can keep that: ricochet.plan.catch.band_before; docs/control.md, "
                        "'The catch band')")
    p.add_argument("--replan", action="store_true",
                   help="once the firmware flies its identified robot, plan each later leap again for it before "
                        "arming it (a plan it refuses for that robot is planned again either way)")
    p.add_argument("--no-animation", action="store_true", help="skip the animated GIF")
    p.add_argument("--quiet", action="store_true", help="no progress display, only the result")


# ---------------------------------------------------------------------------------------------------- planning
def _plan_one(job):
    """Runs in a planner process: (index, plan or None, container bytes or None, reason, seconds). job = (index, d,
    h[, e_start[, start[, band]]]): e_start the swing level the leap's pump starts from; start the state the previous
    catch leaves, moving forwards, for a take-off on the way (ricochet.plan.ricochet; seeded from the warm-start
    table; its fallback, from a back extreme on the same table, is the firmware's own), or None; band the catch
    band for the leap after it (ricochet.plan.catch.band_before), or None: kept where the plan can keep it from the
    warm-start table's banded plans, not asked where the table has none (takeoff.band_out_of_reach), never with
    the multi-start search (over 90 chained leaps of 16 courses: kept in 48 of 74, a median 0.11-0.13 s a leap,
    1.7-1.8 times the median without the band; docs/control.md, 'The catch band'). On the way first, from e_start
    when there is none; on the way without the multi-start search either (search=False: over 128 chained leaps it
    found 3 plans in 40 searches, for 28 s)."""
    i, d, h = job[:3]
    e_start, start, band = (tuple(job[3:]) + (None, None, None))[:3]
    from ricochet.can.container import ContainerError
    from ricochet.params import load
    from ricochet.plan.takeoff import InfeasibleCourse, encode_container, plan_takeoff
    from ricochet.plan.ricochet import plan_ricochet
    t0 = time.perf_counter()
    robot = load()
    plan, blob, reason = None, None, None
    for on_the_way in ((True, False) if start is not None else (False,)):
        # a plan outside the container's ranges (e.g. one more somersault than theta1f may hold) is none: with
        # the band, the same kind without it
        for bd in ((band, None) if band is not None else (None,)):
            try:
                if on_the_way:
                    plan = plan_ricochet(d, h, start, robot=robot, catch_band=bd, search=False,
                                         band_search=False)
                    plan.e_start = e_start
                else:
                    plan = plan_takeoff(d, h, robot=robot, e_start=e_start, catch_band=bd, band_search=False)
                blob = encode_container(plan.fields(), plan_id=PLAN_ID_BASE + i + 1)
                break
            except ContainerError as e:
                plan, reason = None, f"the plan does not fit the plan container: {e}"
            except (InfeasibleCourse, ValueError) as e:
                plan, reason = None, str(e)   # on the way: from a back extreme, a period more on this bar
                break
        if plan is not None:
            break
    if plan is None:
        return i, None, None, reason, time.perf_counter() - t0
    return i, plan.to_json(), blob, None, time.perf_counter() - t0


def _results(gaps, jobs):
    """The planner's results in course order, computed ahead by a process pool when there are cores for it."""
    jobs_list = [(i, d, h) for i, (d, h) in enumerate(gaps)]
    if jobs > 1 and len(gaps) > 1:
        try:
            ex = ProcessPoolExecutor(max_workers=min(jobs, len(gaps)))
        except OSError:   # no POSIX semaphores (e.g. a guest without /dev/shm): plan here, one after the other
            ex = None
        if ex is not None:
            with ex:
                futs = [ex.submit(_plan_one, j) for j in jobs_list]
                try:
                    for f in futs:
                        yield f.result()
                finally:
                    for f in futs:
                        f.cancel()
            return
    for j in jobs_list:
        yield _plan_one(j)


def _chained(gaps, ricochet=True, first=0, prev=None, catch_band=True):
    """The leaps planned one after the other, each from the swing the previous catch leaves (the landing swing is
    the next take-off): leap 1 from rest, leap i + 1 from ricochet.plan.catch's prediction of leap i's impact; with
    ricochet, a take-off on the way from that state when the catch leaves no landing to do (below e_wrap) and a
    swing forwards to take off on (flown from a back extreme instead, it releases the same, so the chain stands);
    with catch_band, every leap but the last asked to leave its catch in the band of the leap after it.
    first, prev: from leap `first` on, after the plan `prev` of the leap before it."""
    from ricochet.params import load
    from ricochet.plan import catch
    robot, e_start, start = load(), 0.0, None
    if prev is not None:
        e_start, start = _start_after(robot, prev, ricochet)
    for i in range(first, len(gaps)):
        d, h = gaps[i]
        band = catch.band_before(robot) if catch_band and i + 1 < len(gaps) else None
        res = _plan_one((i, d, h, e_start, start, band))
        yield res
        if res[1] is None:
            return
        e_start, start = _start_after(robot, res[1], ricochet)


def _start_after(robot, plan, ricochet=True):
    """What the next leap is planned from after this plan's catch: (the swing level its pump starts from, the state
    to take off on the way from, or None: a catch above e_wrap lands first, one not moving forwards has no swing to
    take off on, and ricochet=False asks for none)."""
    from ricochet.plan import catch
    from ricochet.plan.ricochet import MIN_START_RATE
    cs = catch.after_plan(robot, plan)
    go = ricochet and cs.energy < catch.wrap_energy(robot) and cs.dtheta1 >= MIN_START_RATE
    return catch.pump_start_level(robot, cs), cs.state() if go else None


def plan_course(course, jobs, say, chain=True, ricochet=True, first=0, prev=None, catch_band=True):
    """Plans the leaps in order of need; returns (plans, blobs, failure): the plans of the leaps before the first
    that cannot be planned, and failure = (index, reason) for that one (None when all were planned). chain: each
    leap planned for the swing level the previous one leaves (plan_takeoff's e_start), in order; else each alone
    (in parallel over `jobs` processes). first, prev: plan from leap `first` on, after plan `prev`. catch_band:
    each chained leap's catch asked to keep what the next needs (_chained)."""
    gaps = course.gaps()
    plans, blobs, failure = [], [], None
    results = _chained(gaps, ricochet, first, prev, catch_band) if chain else _results(gaps, jobs)
    for i, plan, blob, reason, dt in results:
        d, h = gaps[i]
        if plan is None:
            say(f"  leap {i + 1}/{len(gaps)} (d {d:g} m, h {h:+g} m): cannot be planned: {reason}")
            failure = (i, reason)
            results.close()   # the later leaps are not needed: the robot stops before this one
            break
        start = f" from {plan['e_start']:.1f} J" if plan.get("e_start") is not None else ""
        how = (f"take-off on the way from the catch (theta1 {plan['start'][0]:+.2f} rad, {plan['start'][2]:.2f} "
               f"rad/s; fallback pump to {plan['e_pump']:.1f} J)" if plan.get("start")
               else f"{plan['strategy']} take-off, pump{start} to {plan['e_pump']:.1f} J")
        kept = " (as the next leap asks)" if plan.get("catch_band") else ""
        say(f"  leap {i + 1}/{len(gaps)} (d {d:g} m, h {h:+g} m): {how}, flight {plan['tf']:.3f} s, peak "
            f"{plan['peak_torque']:.1f} N m, catch leaves {plan['catch_energy']:.1f} J{kept} ({dt:.1f} s)")
        plans.append(plan)
        blobs.append(blob)
    return plans, blobs, failure


# ---------------------------------------------------------------------------------------------------- the run
def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Progress:
    """The live line: leap i of N, phase, energy, robot time. One rewritten line on a terminal, a line per phase
    change otherwise."""

    def __init__(self, n, quiet):
        self.n, self.quiet = n, quiet
        self.tty = sys.stdout.isatty()
        self.last, self.key = 0.0, None

    def show(self, leap, phase, energy, t, force=False):
        if self.quiet:
            return
        text = f"  leap {min(leap + 1, self.n)}/{self.n}  {phase:7s}  E {energy:6.2f} J  t {t:6.1f} s"
        now = time.monotonic()
        if self.tty:
            if force or now - self.last > 0.1:
                sys.stdout.write("\r" + text + "   ")
                sys.stdout.flush()
                self.last = now
        elif (leap, phase) != self.key:
            print(text, flush=True)
        self.key = (leap, phase)

    def note(self, text):
        if self.quiet:
            return
        if self.tty:
            sys.stdout.write("\r" + " " * 60 + "\r")
        print(text, flush=True)

    def done(self):
        if self.tty and not self.quiet:
            sys.stdout.write("\n")


class Follower:
    """Watches the robot's frames and drives the plan downloads and arms, leap after leap."""

    def __init__(self, robot, blobs, dwell, progress, gaps=None, replan=False, plans=None, catch_band=True,
                 realtime=DEFAULT_REALTIME):
        self.robot, self.blobs, self.dwell, self.progress = robot, list(blobs), dwell, progress
        # how long a download waits for its answer: the robot checks a plan behind one queued for the next bar at
        # that bar's catch, up to DEFER_ROBOT_S of robot time away
        self.download_wait_s = max(2.0, DEFER_ROBOT_S / realtime)
        self.gaps, self.replan, self.catch_band = gaps, replan, catch_band
        self.plans = plans if plans is not None else [None] * len(self.blobs)   # the plans flown (the report's)
        self.t_armed = None          # robot time of the last arm
        self.t_bar = 0.0             # robot time the robot came to its present bar (leaps_done changed)
        self.ids = [PLAN_ID_BASE + i + 1 for i in range(len(blobs))]
        # the robot the firmware identified on bar 0 (TelIdent: A, C, P, Q, while its TelIdentFit says it flies
        # it): a plan made for the belief that it refuses for that robot is made again for it; with replan, every
        # later leap is, before it is armed (off by default: on the one robot measured it cost the catch, docs/demo.md)
        self.ident, self.ident_applied = None, False
        self.replanned = set()       # leaps planned again for the identified robot (--replan)
        self.refused = set()         # leaps planned again after the robot refused them (ERR_RANGE)
        self.phase, self.fault, self.leaps_done, self.armed_id = "HANG", 0, 0, 0
        self.energy, self.t_robot = 0.0, 0.0
        self.t_swing = None          # robot time the current SWING began
        self.loaded = 0              # plans downloaded and acknowledged
        self.armed = 0               # plans armed
        self.events = []             # (robot time, text): downloads, arms, phase changes
        self.failure = None          # (leap index, reason) when the robot refused a plan or an arm
        self.download_ms = []
        self.retries = {}            # (what, leap) -> wall time of its first transport failure (a lost frame)

    def _retry(self, i, what, e):
        """A lost frame spoils a download (ERR_SEQUENCE, ERR_TIMEOUT at the robot, or no answer here) or an arm
        (no answer): the robot kept its previous good state, so the same request is simply made again, for up to
        TRANSPORT_RETRY_S of wall time per plan and request. True when it will be retried."""
        t0 = self.retries.setdefault((what, i), time.monotonic())
        if time.monotonic() - t0 > TRANSPORT_RETRY_S:
            return False
        self._event(f"{what} {i + 1} again after a transport failure ({e})")
        return True

    def _event(self, text):
        self.events.append((round(self.t_robot, 3), text))

    def _replan(self, i, refused=False):
        """Plans leap i again and puts it in place of the one made before; False when there is nothing new to plan
        or no plan. Not refused (--replan): for the robot the firmware flies (the identified one, hanging from the
        gripper that holds bar i), once. Refused (the robot's ERR_RANGE: its own model puts the plan's pump target
        above REFUSED_ENERGY_FRAC of going over the bar; a mass measured in flight lowers that barrier): for the
        identified robot if there is one, else the belief, with the pump's target kept below REFUSED_ENERGY_FRAC
        of the barrier, once more."""
        have_ident = bool(self.ident_applied and self.ident)
        if not self.gaps or (not refused and (not have_ident or i in self.replanned)) \
                or (refused and i in self.refused):
            return False
        from ricochet.params import from_identified, load, swapped
        from ricochet.plan import catch
        from ricochet.plan.takeoff import InfeasibleCourse, Margins, encode_container, plan_takeoff
        t0 = time.perf_counter()
        whom = "the identified robot" if have_ident else "the belief"
        margins = Margins(energy_frac=REFUSED_ENERGY_FRAC) if refused else None
        try:
            r = from_identified(load(), *self.ident) if have_ident else load()
            r = swapped(r) if i % 2 else r
            d, h = self.gaps[i]
            band = catch.band_before(r) if self.catch_band and i + 1 < len(self.gaps) else None
            try:
                plan = plan_takeoff(d, h, robot=r, margins=margins, e_start=self.energy if i > 0 else None,
                                    catch_band=band, band_search=False)
            except InfeasibleCourse:
                if band is None:
                    raise
                plan = plan_takeoff(d, h, robot=r, margins=margins, e_start=self.energy if i > 0 else None)
        except (InfeasibleCourse, ValueError) as e:
            self._event(f"plan {i + 1}: no plan for {whom} ({e})")
            return False
        (self.refused if refused else self.replanned).add(i)
        self.ids[i] = PLAN_ID_BASE + (REFUSED_ID if refused else REPLAN_ID) + i + 1
        self.blobs[i] = encode_container(plan.fields(), plan_id=self.ids[i], robot=r)
        self._event(f"plan {i + 1} made again for {whom}" + (f", pump target {plan.e_pump:.1f} J below "
                    f"{REFUSED_ENERGY_FRAC:g} of going over the bar" if refused else "")
                    + f" ({time.perf_counter() - t0:.2f} s)")
        return True

    def on_frame(self, name, s):
        if name == "Status":
            ph = PHASES[s["phase"]] if s["phase"] < len(PHASES) else str(s["phase"])
            if ph != self.phase:
                self._event(f"phase {ph}" + (f" ({FAULTS[s['fault']]})" if s["fault"] else ""))
                j = s["leaps_done"]
                if self.phase == "TAKEOFF" and ph == "PUMP" and j < len(self.plans) and self.plans[j] \
                        and self.plans[j].get("start"):
                    # phase.c rico_fall_back: heading off its release, pumped for from a back extreme, same plan
                    # (the report's achieved.on_the_way says the same from the log)
                    self._event(f"plan {j + 1}: its take-off on the way flown from a back extreme instead")
                if ph == "SWING":
                    self.t_swing = self.t_robot
            self.phase, self.fault = ph, s["fault"]
            if s["leaps_done"] != self.leaps_done:
                self.t_bar = self.t_robot
            self.leaps_done, self.armed_id = s["leaps_done"], s["armed_plan_id"]
        elif name == "TelDrive":
            self.energy = s["energy"]
        elif name == "TelIdent" and self.leaps_done == 0:
            self.ident = (s["A"], s["C"], s["P"], s["Q"])
        elif name == "TelIdentFit" and self.leaps_done == 0:
            self.ident_applied = bool(s["applied"])
        elif name == "Heartbeat":
            self.t_robot = s["time_ms"] * 1e-3

    def step(self):
        """One look at the robot: download or arm the next plan when its moment has come."""
        from ricochet.can.protocol import CommandRefused, PlanRejected, ProtocolError
        if self.failure:
            return
        n = len(self.blobs)
        # a plan queued for this bar that the robot did not arm at the catch (it cannot fly it as it now knows
        # itself): armed again on the bar, where the refusal's reason comes back (and ERR_RANGE plans it again)
        j = self.leaps_done
        if (0 < j < n and self.armed > j and self.armed_id == 0 and self.phase in ("SWING", "HANG")
                and self.t_robot - self.t_bar > QUEUED_WAIT_S):
            self._event(f"plan {j + 1}: queued for bar {j}, not armed at its catch; armed on the bar")
            self.armed = j
        # an arm whose acknowledgement was lost: the robot's status shows the plan armed, or its leap flown (the
        # retried arm then met ERR_PHASE, and the traverse waited for an arm that had happened)
        while self.armed < self.loaded and (self.leaps_done > self.armed or self.armed_id == self.ids[self.armed]):
            self.armed += 1
            self._event(f"plan {self.armed} armed (the robot's status shows it; its acknowledgement was lost)")
        # download plan i once plan i - 1 is armed or queued for its bar (the firmware stores it beside the armed one;
        # while a plan queued for the next bar holds that slot it keeps the container unchecked until the catch, so
        # the transfer is done before the catch it waits for: at 20x real time it takes 0.2-1.2 s of robot time, a
        # take-off on the way and its flight about 1 s), not in flight (its ticks have no room for the frames)
        i = self.loaded
        if i < n and self.armed == i and self.leaps_done >= i - 2 \
                and self.phase != "FLIGHT":
            try:
                t0 = time.perf_counter()
                got = self.robot.send_plan(self.blobs[i], timeout=self.download_wait_s)
                self.download_ms.append((time.perf_counter() - t0) * 1e3)
                if got[0] != self.ids[i]:
                    raise ProtocolError(f"robot acknowledged plan {got[0]:#x}, sent {self.ids[i]:#x}")
                self.loaded += 1
                self._event(f"plan {i + 1} downloaded ({len(self.blobs[i])} B, CRC {got[1]:#010x}, "
                            f"{self.download_ms[-1]:.0f} ms)")
            except PlanRejected as e:
                if "ERR_PHASE" in str(e):   # the robot moved on to a take-off meanwhile: next swing
                    return
                if any(r in str(e) for r in TRANSPORT_REASONS) and self._retry(i, "download of plan", e):
                    return
                self.failure = (i, f"the robot rejected plan {i + 1}: {e}")
            except ProtocolError as e:
                if not self._retry(i, "download of plan", e):
                    self.failure = (i, f"download of plan {i + 1} failed: {e}")
            return
        # arm plan i during leap i - 1, queued for the bar it catches (the robot arms it at the catch: its swing is
        # the take-off), when there is no dwell
        i = self.armed
        if (0 < i < self.loaded and self.dwell == 0 and not self.replan and self.leaps_done == i - 1
                and self.phase in ("PUMP", "TAKEOFF", "FLIGHT", "CATCH") and self.armed_id == self.ids[i - 1]):
            try:
                # (a short wait: the answer comes within milliseconds, and a lost frame must not hold the host for
                # seconds of wall time, a minute of robot time at 20x; the next look asks again)
                self.robot.arm_next(self.ids[i], timeout=ARM_NEXT_WAIT_S)
                self.armed += 1
                self.t_armed = self.t_robot
                self._event(f"plan {i + 1} armed for bar {i} (at its catch)")
            except CommandRefused as e:
                if not any(r in str(e) for r in ("ERR_PHASE", "ERR_NO_PLAN")):
                    self.failure = (i, f"the robot refused to queue plan {i + 1}: {e}")
            except ProtocolError as e:
                if not self._retry(i, "arming of plan", e):
                    self.failure = (i, f"arming of plan {i + 1} failed: {e}")
            return
        # arm plan i on bar i, in a safe phase, after the dwell on a newly caught bar (a take-off on the way armed
        # after its catch is flown from a back extreme: the firmware pumps for it on the same table)
        if i < self.loaded and self.leaps_done == i and self.phase in ("HANG", "SWING"):
            settled = self.phase == "HANG" or (self.t_swing is not None and self.t_robot - self.t_swing >= self.dwell)
            if i > 0 and not settled:
                return
            if i > 0 and self.replan and self._replan(i):
                self.loaded = i   # the robot flies the identified model: this leap planned for it, downloaded, armed
                return
            try:
                self.robot.arm(self.ids[i], timeout=2.0)
                self.armed += 1
                self.t_armed = self.t_robot
                self._event(f"plan {i + 1} armed")
            except CommandRefused as e:
                if "ERR_PHASE" in str(e):
                    return
                if "ERR_RANGE" in str(e) and (self._replan(i) or self._replan(i, refused=True)):
                    self.loaded = i   # download the new plan, then arm it
                    return
                self.failure = (i, f"the robot refused to arm plan {i + 1}: {e}")
            except ProtocolError as e:
                if not self._retry(i, "arming of plan", e):
                    self.failure = (i, f"arming plan {i + 1} failed: {e}")


def _connect(spec, proc, deadline):
    """The python-can bus once the SIL listens (it needs a moment), or raises."""
    last = None
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise sil.SilError(f"the SIL exited ({proc.returncode}) before its bus was up")
        try:
            return busmod.open_bus(spec)
        except Exception as e:   # python-can raises its own errors or OSError while nobody listens
            last = e
            time.sleep(0.05)
    raise sil.SilError(f"cannot reach the bus {spec}: {last}")


def _start_logger(spec, path):
    """A second client on the bus that records every frame, the host's included, into a python-can log (.asc):
    what `candump` or `python -m can.logger` would see. Returns (bus, notifier, writer)."""
    import can
    lbus = busmod.open_bus(spec)
    writer = can.Logger(str(path))
    return lbus, can.Notifier(lbus, [writer], timeout=0.05), writer


def _stop(proc, sig=signal.SIGTERM, wait=5.0):
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(sig)
    try:
        proc.wait(timeout=wait)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def fly(course, blobs, flown_bars, out, args, progress, plans=None):
    """Starts the SIL on the bus for the flyable bars, follows and commands it; returns a dict of what happened."""
    from ricochet.can import protocol
    protocol.database()   # load the DBC before the simulated clock starts
    flown = sil.Course(course.name, flown_bars)
    cpath = out / "course.json"
    sil.write_course(flown, cpath)
    n = len(blobs)
    # a generous simulated-time limit: pumping from rest takes < 40 s, from a swing less, a leap ~1 s
    duration = 3.0 if n == 0 else 45.0 * n + args.settle + 10.0
    res = {"bus": None, "events": [], "failure": None, "sil_exit": None, "sil_stderr": "", "download_ms": []}
    for attempt in range(3):   # a free port can be taken between our probe and the SIL's bind: pick another
        spec = args.bus or f"socketcand:127.0.0.1:{free_port()}"
        res["bus"] = spec
        cmd = ["--bus", spec, "--course", cpath, "--log", out / "sil_log.csv", "--summary", out / "sil_summary.json",
               "--realtime", args.realtime, "--duration", duration, "--settle", args.settle]
        for k in sil.PLANT_OPTIONS:
            v = getattr(args, k)
            if v is not None:
                cmd += ["--" + k.replace("_", "-"), v]
        stdout = open(out / "sil_stdout.txt", "w")
        proc = sil.start(cmd, stdout=stdout, stderr=subprocess.PIPE, text=True)
        try:
            bus = _connect(spec, proc, time.monotonic() + 10.0)
            break
        except sil.SilError:
            _stop(proc)
            stdout.close()
            err = proc.stderr.read()
            if args.bus or "cannot listen" not in err or attempt == 2:
                raise sil.SilError(f"the SIL did not start on {spec}: {err.strip()}") from None
    logger = None
    t_wall0 = time.monotonic()
    try:
        logger = _start_logger(spec, out / "can_log.asc")
        with protocol.Robot(bus) as robot:
            f = Follower(robot, blobs, args.dwell, progress, gaps=course.gaps(), replan=args.replan, plans=plans,
                         realtime=args.realtime,
                         catch_band=getattr(args, "catch_band", True))
            last_frame = time.monotonic()
            while proc.poll() is None:
                got = False
                while True:
                    try:
                        item = robot.frames.get(timeout=0 if got else 0.02)
                    except queue.Empty:
                        break
                    got = last_frame = time.monotonic()
                    d = protocol.decode(item, robot.node) if not isinstance(item, tuple) else item[:2]
                    if d is not None:
                        f.on_frame(*d)
                progress.show(max(f.armed, 1) - 1, f.phase, f.energy, f.t_robot)
                f.step()
                if f.failure:
                    progress.note(f"  stopping: {f.failure[1]}")
                    break
                if time.monotonic() - last_frame > STALL_S:   # the SIL ends itself (--duration); this is a hang
                    f.failure = (min(f.armed, max(n - 1, 0)), f"no frame from the robot for {STALL_S:g} s")
                    break
            progress.done()
            res.update(events=f.events, failure=f.failure, download_ms=f.download_ms, blobs=f.blobs,
                       telemetry={"leaps_done": f.leaps_done, "phase": f.phase, "fault": FAULTS[f.fault]
                                  if 0 <= f.fault < len(FAULTS) else str(f.fault), "armed": f.armed})
    finally:
        if proc.poll() is None:
            # the traverse stopped early (a refused plan): the robot is left swinging on its bar; the SIL has no
            # stop command, so it is ended here and its summary (written only at its end) is missing
            _stop(proc, signal.SIGKILL)
        bus.shutdown()
        if logger:
            lbus, notifier, writer = logger
            notifier.stop()
            writer.stop()
            lbus.shutdown()
        stdout.close()
    res["sil_exit"] = proc.returncode
    res["sil_stderr"] = proc.stderr.read()
    res["wall_fly_s"] = time.monotonic() - t_wall0
    return res


def run(args):
    from ricochet.report import traverse as report
    t_start = time.monotonic()
    try:
        course = sil.load_course(args.course)
        if args.bus:
            busmod.parse(args.bus)
        if not args.realtime > 0 or not math.isfinite(args.realtime):
            raise ValueError("--realtime must be a positive number")
        if not args.dwell >= 0 or not math.isfinite(args.dwell):
            raise ValueError("--dwell must be a number of seconds >= 0")
    except (sil.CourseError, busmod.BusSpecError, ValueError) as e:
        print(f"ricochet traverse: {e}", file=sys.stderr)
        return EXIT_USAGE
    if not sil.SIL_BIN.exists():
        print(f"ricochet traverse: {sil.SIL_BIN} is not built: run `make sil`", file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.report)
    out.mkdir(parents=True, exist_ok=True)
    for old in list(report.FILES) + [p.relative_to(out) for p in out.glob("plans/leap*.bin")]:
        (out / old).unlink(missing_ok=True)   # a report folder holds one traverse: stale files would mislead
    say = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    gaps = course.gaps()
    say(f"course {course.name}: {len(gaps)} leaps over {len(course.bars)} bars")
    say("planning:")
    t0 = time.monotonic()
    plans, blobs, plan_failure = plan_course(course, args.jobs, say, chain=not args.no_chain,
                                                         ricochet=not args.no_ricochet,
                                                         catch_band=args.catch_band)
    plan_s = time.monotonic() - t0
    n_fly = len(blobs)
    # the containers as sent, to replay the run offline: ricochet-sil --course DIR/course.json --plan DIR/plans/...
    (out / "plans").mkdir(exist_ok=True)
    for i, blob in enumerate(blobs):
        (out / "plans" / f"leap{i + 1}.bin").write_bytes(blob)
    # fly up to the bar before the first leap that cannot be planned (at least bars 0 and 1, the robot hanging)
    flown_bars = course.bars[:max(2, n_fly + 1)]
    say(f"flying {n_fly} leap(s) in the SIL over CAN (paced at {args.realtime:g}x real time):")
    progress = Progress(n_fly, args.quiet)
    try:
        res = fly(course, blobs, flown_bars, out, args, progress, plans=plans)
    except (sil.SilError, busmod.BusSpecError, OSError) as e:
        print(f"ricochet traverse: {e}", file=sys.stderr)
        return EXIT_BUS
    for i, blob in enumerate(res.get("blobs") or []):   # (the containers flown: a leap planned again has its own)
        (out / "plans" / f"leap{i + 1}.bin").write_bytes(blob)
    res.update(plan_s=plan_s, realtime=args.realtime, dwell=args.dwell)
    t0 = time.monotonic()
    summary = report.write(out, course, plans, plan_failure, res, animation=not args.no_animation)
    res["report_s"] = time.monotonic() - t0
    files = ", ".join(f for f in summary["files"] if f != "course.json")
    say(f"report: {out}/ ({files})")
    say(f"wall time: planning {plan_s:.1f} s, flying {res['wall_fly_s']:.1f} s, report {res['report_s']:.1f} s, "
        f"total {time.monotonic() - t_start:.1f} s")
    print(summary["result"])
    return EXIT_OK if summary["all_caught"] else EXIT_FAIL
