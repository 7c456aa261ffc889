"""Shared fixtures for the end-to-end SIL tests: the harness binary and planned leaps (planned once per session)."""
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from ricochet.sim import sil  # noqa: E402
from ricochet.params import load  # noqa: E402

TOL_MM = 20.0   # the catch tolerance (docs/sil.md)
SETTLE_S = 3.0  # the swing on bar B must stay stable this long after the catch


def assert_caught_and_settled(rc, s, end_phases=("SWING",), extra=""):
    """One definition of a good leap, shared by the grid and the off-grid tests: caught within the tolerance on
    the next bar, pumped in under 40 s, within the torque limit, then a stable, fault-free swing for SETTLE_S."""
    assert s["leaps_attempted"] == 1 and len(s["leaps"]) == 1
    leap = s["leaps"][0]
    detail = (f"{leap['outcome']}; miss {leap['miss_mm']} mm; {extra}release_err {leap['release_err']}; "
              f"correction {leap['correction']}; phase {leap['phase_at_end']}/{leap['fault_at_end']}")
    assert leap["caught"] and s["leaps_caught"] == 1, detail
    assert 0 <= leap["miss_mm"] <= TOL_MM, detail
    assert leap["to_bar"] == 1 and s["holding_bar"] == 1, detail
    assert leap["pump_time_s"] < 40.0, detail
    assert leap["peak_torque"] <= load().tau_max + 1e-9, detail
    assert leap["settle_s"] >= SETTLE_S - 1e-6, detail
    assert leap["fault_at_end"] in (None, "NONE"), detail
    assert leap["stable"], f"energy {leap['energy_after_catch']} -> {leap['energy_end_settle']}; {detail}"
    assert leap["phase_at_end"] in end_phases, detail
    assert rc == 0, detail


@pytest.fixture(scope="session")
def sil_bin():
    assert sil.SIL_BIN.exists(), f"{sil.SIL_BIN} missing: run `make sil`"
    return sil.SIL_BIN


@pytest.fixture(scope="session")
def plan_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("plans")


_plans = {}


@pytest.fixture(scope="session")
def planned(plan_dir):
    """planned(d, h) -> path of the plan container for that leap (ricochet takeoff, cached per session)."""
    def get(d, h, plan_id=1):
        key = (d, h, plan_id)
        if key not in _plans:
            out = plan_dir / f"plan_{d}_{h}_{plan_id}.bin"
            subprocess.run([sys.executable, "-m", "ricochet", "takeoff", "--d", str(d), "--h", str(h),
                            "--plan-id", str(plan_id), "--out", str(out)], check=True, capture_output=True,
                           cwd=REPO, env={"PYTHONPATH": str(REPO / "tools")})
            _plans[key] = out
        return _plans[key]
    return get
