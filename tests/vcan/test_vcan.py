"""Inside the vcan guest (tests/vcan/vm.sh): the SocketCAN path for real. The firmware on vcan0 through the SIL's
raw AF_CAN endpoint (sil/socketcan.c), python-can's socketcan interface, cantools and can-isotp on the host side,
can-utils watching, and the user's commands. The plan container comes from the host (build/vcan/plan.bin: the
guest runs Python about 12x slower than the host, so the planner runs outside)."""
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import can
import pytest

from ricochet.can import protocol
from ricochet.can.bus import open_bus
from ricochet.can.protocol import PlanRejected, Robot

ROOT = Path(__file__).resolve().parents[2]
NODE = ROOT / "build" / "bin" / "ricochet-can-node"
PLAN = ROOT / "build" / "vcan" / "plan.bin"
SPEC = "socketcan:vcan0"
# Python in the guest runs ~12x slower than on the host (more when the host is busy): the host side may need
# longer than ISO 15765-2's 1 s N_Bs to notice the robot's flow control, which the robot sends within a tick.
# (The robot's own timeouts stay ISO's.)
# Command answers under emulation (about 10x slower than the host, and shared): generous, since a slow answer
# is not what these tests are about.
ANSWER_S = 30
SLOW = {"rx_flowcontrol_timeout": 10000, "rx_consecutive_frame_timeout": 10000}

pytestmark = pytest.mark.skipif(not Path("/sys/class/net/vcan0").exists(),
                                reason="needs vcan0: run through tests/vcan/vm.sh (make test-vcan)")


@pytest.fixture(scope="module")
def node():
    p = subprocess.Popen([str(NODE), "--bus", SPEC], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().startswith("ready"), p.stderr.read()
    yield p
    p.terminate()
    p.wait(10)


@pytest.fixture(scope="module")
def blob():
    return PLAN.read_bytes()


def test_deep_receive_queue():
    bus = open_bus(SPEC, deep_queue=True)
    try:
        import socket
        assert bus.socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) >= 8 << 20
    finally:
        bus.shutdown()


def test_missing_interface_is_a_clear_error():
    r = subprocess.run([str(NODE), "--bus", "socketcan:nope0"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "no interface 'nope0'" in r.stderr


def test_python_can_and_can_isotp_on_vcan(node, blob):
    """python-can's socketcan interface and can-isotp's Python stack on a real SocketCAN bus. The full 1108-byte
    download through can-isotp's Python stack is tested on the host (tests/python/test_protocol_bus.py): here,
    12x slower and on a shared host, Python can pause longer than the robot's ISO 15765-2 N_Cr (1 s) between
    consecutive frames, and the robot rightly answers ERR_TIMEOUT; so a short transfer (a container cut to 20
    bytes: FF + 2 CFs, rejected for its length) and the commands. The kernel's ISO-TP carries the full download
    below."""
    bus = open_bus(SPEC)
    try:
        with Robot(bus, isotp_params=SLOW) as r:
            assert r.ping(timeout=ANSWER_S)["result"] == 0
            with pytest.raises(PlanRejected) as e:
                r.send_plan(blob[:20], timeout=ANSWER_S)
            assert protocol.reason_name(e.value.reason) == "ERR_LENGTH" and e.value.length == 20
            with pytest.raises(protocol.CommandRefused) as c:
                r.arm(0xDEAD, timeout=ANSWER_S)
            assert protocol.reason_name(c.value.result) == "ERR_NO_PLAN"
    finally:
        bus.shutdown()


def test_kernel_isotp_against_the_firmware(node, blob):
    """The Linux kernel's ISO-TP (CAN_ISOTP sockets) as the peer: an implementation independent of can-isotp's."""
    bus = open_bus(SPEC)
    try:
        with Robot(bus, kernel_isotp="vcan0") as r:
            pid, crc = r.send_plan(blob, timeout=ANSWER_S)
            assert crc == zlib.crc32(blob[:-4])
            assert r.get_plan(timeout=ANSWER_S) == blob
            bad = bytearray(blob)
            bad[50] ^= 1
            with pytest.raises(PlanRejected) as e:
                r.send_plan(bytes(bad), timeout=ANSWER_S)
            assert protocol.reason_name(e.value.reason) == "ERR_CRC"
            r.arm(pid, timeout=ANSWER_S)
            assert r.wait_frame("Status", timeout=ANSWER_S)["armed_plan_id"] == pid
            r.abort(timeout=ANSWER_S)
    finally:
        bus.shutdown()


def test_broken_stream_on_vcan(node, blob):
    bus = open_bus(SPEC)
    try:
        n = len(blob)
        bus.send(can.Message(arbitration_id=0x600, is_extended_id=False,
                             data=bytes([0x10 | (n >> 8), n & 0xFF]) + blob[:6]))
        bus.send(can.Message(arbitration_id=0x600, is_extended_id=False, data=bytes([0x22]) + blob[13:20]))
        end = time.monotonic() + 3
        rej = None
        while time.monotonic() < end and rej is None:
            m = bus.recv(0.1)
            d = m and protocol.decode(m)
            if d and d[0] == "PlanReject":
                rej = d[1]
        assert rej is not None and protocol.reason_name(rej["reason"]) == "ERR_SEQUENCE"
    finally:
        bus.shutdown()


def test_can_utils_see_the_robot(node):
    dump = subprocess.Popen(["candump", "-L", "-n", "400", "vcan0"], stdout=subprocess.PIPE, text=True)
    time.sleep(0.3)
    subprocess.run(["cansend", "vcan0", "100#0342000000000000"], check=True)   # PING, seq 0x42
    out, _ = dump.communicate(timeout=20)
    lines = out.splitlines()
    ids = [ln.split()[2].split("#")[0] for ln in lines]
    assert "140" in ids and "150" in ids and "160" in ids
    assert "100#0342000000000000" in out                       # cansend's frame on the bus
    assert any(ln.split()[2].startswith("110#0342") for ln in lines)   # the robot's CmdAck to it

# send-plan and monitor on vcan0: tests/vcan/test_vcan_e2e.py (the leap commanded and logged through them)
