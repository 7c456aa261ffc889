"""Encode and decode the plan container, version 1, exactly as docs/plan-container.md lays it out (the one source of
the layout; the C decoder is firmware/src/plan.c, the shared golden vector tests/golden/plan_v1.bin + .json).

encode(fields) -> bytes and decode(bytes) -> dict validate every rule of the document and raise ContainerError
naming the field. Ranges are checked on the float32 values actually stored, against float32 bounds, as the firmware
does. Joint limits (theta2_max, rate_max) come from the robot parameter file (ricochet.params).
"""
import math
import struct
import zlib

import numpy as np

from ricochet.params import load

MAGIC = 0x4C504352
VERSION = 1
HEADER_BYTES = 80
TABLE_MAX = 64
FLAG_C1 = 0x01
FLAG_ON_THE_WAY = 0x02   # the take-off starts at the catch before it, on its forward swing

_HEAD = struct.Struct("<IHHIBBBB")          # magic, version, length, plan_id, n_takeoff, n_flight, flags, reserved
_FLOAT_FIELDS = ("d", "h", "k", "b", "e_pump", "theta1_to", "theta10", "theta20", "dtheta10", "dtheta20",
                 "theta1f", "theta2f", "tf", "v0", "beta0", "H0")
_TABLES = ("to_theta2", "to_slope", "fl_theta2", "fl_dtheta2")


class ContainerError(ValueError):
    """A container rule is broken; .field names the field, .reason says how."""

    def __init__(self, field, reason):
        super().__init__(f"plan container: {field}: {reason}")
        self.field = field
        self.reason = reason

    def __reduce__(self):   # so it crosses a process pool (the default pickles only the message)
        return ContainerError, (self.field, self.reason)


def _f32(x):
    return float(np.float32(x))


def field_range(robot, name):
    """The documented [lo, hi] of header float `name` (docs/plan-container.md), as float32."""
    return _ranges(robot)[name]


def _ranges(robot):
    """Documented [lo, hi] of each header float (inclusive), as float32; the joint limits from the robot file."""
    pi, t2, rm = math.pi, robot.theta2_max, robot.rate_max
    r = {"d": (0.5, 10.0), "h": (-2.0, 2.0), "k": (-2.0, 2.0), "b": (-1.0, 1.0), "e_pump": (0.0, 200.0),
         "theta1_to": (-pi, pi), "theta10": (-pi, pi), "theta20": (-t2, t2), "dtheta10": (-30.0, 30.0),
         "dtheta20": (-rm, rm), "theta1f": (-2 * pi, 4 * pi), "theta2f": (-t2, t2), "tf": (0.05, 3.0),
         "v0": (0.0, 20.0), "beta0": (-pi / 2, pi / 2), "H0": (-50.0, 50.0)}
    return {k: (_f32(lo), _f32(hi)) for k, (lo, hi) in r.items()}


def length_for(n_takeoff, n_flight):
    return HEADER_BYTES + 8 * (n_takeoff + n_flight) + 4


def _check_values(vals, tables, flags, reserved, plan_id, robot):
    """Every rule after the framing: the same checks for encode (before packing) and decode (after CRC)."""
    if plan_id == 0:
        raise ContainerError("plan_id", "must be != 0")
    if flags & ~(FLAG_C1 | FLAG_ON_THE_WAY):
        raise ContainerError("flags", f"0x{flags:02x}: only bits 0 (C1 flight profile) and 1 (take-off on the way) "
                                      f"are defined")
    if reserved != 0:
        raise ContainerError("reserved", f"{reserved}: must be 0")
    for name, (lo, hi) in _ranges(robot).items():
        v = vals[name]
        if not math.isfinite(v):
            raise ContainerError(name, f"{v} is not finite")
        if not lo <= v <= hi:
            raise ContainerError(name, f"{v:.9g} outside [{lo:.9g}, {hi:.9g}]")
    if not vals["theta10"] > vals["theta1_to"]:
        raise ContainerError("theta10", f"{vals['theta10']:.9g} must exceed theta1_to = {vals['theta1_to']:.9g}")
    t2, rm = _f32(robot.theta2_max), _f32(robot.rate_max)
    for name in _TABLES:
        a = tables[name]
        bad = np.nonzero(~np.isfinite(a))[0]
        if bad.size:
            raise ContainerError(f"{name}[{bad[0]}]", f"{a[bad[0]]} is not finite")
        lim = {"to_theta2": t2, "fl_theta2": t2, "fl_dtheta2": rm}.get(name)
        if lim is not None:
            over = np.nonzero(np.abs(a) > lim)[0]
            if over.size:
                raise ContainerError(f"{name}[{over[0]}]", f"{a[over[0]]:.9g} outside +-{lim:.9g}")


