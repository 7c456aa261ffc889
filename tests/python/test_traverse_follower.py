"""The traverse's follower (tools/ricochet/cli/traverse.py) against a robot whose answers get lost: it must not wait
for an arm that happened. The robot here is a stand-in for ricochet.can.protocol's client that records the
requests; the firmware's own side of lost frames is tested over the real bus in tests/sil/test_traverse.py."""
from ricochet.can.protocol import ProtocolError
from ricochet.cli.traverse import PHASES, PLAN_ID_BASE, Follower


class LossyRobot:
    """Takes every request; the first ARM's acknowledgement is lost (the arm happened)."""

    def __init__(self):
        self.sent, self.arms, self.lost_ack = [], [], True

    def send_plan(self, blob, timeout):
        self.sent.append(blob)
        return PLAN_ID_BASE + len(self.sent), 0

    def arm(self, plan_id, timeout):
        self.arms.append(plan_id)
        if self.lost_ack:
            self.lost_ack = False
            raise ProtocolError("no answer from node 0 within 2 s")


class Quiet:
    def __getattr__(self, name):
        return lambda *a, **k: None


def status(f, phase, leaps_done, armed):
    f.on_frame("Status", {"phase": PHASES.index(phase),
                          "fault": 0, "leaps_done": leaps_done, "armed_plan_id": armed})


def test_an_arm_whose_acknowledgement_was_lost_is_counted_from_the_robots_status():
    robot = LossyRobot()
    f = Follower(robot, [b"plan1", b"plan2", b"plan3"], dwell=0.0, progress=Quiet())
    status(f, "HANG", 0, 0)
    f.step()                       # plan 1 downloaded
    f.step()                       # its arm: acknowledgement lost (retried later)
    assert f.loaded == 1 and f.armed == 0 and robot.arms == [PLAN_ID_BASE + 1]
    status(f, "PUMP", 0, PLAN_ID_BASE + 1)   # but the robot armed it and pumps
    f.step()
    assert f.armed == 1 and f.loaded == 2    # counted, and the next plan goes down beside it
    status(f, "SWING", 1, 0)                 # leap 1 flown: plan 2 is armed at the catch
    f.step()
    assert f.armed == 2 and robot.arms[-1] == PLAN_ID_BASE + 2 and f.failure is None
