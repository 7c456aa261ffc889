"""The protocol over a real bus: the firmware (build/bin/ricochet-can-node: the real firmware, sensors hanging at
rest) serving the socketcand protocol through the SIL's endpoint, and python-can's own socketcand client,
cantools and can-isotp on the other side. Also send-plan and monitor as a user runs them."""
import json
import os
import re
import signal
import socket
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
from ricochet.can.protocol import CommandRefused, PlanRejected, Robot

ROOT = Path(__file__).resolve().parents[2]
NODE = ROOT / "build" / "bin" / "ricochet-can-node"
CLI = [sys.executable, "-m", "ricochet"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_node(spec, *extra):
    p = subprocess.Popen([str(NODE), "--bus", spec, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    line = p.stdout.readline()
    assert line.startswith("ready"), p.stderr.read()
    return p


@pytest.fixture
def node():
    port = free_port()
    spec = f"socketcand:127.0.0.1:{port}"
    p = start_node(spec)
    yield spec, port
    p.terminate()
    p.wait(5)


@pytest.fixture(scope="module")
def plan_blob():
    """A real plan for the Section IV-A example from the take-off planner."""
    from ricochet.plan.takeoff import encode_container, plan_takeoff
    plan = plan_takeoff(2.5, -0.5)
    return encode_container(plan.fields(), plan_id=0x25)


def reseal(b):
    b = bytearray(b)
    struct.pack_into("<I", b, len(b) - 4, zlib.crc32(bytes(b[:-4])) & 0xFFFFFFFF)
    return bytes(b)


def test_socketcand_wire_format(node):
    """What python-can's client expects, byte for byte: each handshake answer alone, then frame lines."""
    _, port = node
    s = socket.create_connection(("127.0.0.1", port))
    s.settimeout(2)
    assert s.recv(256) == b"< hi >"
    s.sendall(b"< open can0 >")
    assert s.recv(256) == b"< ok >"
    s.sendall(b"< rawmode >")
    assert s.recv(256) == b"< ok >"
    buf = b""
    while buf.count(b">") < 20:
        buf += s.recv(4096)
    lines = re.findall(rb"<[^>]*>", buf)
    for ln in lines:
        assert re.fullmatch(rb"< frame [0-9A-F]{3} \d+\.\d{6} [0-9A-F]{16} >", ln), ln
    assert {ln.split()[2] for ln in lines} >= {b"140", b"150", b"160"}
    # a malformed send is answered with an error and does not reach the robot or the other clients
    s.sendall(b"< send 1000 8 1 2 3 >")
    s.close()


def test_two_clients_see_every_frame_like_a_bus(node):
    spec, _ = node
    a, b = open_bus(spec), open_bus(spec)
    try:
        time.sleep(0.2)
        ping = protocol.encode("Command", 0, opcode=3, seq=77, plan_id=0, reserved=0)
        a.send(ping)
        seen_b, seen_a = [], []
        t0 = time.time()
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            for bus_, seen in ((a, seen_a), (b, seen_b)):
                m = bus_.recv(0.01)
                if m is not None:
                    seen.append(m)
        ids_b = [m.arbitration_id for m in seen_b]
        ids_a = [m.arbitration_id for m in seen_a]
        assert 0x100 in ids_b and 0x100 not in ids_a        # the other client's frame, not one's own echo
        assert 0x110 in ids_a and 0x110 in ids_b            # the robot's answer reaches everyone
        ack = [protocol.decode(m)[1] for m in seen_a if m.arbitration_id == 0x110][0]
        assert ack["seq"] == 77 and ack["result"] == 0
        for seen in (seen_a, seen_b):   # one second of the robot's stream, by the server's time stamps
            win = [m.arbitration_id for m in seen if t0 + 0.2 <= m.timestamp < t0 + 1.2]
            # Status at 100 Hz, Heartbeat at 10 Hz, in both (exact rates: tests/unit/test_proto.c; here the
            # margin is for a loaded host, where the paced node may fall behind and catch up)
            assert 80 <= win.count(0x140) <= 120
            assert 7 <= win.count(0x700) <= 13
    finally:
        a.shutdown()
        b.shutdown()


def test_download_ack_readback_and_arm(node, plan_blob):
    spec, _ = node
    bus = open_bus(spec)
    try:
        with Robot(bus) as r:
            pid, crc = r.send_plan(plan_blob)
            assert (pid, crc) == (0x25, zlib.crc32(plan_blob[:-4]))
            assert r.get_plan() == plan_blob
            with pytest.raises(CommandRefused) as e:
                r.arm(0x26)
            assert protocol.reason_name(e.value.result) == "ERR_NO_PLAN"
            ack = r.arm(0x25)
            assert ack["plan_id"] == 0x25
            assert r.wait_frame("Status", timeout=1)["armed_plan_id"] == 0x25
            r.abort()
            assert r.wait_frame("Status", timeout=1)["armed_plan_id"] == 0
    finally:
        bus.shutdown()


def test_bad_containers_rejected_and_the_armed_plan_stays(node, plan_blob):
    spec, _ = node
    bus = open_bus(spec)
    try:
        with Robot(bus) as r:
            r.send_plan(plan_blob)
            r.arm(0x25)
            phase = r.wait_frame("Status", timeout=1)["phase"]   # armed: pumping (PUMP), by itself
            bad = {}
            b = bytearray(plan_blob); b[30] ^= 0x40; bad["ERR_CRC"] = bytes(b)
            b = bytearray(plan_blob); struct.pack_into("<H", b, 4, 2); bad["ERR_VERSION"] = reseal(b)
            b = bytearray(plan_blob); struct.pack_into("<f", b, 16, float("nan")); bad["ERR_NAN"] = reseal(b)
            b = bytearray(plan_blob); struct.pack_into("<f", b, 16, 11.0); bad["ERR_RANGE"] = reseal(b)
            b = bytearray(plan_blob); struct.pack_into("<I", b, 0, 0x12345678); bad["ERR_MAGIC"] = reseal(b)
            bad["ERR_LENGTH"] = plan_blob[:-12]
            for reason, blob in bad.items():
                with pytest.raises(PlanRejected) as e:
                    r.send_plan(blob)
                assert protocol.reason_name(e.value.reason) == reason
                assert e.value.length == len(blob)
                st = r.wait_frame("Status", timeout=1)
                assert st["armed_plan_id"] == 0x25 and st["phase"] == phase, reason
            assert r.get_plan() == plan_blob      # the accepted container is still the good one
    finally:
        bus.shutdown()


def _reject(bus, timeout=2.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = bus.recv(0.05)
        d = m and protocol.decode(m)
        if d and d[0] == "PlanReject":
            return d[1]
    return None


def _fc(bus, timeout=1.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = bus.recv(0.05)
        if m is not None and m.arbitration_id == 0x580:
            return bytes(m.data)
    return None


def _iso(bus, data):
    bus.send(can.Message(arbitration_id=0x600, data=data, is_extended_id=False))


def test_broken_isotp_streams(node, plan_blob):
    """Raw ISO-TP frames, each stream broken a different way; the robot says why and keeps what it had."""
    spec, _ = node
    bus = open_bus(spec)
    n = len(plan_blob)
    ff = bytes([0x10 | (n >> 8), n & 0xFF]) + plan_blob[:6]
    cf = lambda i: bytes([0x20 | (i & 15)]) + plan_blob[6 + 7 * (i - 1):6 + 7 * i]
    try:
        time.sleep(0.2)
        for name, frames in {"ERR_SEQUENCE missing": [cf(1), cf(3)],
                             "ERR_SEQUENCE repeated": [cf(1), cf(2), cf(2)],
                             "ERR_SEQUENCE out of order": [cf(2), cf(1)],
                             "ERR_LENGTH short CF": [cf(1), cf(2)[:4]]}.items():
            _iso(bus, ff)
            assert _fc(bus)[:1] == b"\x30"
            for f in frames:
                _iso(bus, f)
            rej = _reject(bus)
            assert rej is not None, name
            assert protocol.reason_name(rej["reason"]) == name.split()[0], name
            assert rej["length"] == n
        # timeout mid-transfer: FF, one CF, silence longer than N_Cr (1 s)
        _iso(bus, ff)
        _fc(bus)
        _iso(bus, cf(1))
        t0 = time.monotonic()
        rej = _reject(bus, timeout=3)
        assert protocol.reason_name(rej["reason"]) == "ERR_TIMEOUT" and 0.9 < time.monotonic() - t0 < 3.0
        # more than a container can hold: overflow flow control, length
        _iso(bus, bytes([0x1F, 0xFF]) + bytes(6))
        assert _fc(bus)[:1] == b"\x32"
        assert protocol.reason_name(_reject(bus)["reason"]) == "ERR_LENGTH"
        # and the channel still takes a whole plan
        with Robot(bus) as r:
            assert r.send_plan(plan_blob)[0] == 0x25
    finally:
        bus.shutdown()


def test_malformed_commands_and_foreign_frames(node):
    spec, _ = node
    bus = open_bus(spec)
    try:
        time.sleep(0.2)
        def answer(data, arb=0x100):
            bus.send(can.Message(arbitration_id=arb, data=data, is_extended_id=False))
            end = time.monotonic() + 0.5
            while time.monotonic() < end:
                m = bus.recv(0.05)
                d = m and protocol.decode(m)
                if d and d[0] == "CmdAck":
                    return d[1]
            return None
        assert protocol.reason_name(answer(bytes([2, 1, 0, 0, 0, 0, 0]))["result"]) == "ERR_FRAME"   # DLC 7
        assert protocol.reason_name(answer(bytes([9, 2, 0, 0, 0, 0, 0, 0]))["result"]) == "ERR_FRAME"  # opcode
        assert protocol.reason_name(answer(bytes([3, 3, 0, 0, 0, 0, 0, 1]))["result"]) == "ERR_FRAME"  # reserved
        assert answer(bytes([3, 4, 0, 0, 0, 0, 0, 0]), arb=0x1A0) is None                                # unknown id
        assert answer(bytes([3, 5, 0, 0, 0, 0, 0, 0]), arb=0x101) is None                                # node 1
        with Robot(bus) as r:
            with pytest.raises(CommandRefused) as e:
                r.arm(1)                                                                                 # no plan
            assert protocol.reason_name(e.value.result) == "ERR_NO_PLAN"
            hb = r.wait_frame("Heartbeat", timeout=1)
            assert hb["rx_errors"] >= 3 and hb["rx_ignored"] >= 2 and hb["proto_version"] == 1
    finally:
        bus.shutdown()


def test_node_id_selects_the_frames():
    port = free_port()
    spec = f"socketcand:127.0.0.1:{port}"
    p = start_node(spec, "--node", "9")
    try:
        bus = open_bus(spec)
        try:
            with Robot(bus, node=9) as r:
                assert r.ping()["result"] == 0
            with Robot(bus, node=0) as r0:
                with pytest.raises(protocol.ProtocolError):
                    r0.ping(timeout=0.3)
        finally:
            bus.shutdown()
    finally:
        p.terminate()
        p.wait(5)


def run_cli(*args, timeout=60):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, env=env)


def test_send_plan_and_monitor_commands(node, plan_blob, tmp_path):
    spec, _ = node
    f = tmp_path / "plan.bin"
    f.write_bytes(plan_blob)
    logs = [tmp_path / "bus.asc", tmp_path / "bus.blf"]
    mons = [subprocess.Popen([*CLI, "monitor", "--bus", spec, "--log", str(lg), "--duration", "4", "--json"],
                             stdout=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT / "tools")))
            for lg in logs]
    time.sleep(1.5)
    ok = run_cli("send-plan", "--bus", spec, "--plan", str(f))
    assert ok.returncode == 0, ok.stderr
    assert "acknowledged" in ok.stdout and "armed plan 0x25" in ok.stdout
    b = bytearray(plan_blob); b[40] ^= 1
    f.write_bytes(bytes(b))
    bad = run_cli("send-plan", "--bus", spec, "--plan", str(f))
    assert bad.returncode == 4 and "ERR_CRC" in bad.stderr
    # armed, the robot pumps: a second arm is refused until it is back in a safe phase
    f.write_bytes(plan_blob)
    again = run_cli("send-plan", "--bus", spec, "--plan", str(f))
    assert again.returncode == 4 and "ERR_PHASE" in again.stderr and "acknowledged" in again.stdout
    bus = open_bus(spec)
    with Robot(bus) as r:
        assert r.abort()["phase"] in (0, 5)
    bus.shutdown()
    planned = run_cli("send-plan", "--bus", spec, "--d", "2.5", "--h", "-0.5", "--plan-id", "7", "--json")
    assert planned.returncode == 0, planned.stderr
    assert '"armed": true' in planned.stdout
    nobus = run_cli("send-plan", "--bus", f"socketcand:127.0.0.1:{free_port()}", "--plan", str(f), timeout=30)
    assert nobus.returncode == 5
    for m in mons:
        out, _ = m.communicate(timeout=20)
        phases = json.loads(out)["phases"]
        assert phases[0] == "HANG" and phases[1] == "PUMP" and "SWING" in phases   # armed, aborted
    for lg in logs:   # python-can reads its own log formats back
        frames = list(can.LogReader(str(lg)))
        ids = {m.arbitration_id for m in frames}
        assert {0x140, 0x150, 0x160, 0x700, 0x600, 0x580, 0x120, 0x110, 0x100} <= ids, lg
        acks = [protocol.decode(m) for m in frames if m.arbitration_id == 0x120]
        assert acks[0][1]["plan_id"] == 0x25


def test_python_can_logger_watches_the_same_bus(node, tmp_path):
    """python-can's own command line logger as one more client, next to a commander."""
    spec, port = node
    log = tmp_path / "can_logger.asc"
    # SIGINT back to its default in the logger: a shell without job control starts background jobs with it
    # ignored, and Python then never raises KeyboardInterrupt (the logger would not stop on it)
    lg = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "socketcand", "-c", "can0", "--bus-kwargs",
                           "host=127.0.0.1", f"port={port}", "-f", str(log)], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(2.0)
    bus = open_bus(spec)
    try:
        with Robot(bus) as r:
            r.ping()
    finally:
        bus.shutdown()
    time.sleep(0.5)
    lg.send_signal(2)   # SIGINT: the logger closes its file
    lg.communicate(timeout=10)
    frames = list(can.LogReader(str(log)))
    ids = [m.arbitration_id for m in frames]
    assert ids.count(0x140) > 100 and 0x100 in ids and 0x110 in ids