def encode(fields, robot=None):
    """bytes of a version-1 container from a dict with plan_id, flags (or profile "c1"/"half_sine"), the header
    floats of docs/plan-container.md and the four tables (sequences; n_takeoff / n_flight follow from them)."""
    robot = robot or load()
    for name in ("plan_id",) + _FLOAT_FIELDS + _TABLES:
        if name not in fields:
            raise ContainerError(name, "missing")
    if "flags" in fields:
        flags = int(fields["flags"])
    elif fields.get("profile") in ("c1", "half_sine"):
        flags = FLAG_C1 if fields["profile"] == "c1" else 0
    else:
        raise ContainerError("flags", "missing (give flags, or profile 'c1' / 'half_sine')")
    plan_id = fields["plan_id"]
    if not isinstance(plan_id, (int, np.integer)) or not 0 <= int(plan_id) <= 0xFFFFFFFF:
        raise ContainerError("plan_id", f"{plan_id!r} is not a u32")
    tables = {}
    for name in _TABLES:
        try:
            tables[name] = np.asarray(fields[name], dtype=np.float64).astype(np.float32)
        except (TypeError, ValueError):
            raise ContainerError(name, "is not a sequence of numbers") from None
        if tables[name].ndim != 1:
            raise ContainerError(name, "must be one-dimensional")
    n_to, n_fl = tables["to_theta2"].size, tables["fl_theta2"].size
    if tables["to_slope"].size != n_to:
        raise ContainerError("to_slope", f"{tables['to_slope'].size} samples, to_theta2 has {n_to}")
    if tables["fl_dtheta2"].size != n_fl:
        raise ContainerError("fl_dtheta2", f"{tables['fl_dtheta2'].size} samples, fl_theta2 has {n_fl}")
    if not 2 <= n_to <= TABLE_MAX:
        raise ContainerError("n_takeoff", f"{n_to} samples, must be 2..{TABLE_MAX}")
    if not 2 <= n_fl <= TABLE_MAX:
        raise ContainerError("n_flight", f"{n_fl} samples, must be 2..{TABLE_MAX}")
    vals = {}
    for name in _FLOAT_FIELDS:
        try:
            vals[name] = _f32(fields[name])
        except (TypeError, ValueError):
            raise ContainerError(name, f"{fields[name]!r} is not a number") from None
    _check_values(vals, tables, flags, 0, int(plan_id), robot)
    length = length_for(n_to, n_fl)
    body = _HEAD.pack(MAGIC, VERSION, length, int(plan_id), n_to, n_fl, flags, 0)
    body += struct.pack("<16f", *(vals[n] for n in _FLOAT_FIELDS))
    body += b"".join(tables[n].astype("<f4").tobytes() for n in _TABLES)
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def decode(buf, robot=None):
    """dict of every field of a version-1 container (tables as lists of floats, plus crc), or ContainerError."""
    robot = robot or load()
    buf = bytes(buf)
    if len(buf) < HEADER_BYTES + 4:
        raise ContainerError("length", f"{len(buf)} bytes, shorter than a header and a CRC")
    magic, version, length, plan_id, n_to, n_fl, flags, reserved = _HEAD.unpack_from(buf, 0)
    if magic != MAGIC:
        raise ContainerError("magic", f"0x{magic:08x}, expected 0x{MAGIC:08x}")
    if version != VERSION:
        raise ContainerError("version", f"{version}, expected {VERSION}")
    if length != len(buf):
        raise ContainerError("length", f"header says {length}, got {len(buf)} bytes")
    if not (2 <= n_to <= TABLE_MAX and 2 <= n_fl <= TABLE_MAX):
        name = "n_takeoff" if not 2 <= n_to <= TABLE_MAX else "n_flight"
        raise ContainerError(name, f"{n_to if name == 'n_takeoff' else n_fl} samples, must be 2..{TABLE_MAX}")
    if length != length_for(n_to, n_fl):
        raise ContainerError("length", f"{length}, but the tables need {length_for(n_to, n_fl)}")
    crc = struct.unpack_from("<I", buf, length - 4)[0]
    if crc != zlib.crc32(buf[:length - 4]) & 0xFFFFFFFF:
        raise ContainerError("crc", f"0x{crc:08x} does not match the contents")
    vals = dict(zip(_FLOAT_FIELDS, (float(x) for x in struct.unpack_from("<16f", buf, 16))))
    tables, off = {}, HEADER_BYTES
    for name, n in zip(_TABLES, (n_to, n_to, n_fl, n_fl)):
        tables[name] = np.frombuffer(buf, dtype="<f4", count=n, offset=off).astype(np.float32)
        off += 4 * n
    _check_values(vals, tables, flags, reserved, plan_id, robot)
    out = {"magic": magic, "version": version, "length": length, "plan_id": plan_id, "n_takeoff": n_to,
           "n_flight": n_fl, "flags": flags, "reserved": reserved, **vals}
    out.update({n: [float(x) for x in tables[n]] for n in _TABLES})
    out["crc"] = crc
    return out


