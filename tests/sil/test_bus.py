"""The SIL on a CAN bus (--bus, the embedded socketcand endpoint): it waits in HANG until a plan is downloaded and
armed over CAN by `ricochet send-plan`, then flies it; the summary shows the plan id that came over the bus."""
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

from ricochet.sim import sil

REPO = Path(__file__).resolve().parents[2]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_plan_over_can_is_flown(sil_bin, planned, tmp_path):
    port = free_port()
    spec = f"socketcand:127.0.0.1:{port}"
    summ = tmp_path / "bus.json"
    # paced at 10x real time so the protocol's wall-clock timeouts hold; 3 s of settle after the catch
    proc = sil.start(["--bus", spec, "--course", sil.COURSES / "paper.json", "--realtime", "10", "--duration", "120", "--settle", "3",
                      "--summary", summ], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        hang = None
        for _ in range(50):   # the endpoint needs a moment to listen
            time.sleep(0.1)
            hang = subprocess.run([sys.executable, "-m", "ricochet", "send-plan", "--plan",
                                   str(planned(2.5, -0.5, plan_id=0x5117)), "--bus", spec], capture_output=True,
                                  text=True, cwd=REPO, env={"PYTHONPATH": str(REPO / "tools")})
            if hang.returncode != 5:   # 5: no answer yet
                break
        assert hang.returncode == 0, hang.stdout + hang.stderr
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    s = json.loads(summ.read_text())
    assert s["leaps_attempted"] == 1
    leap = s["leaps"][0]
    assert leap["plan_id"] == 0x5117
    assert leap["caught"], f"{leap['outcome']}: {out} {err}"
    assert s["stop_reason"] == "course done" and s["holding_bar"] == 1
    assert leap["stable"]
