"""The DBC is the one definition of the frames: the firmware's C mirror (can_frames.h, frames.c) must match it
field for field and byte for byte, and the codes it names must match the firmware's enums."""
import json
import math
import random
import re
import subprocess
from pathlib import Path

import can
import pytest

from ricochet.can import bus, protocol

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / "build" / "tests" / "can" / "frames_tool"
F32 = lambda x: float(__import__("numpy").float32(x))


def _lim(v):
    # cantools reads a DBC range [0|0] as "none given"; for Command.reserved the DBC's comment and the C table
    # both mean it literally: the value must be 0.
    return 0 if v is None else v


@pytest.fixture(scope="module")
def table():
    return json.loads(subprocess.run([str(TOOL), "dump"], check=True, capture_output=True, text=True).stdout)


def test_c_table_matches_the_dbc(table):
    db = protocol.database()
    assert [m["name"] for m in table] == [m.name for m in db.messages]
    for cm in table:
        m = db.get_message_by_name(cm["name"])
        assert (cm["id"], cm["dlc"]) == (m.frame_id, m.length), cm["name"]
        assert cm["cycle_ms"] == (m.cycle_time or 0), cm["name"]
        assert [s["name"] for s in cm["signals"]] == [s.name for s in m.signals], cm["name"]
        for cs, s in zip(cm["signals"], m.signals):
            where = f"{cm['name']}.{s.name}"
            assert s.byte_order == "little_endian", where
            assert (cs["start"], cs["len"], cs["signed"]) == (s.start, s.length, s.is_signed), where
            assert cs["scale"] == F32(s.scale) and cs["offset"] == F32(s.offset), where
            assert cs["min"] == F32(_lim(s.minimum)) and cs["max"] == F32(_lim(s.maximum)), where


def _codec(lines):
    r = subprocess.run([str(TOOL), "codec"], input="\n".join(lines) + "\n", check=True, capture_output=True,
                       text=True)
    return r.stdout.split("\n")[:len(lines)]


def _raw_range(s):
    lo = round((_lim(s.minimum) - s.offset) / s.scale)
    hi = round((_lim(s.maximum) - s.offset) / s.scale)
    return lo, hi


def test_frames_encoded_by_cantools_decode_in_c_and_back():
    db = protocol.database()
    rng = random.Random(5)
    cases = []
    for i, m in enumerate(db.messages):
        for _ in range(200):
            raw = {s.name: rng.randint(*_raw_range(s)) for s in m.signals}
            cases.append((i, m, raw))
    dec = _codec([f"d {i} {m.encode(raw, scaling=False).hex()}" for i, m, raw in cases])
    for (i, m, raw), line in zip(cases, dec):
        assert [int(v) for v in line.split()] == [raw[s.name] for s in m.signals], m.name
    # C encodes physical values (scaled, rounded) to the same bytes as cantools
    enc = _codec([f"e {i} " + " ".join(repr(raw[s.name] * s.scale + s.offset) for s in m.signals)
                  for i, m, raw in cases])
    for (i, m, raw), line in zip(cases, enc):
        phys = {s.name: raw[s.name] * s.scale + s.offset for s in m.signals}
        assert bytes.fromhex(line) == m.encode(phys), (m.name, phys)


def test_c_encoder_saturates_where_cantools_would_refuse():
    db = protocol.database()
    i = [m.name for m in db.messages].index("TelDrive")
    m = db.messages[i]
    (line,) = _codec([f"e {i} 1e6 -1e6 nan 0.5"])
    got = m.decode(bytes.fromhex(line))
    assert got["energy"] == pytest.approx(327.67) and got["tau"] == pytest.approx(-327.68)
    assert got["pred_miss"] == 0 and got["correction"] == pytest.approx(0.5)
    with pytest.raises(Exception):
        m.encode({"energy": 1e6, "tau": 0, "pred_miss": 0, "correction": 0})


def _c_enum(path, prefix):
    text = (ROOT / path).read_text()
    return {n: int(v) for n, v in re.findall(rf"\b{prefix}([A-Z_0-9]+)\s*=\s*(\d+)", text)}


