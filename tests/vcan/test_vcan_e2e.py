"""Inside the vcan guest: the paper's Section IV-A leap commanded over vcan0. The SIL (real firmware on the ODE
plant, paced in real time) on a raw AF_CAN socket, `ricochet send-plan` downloading the host-planned container
(build/vcan/plan.bin) through the kernel's ISO-TP, `ricochet monitor --log` recording: caught, phases in order."""
import json
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from ricochet.can import protocol

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "bin" / "ricochet-sil"
PLAN = ROOT / "build" / "vcan" / "plan.bin"
SPEC = "socketcan:vcan0"
ORDER = ["HANG", "PUMP", "TAKEOFF", "FLIGHT", "CATCH", "SWING"]

pytestmark = pytest.mark.skipif(not Path("/sys/class/net/vcan0").exists() or not SIL.exists(),
                                reason="needs vcan0 (tests/vcan/vm.sh) and build/bin/ricochet-sil")


def test_section_iva_leap_over_vcan0(tmp_path):
    summ, log = tmp_path / "summary.json", tmp_path / "leap.asc"
    sil = subprocess.Popen([str(SIL), "--bus", SPEC, "--course", str(ROOT / "sil/courses/paper.json"),
                            "--realtime", "1", "--duration", "400", "--settle", "1", "--summary", str(summ),
                            "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    mon = subprocess.Popen([sys.executable, "-m", "ricochet", "monitor", "--bus", SPEC, "--log", str(log),
                            "--until-phase", "SWING", "--duration", "380", "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(10)   # both up (imports are slow in the guest); the SIL hangs, waiting for a plan
        sp = subprocess.run([sys.executable, "-m", "ricochet", "send-plan", "--bus", SPEC, "--plan", str(PLAN),
                             "--kernel-isotp", "--timeout", "15"], capture_output=True, text=True, timeout=300)
        assert sp.returncode == 0, sp.stdout + sp.stderr
        out, err = mon.communicate(timeout=380)
        assert json.loads(out)["phases"] == ORDER, err
        seq = []
        for m in can.LogReader(str(log)):
            d = protocol.decode(m)
            if d and d[0] == "Status":
                name = protocol.PHASES[d[1]["phase"]]
                if not seq or seq[-1] != name:
                    seq.append(name)
        assert seq == ORDER
        # the whole conversation is in the log: command, ack, download both ways, streams
        ids = {m.arbitration_id for m in can.LogReader(str(log))}
        assert {0x100, 0x110, 0x120, 0x140, 0x150, 0x160, 0x580, 0x600, 0x700} <= ids
        sil.communicate(timeout=120)
    finally:
        for p in (mon, sil):
            if p.poll() is None:
                p.kill()
                p.communicate()
    s = json.loads(summ.read_text())
    assert s["leaps"][0]["caught"], s["leaps"][0]["outcome"]
    assert s["holding_bar"] == 1
