"""The plan container: round trip, the golden vector, and every rule of docs/plan-container.md rejected by name."""
import json
import math
import struct
import zlib

import numpy as np
import pytest

from ricochet.can import container as C
from ricochet.plan import ncp
from conftest import REPO


@pytest.fixture(scope="module")
def fields(robot):
    return C.fields_from_plan(ncp.plan(3.5, 0.2, robot=robot), 77, 16, 20)


def reseal(buf):
    b = bytearray(buf)
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])))
    return bytes(b)


def test_round_trip(fields, robot):
    buf = C.encode(fields, robot)
    assert len(buf) == 80 + 8 * (16 + 20) + 4
    d = C.decode(buf, robot)
    assert d["plan_id"] == 77 and d["flags"] == C.FLAG_C1 and (d["n_takeoff"], d["n_flight"]) == (16, 20)
    for k in C._FLOAT_FIELDS:
        assert d[k] == pytest.approx(fields[k], rel=1e-6, abs=1e-6)
    assert np.allclose(d["fl_theta2"], fields["fl_theta2"], atol=1e-6)
    assert d["crc"] == zlib.crc32(buf[:-4])
    assert C.encode({**d, "flags": d["flags"]}, robot) == buf


def test_golden_vector(robot):
    buf = (REPO / "tests/golden/plan_v1.bin").read_bytes()
    doc = json.loads((REPO / "tests/golden/plan_v1.json").read_text())
    d = C.decode(buf, robot)
    for k, v in doc.items():
        if k != "_doc":
            assert d[k] == v, k
    assert C.golden(robot)[0] == buf                  # the planner still writes exactly this vector
    assert len(set(np.round(doc["fl_dtheta2"], 6))) > 10 and len(set(np.round(doc["to_slope"], 6))) > 10


@pytest.mark.parametrize("offset,value,field", [
    (0, struct.pack("<I", 0x12345678), "magic"), (4, struct.pack("<H", 2), "version"),
    (8, struct.pack("<I", 0), "plan_id"), (14, b"\x04", "flags"), (15, b"\x01", "reserved"),
])
def test_header_rules(fields, robot, offset, value, field):
    b = bytearray(C.encode(fields, robot))
    b[offset:offset + len(value)] = value
    with pytest.raises(C.ContainerError) as ei:
        C.decode(reseal(b), robot)
    assert ei.value.field == field


def test_length_and_crc(fields, robot):
    buf = C.encode(fields, robot)
    for bad in (buf[:-1], buf + b"\0", buf[:50]):
        with pytest.raises(C.ContainerError) as ei:
            C.decode(bad, robot)
        assert ei.value.field == "length"
    b = bytearray(buf)
    b[100] ^= 0x40
    with pytest.raises(C.ContainerError) as ei:
        C.decode(bytes(b), robot)
    assert ei.value.field == "crc"


@pytest.mark.parametrize("name", C._FLOAT_FIELDS)
def test_every_header_float_range_and_nan(fields, robot, name):
    lo, hi = C._ranges(robot)[name]
    for v in (hi + max(1e-3, abs(hi) * 1e-3), lo - max(1e-3, abs(lo) * 1e-3), float("nan"), float("inf")):
        with pytest.raises(C.ContainerError) as ei:
            C.encode({**fields, name: v}, robot)
        assert ei.value.field == name
        i = C._FLOAT_FIELDS.index(name)
        b = bytearray(C.encode(fields, robot))
        b[16 + 4 * i:20 + 4 * i] = struct.pack("<f", v)
        with pytest.raises(C.ContainerError) as ei:
            C.decode(reseal(b), robot)
        assert ei.value.field in (name, "theta10")


def test_float32_pi_is_inside_the_pi_bounds(fields, robot):
    buf = C.encode({**fields, "beta0": float(np.float32(math.pi / 2)), "theta1_to": -math.pi}, robot)
    assert C.decode(buf, robot)["theta1_to"] == float(np.float32(-math.pi))


def test_theta10_must_follow_theta1_to(fields, robot):
    with pytest.raises(C.ContainerError) as ei:
        C.encode({**fields, "theta1_to": fields["theta10"]}, robot)
    assert ei.value.field == "theta10"


def test_tables(fields, robot):
    for n in (1, 65):
        with pytest.raises(C.ContainerError) as ei:
            C.encode({**fields, "fl_theta2": np.zeros(n), "fl_dtheta2": np.zeros(n)}, robot)
        assert ei.value.field == "n_flight"
    with pytest.raises(C.ContainerError) as ei:
        C.encode({**fields, "to_slope": np.zeros(3)}, robot)
    assert ei.value.field == "to_slope"
    t = np.array(fields["fl_dtheta2"], float)
    t[5] = robot.rate_max * 1.01
    with pytest.raises(C.ContainerError) as ei:
        C.encode({**fields, "fl_dtheta2": t}, robot)
    assert ei.value.field == "fl_dtheta2[5]"
    t = np.array(fields["to_theta2"], float)
    t[2] = float("nan")
    with pytest.raises(C.ContainerError) as ei:
        C.encode({**fields, "to_theta2": t}, robot)
    assert ei.value.field == "to_theta2[2]"
    assert C.encode({**fields, "to_slope": np.full(16, 1e6)}, robot)   # slopes: finite is the only rule


def test_missing_field(fields, robot):
    f = dict(fields)
    del f["H0"]
    with pytest.raises(C.ContainerError) as ei:
        C.encode(f, robot)
    assert ei.value.field == "H0" and "missing" in str(ei.value)


def test_a_container_error_crosses_a_process_boundary():
    # raised in a planner process (ricochet robust, the traverse's pool) it must unpickle with its field and reason
    import pickle
    from ricochet.can.container import ContainerError
    e = pickle.loads(pickle.dumps(ContainerError("theta1f", "15.6 outside [-6.28, 12.57]")))
    assert isinstance(e, ContainerError) and e.field == "theta1f" and "15.6" in str(e)