def test_codes_match_the_firmware_enums():
    db = protocol.database()
    results = _c_enum("firmware/include/ricochet/result.h", "RC_")
    names = {v: ("OK" if n == "OK" else n) for n, v in results.items()}
    assert protocol.reason_names() == names
    reject = db.get_message_by_name("PlanReject").get_signal_by_name("reason").choices
    assert {int(k): str(v) for k, v in reject.items()} == {k: v for k, v in names.items() if k != 0}
    phases = _c_enum("firmware/include/ricochet/firmware.h", "RC_PHASE_")
    assert {v: n for n, v in phases.items()} == dict(enumerate(protocol.PHASES))
    for msg in ("CmdAck", "PlanReject", "Status"):
        ch = db.get_message_by_name(msg).get_signal_by_name("phase").choices
        assert {int(k): str(v) for k, v in ch.items()} == dict(enumerate(protocol.PHASES)), msg
    faults = _c_enum("firmware/include/ricochet/firmware.h", "RC_FAULT_")
    ch = db.get_message_by_name("Status").get_signal_by_name("fault").choices
    assert {int(k): str(v) for k, v in ch.items()} == {v: n for n, v in faults.items()}
    ops = _c_enum("firmware/include/ricochet/can_frames.h", "RC_OP_")
    ch = db.get_message_by_name("Command").get_signal_by_name("opcode").choices
    assert {int(k): str(v) for k, v in ch.items()} == {v: n for n, v in ops.items()}
    assert ops == protocol.OPCODES


def test_node_ids_offset_every_frame():
    assert protocol.frame_id("Command", 0) == 0x100 and protocol.frame_id("Command", 15) == 0x10F
    assert protocol.frame_id("IsoTpToRobot", 3) == 0x603 and protocol.frame_id("Heartbeat", 7) == 0x707
    with pytest.raises(ValueError):
        protocol.frame_id("Command", 16)
    ids = [m.frame_id for m in protocol.database().messages]
    for a in ids:   # 16 nodes fit between any two bases: no two nodes' frames collide
        assert a % 16 == 0 and all(abs(a - b) >= 16 for b in ids if b != a)


def test_python_decode_rejects_what_is_not_the_protocol():
    ok = protocol.encode("Status", 0, phase=1, fault=0, holding=0, leaps_done=2, armed_plan_id=9)
    assert protocol.decode(ok) == ("Status", {"phase": 1, "fault": 0, "holding": 0, "leaps_done": 2,
                                              "armed_plan_id": 9})
    assert protocol.decode(ok, node=1) is None                       # someone else's node
    short = can.Message(arbitration_id=0x140, data=ok.data[:7], is_extended_id=False)
    assert protocol.decode(short) is None                            # wrong DLC
    assert protocol.decode(can.Message(arbitration_id=0x1A0, data=bytes(8), is_extended_id=False)) is None
    assert protocol.decode(can.Message(arbitration_id=0x140, data=ok.data, is_extended_id=True)) is None
    with pytest.raises(Exception):                                   # out-of-range signal: cantools refuses
        protocol.encode("Command", 0, opcode=9, seq=0, plan_id=0, reserved=0)


def test_bus_spec_strings():
    assert bus.parse("socketcan:vcan0") == bus.BusSpec("socketcan", "vcan0")
    assert bus.parse("socketcand") == bus.BusSpec("socketcand", "can0", "127.0.0.1", 29536)
    assert bus.parse("socketcand:10.0.0.2:1234") == bus.BusSpec("socketcand", "can0", "10.0.0.2", 1234)
    assert bus.parse("socketcand::1234:can1") == bus.BusSpec("socketcand", "can1", "127.0.0.1", 1234)
    assert bus.parse(bus.DEFAULT_SPEC).port == 29536
    for bad in ("", "socketcan:", "socketcan:a:b", "socketcand:h:0", "socketcand:h:x", "udp:1", "socketcand:a:1:c:d",
                "socketcan:averyverylongname0"):
        with pytest.raises(bus.BusSpecError):
            bus.parse(bad)
