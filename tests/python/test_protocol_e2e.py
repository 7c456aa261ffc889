"""End to end on the default bus: the SIL (build/bin/ricochet-sil, the real firmware on the ODE plant) serving
socketcand on 127.0.0.1, `ricochet send-plan --d 2.5 --h -0.5` (the paper's Section IV-A example, planned by the
take-off planner, downloaded over ISO-TP, acknowledged, armed), `ricochet monitor --log` watching: the robot
takes off and catches, and the monitor's log shows every phase in order."""
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from ricochet.can import protocol

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "ricochet-sil"
ORDER = ["HANG", "PUMP", "TAKEOFF", "FLIGHT", "CATCH", "SWING"]
ENV = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))

pytestmark = pytest.mark.skipif(not SIL.exists(), reason="build/bin/ricochet-sil not built")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(port, proc, timeout=10):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, proc.stderr.read()
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.05)
    raise AssertionError("the SIL's endpoint did not listen")


def phases_in_log(path, node=0):
    seq = []
    for m in can.LogReader(str(path)):
        d = protocol.decode(m, node)
        if d and d[0] == "Status":
            name = protocol.PHASES[d[1]["phase"]]
            if not seq or seq[-1] != name:
                seq.append(name)
    return seq


def test_section_iva_leap_commanded_over_the_default_bus(tmp_path):
    port = free_port()
    spec = f"socketcand:127.0.0.1:{port}"
    summ, log = tmp_path / "summary.json", tmp_path / "leap.asc"
    sil = subprocess.Popen([str(SIL), "--bus", spec, "--course", str(ROOT / "sil/courses/paper.json"),
                            "--realtime", "5", "--duration", "120", "--settle", "2", "--summary", str(summ),
                            "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    mon = None
    try:
        wait_listening(port, sil)
        mon = subprocess.Popen([sys.executable, "-m", "ricochet", "monitor", "--bus", spec, "--log", str(log),
                                "--until-phase", "SWING", "--duration", "100", "--json"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        time.sleep(1.5)   # the monitor is listening
        sp = subprocess.run([sys.executable, "-m", "ricochet", "send-plan", "--bus", spec, "--d", "2.5",
                             "--h", "-0.5", "--plan-id", "74"], capture_output=True,
                            text=True, timeout=120, env=ENV)
        assert sp.returncode == 0, sp.stdout + sp.stderr
        assert "acknowledged" in sp.stdout and "armed plan 0x4a" in sp.stdout
        out, err = mon.communicate(timeout=120)
        assert mon.returncode == 0, err
        assert json.loads(out)["phases"] == ORDER
        assert phases_in_log(log) == ORDER          # the log python-can reads back shows them too
        sil.communicate(timeout=120)
    finally:
        for p in (mon, sil):
            if p is not None and p.poll() is None:
                p.kill()
                p.communicate()
    s = json.loads(summ.read_text())
    leap = s["leaps"][0]
    assert leap["plan_id"] == 74 and leap["caught"], leap["outcome"]
    assert leap["miss_mm"] <= 20.0 and s["holding_bar"] == 1
