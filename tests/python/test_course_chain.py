"""The traverse plans a course as a chain (issue 13): each leap for the swing the previous catch leaves, the first
from rest; --no-chain plans each leap alone."""
import pytest

from ricochet.cli.traverse import plan_course
from ricochet.params import load
from ricochet.plan import catch
from ricochet.sim.sil import Course

COURSE = Course("chain", [(0.0, 0.0), (4.0, 0.3), (9.5, -0.2), (12.2, 0.2)])


def test_each_leap_is_planned_from_the_swing_the_last_catch_leaves():
    said = []
    plans, blobs, failure = plan_course(COURSE, 1, said.append, ricochet=False)
    assert failure is None and len(plans) == len(blobs) == 3
    robot = load()
    assert plans[0]["e_start"] == 0.0
    for prev, nxt in zip(plans, plans[1:]):
        expect = catch.pump_start_level(robot, catch.after_plan(robot, prev))
        assert nxt["e_start"] == pytest.approx(expect, abs=1e-9)
    # the least pumping is in the objective: each chained pump target is as near its start as the unchained
    # plan's for the same gap, or nearer
    alone, _, _ = plan_course(COURSE, 1, said.append, chain=False, ricochet=False)
    for c, a in zip(plans[1:], alone[1:]):
        assert a.get("e_start") is None
        assert abs(c["e_pump"] - c["e_start"]) <= abs(a["e_pump"] - c["e_start"]) + 1e-6
    assert any(" from " in line for line in said)