def fields_from_plan(plan, plan_id, n_takeoff=32, n_flight=32, theta1_to=None, kind=None):
    """The container fields of a planner result: header floats from the plan, the take-off constraint table
    (ricochet.plan.profiles.takeoff_table) and the flight table of the plan's own profile
    (ricochet.plan.profiles.table)."""
    from ricochet.plan import profiles
    kind = kind or plan.profile
    th1, phi, slope = profiles.takeoff_table(plan, n_takeoff, theta1_to)
    _, th2, dth2 = profiles.table(plan, n_flight, kind)
    f = {n: float(getattr(plan, n)) for n in _FLOAT_FIELDS if n not in ("theta1_to",)}
    f.update(plan_id=int(plan_id), profile=kind, theta1_to=float(th1[0]), to_theta2=phi, to_slope=slope,
             fl_theta2=th2, fl_dtheta2=dth2)
    return f


# ---------------------------------------------------------------- the golden vector shared with the C tests

GOLDEN_COURSE = dict(d=4.0, h=0.25, plan_id=0x5EED0001, n_takeoff=24, n_flight=40)


def golden(robot=None):
    """(bytes, json dict) of the golden vector: a default-mode plan for GOLDEN_COURSE, with its decoded fields
    (float32 values written as the doubles they equal, so C can compare them exactly)."""
    import json
    from ricochet.plan import ncp
    robot = robot or load()
    g = GOLDEN_COURSE
    p = ncp.plan(g["d"], g["h"], robot=robot)
    buf = encode(fields_from_plan(p, g["plan_id"], g["n_takeoff"], g["n_flight"]), robot)
    doc = {"_doc": "Golden plan container v1 (docs/plan-container.md): plan_v1.bin decoded field by field. Written "
                   "by `python -m ricochet.can.container --golden tests/golden` from a default-mode plan "
                   f"(d = {g['d']} m, h = {g['h']} m, TABLE I robot). Floats are the stored float32 values.",
           **decode(buf, robot)}
    json.dumps(doc)  # must serialise
    return buf, doc


def main(argv=None):
    import argparse
    import json
    from pathlib import Path
    ap = argparse.ArgumentParser(description="plan container tools")
    ap.add_argument("--golden", metavar="DIR", help="write plan_v1.bin and plan_v1.json to DIR")
    a = ap.parse_args(argv)
    if a.golden:
        buf, doc = golden()
        d = Path(a.golden)
        d.mkdir(parents=True, exist_ok=True)
        (d / "plan_v1.bin").write_bytes(buf)
        (d / "plan_v1.json").write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {d / 'plan_v1.bin'} ({len(buf)} bytes) and {d / 'plan_v1.json'}")


if __name__ == "__main__":
    main()
