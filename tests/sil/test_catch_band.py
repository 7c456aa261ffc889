"""The catch band end to end (issue 13: catches that keep the energy the next leap needs are part of the plan):
`ricochet traverse` asks every catch but the last to stay below e_wrap by default, and in the SIL the catch leaves
the swing the planner predicted, so the firmware has no landing to do before the next leap."""
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from ricochet.params import load  # noqa: E402
from ricochet.plan import catch  # noqa: E402
from ricochet.sim import sil  # noqa: E402

PREDICTED_J = 0.5   # the SIL's catch energy against the plan's impact model (0.002 J on this course, 2026-12-25)


def test_a_banded_catch_leaves_the_planned_swing_below_e_wrap(sil_bin, tmp_path):
    # a 5 m leap then 3 m: the least-torque plan of the first leaves 35 J or more (above e_wrap, a landing first:
    # test_ricochet_plan.py); in the band it leaves what the second is planned from, on the way
    course = tmp_path / "course.json"
    sil.write_course(sil.Course("band", [(0.0, 0.0), (5.0, 0.0), (8.0, 0.0)]), course)
    rep = tmp_path / "report"
    p = subprocess.run([sys.executable, "-m", "ricochet", "traverse", "--course", str(course), "--report", str(rep),
                        "--no-animation", "--quiet"], capture_output=True, text=True, cwd=REPO, timeout=600,
                       env={"PYTHONPATH": str(REPO / "tools"), "PATH": "/usr/bin:/bin"})
    s = json.loads((rep / "summary.json").read_text())
    assert p.returncode == 0 and s["all_caught"], p.stdout + p.stderr
    first, last = s["leaps"]
    band = first["planned"]["catch_band"]
    assert band == list(catch.band_before(load())) and last["planned"]["catch_band"] is None
    e = first["achieved"]["catch_energy"]
    assert e <= band[1] < catch.wrap_energy(load()), (e, band)
    assert abs(e - first["planned"]["catch_energy"]) <= PREDICTED_J, (e, first["planned"]["catch_energy"])
    assert last["planned"]["strategy"] == "ricochet"   # planned on the way from that catch
