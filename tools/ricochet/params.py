"""Robot physical parameters: the one file firmware/config/robot.json, read here for Python and turned
into a C header for the firmware (python3 -m ricochet.params --c-header OUT). Standard library only, so the
C build needs no virtual environment."""
import argparse
import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

PARAMS_FILE = Path(__file__).resolve().parents[2] / "firmware" / "config" / "robot.json"
VERSION = 1


@dataclass(frozen=True)
class Robot:
    m1: float
    l1: float
    lc1: float  # from gripper 1
    I1: float
    m2: float
    l2: float
    lc2: float  # from the shoulder
    I2: float
    g: float
    tau_max: float
    rate_max: float
    theta2_max: float
    # measured on the bench, optional (0 = ideal): the jaws' closing time (the firmware commands the close this
    # long before the catch) and the motor's first-order torque lag
    grip_close_s: float = 0.0
    motor_lag_s: float = 0.0

    @property
    def M(self):
        return self.m1 + self.m2

    @property
    def P(self):
        return self.m1 * self.lc1 + self.m2 * self.l1

    @property
    def Q(self):
        return self.m2 * self.lc2

    def swapped(self):
        """The same robot seen from gripper 2 (after a catch the links change roles)."""
        return replace(self, m1=self.m2, l1=self.l2, lc1=self.l2 - self.lc2, I1=self.I2,
                       m2=self.m1, l2=self.l1, lc2=self.l1 - self.lc1, I2=self.I1)


class ParamError(ValueError):
    pass


# optional keys: name -> largest value (s)
OPTIONAL = {"grip_close_s": 0.1, "motor_lag_s": 0.05}


def validate(d):
    """Return a Robot from a dict, or raise ParamError naming the bad value."""
    if d.get("version") != VERSION:
        raise ParamError(f"robot parameters: version {d.get('version')!r}, expected {VERSION}")
    names = [f.name for f in fields(Robot)]
    unknown = sorted(k for k in d if k not in names and k not in ("version", "_doc"))
    if unknown:
        raise ParamError(f"robot parameters: unknown key(s) {', '.join(unknown)}")
    vals = {}
    for n, top in OPTIONAL.items():
        v = d.get(n, 0.0)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or not 0 <= v <= top:
            raise ParamError(f"robot parameters: {n} = {v!r} must be a number in 0..{top}")
        vals[n] = float(v)
    for n in names:
        if n in OPTIONAL:
            continue
        v = d.get(n)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
            raise ParamError(f"robot parameters: {n} = {v!r} must be a finite number > 0")
        vals[n] = float(v)
    r = Robot(**vals)
    if not r.lc1 <= r.l1 or not r.lc2 <= r.l2:
        raise ParamError("robot parameters: a link's CoM (lc1, lc2) must lie on the link (<= its length)")
    if r.theta2_max > math.pi:
        raise ParamError("robot parameters: theta2_max must be <= pi")
    return r


def load(path=PARAMS_FILE):
    with open(path) as f:
        return validate(json.load(f))



def from_identified(belief, A, C, P, Q):
    """The robot an identification on the bar stands for (firmware/src/ident.c, rc_ident_robot: its base parameters
    A, C, P, Q with the belief's m2, total mass and link lengths closing the direction no swing sees), hanging from
    gripper 1 as the belief does; ValueError when it is not a physical robot."""
    M, m2, l1, l2 = belief.M, belief.m2, belief.l1, belief.l2
    m1 = M - m2
    lc2 = Q / m2
    lc1 = (P - m2 * l1) / m1
    I2 = C - m2 * lc2 * lc2
    I1 = A - C - m1 * lc1 * lc1 - m2 * l1 * l1
    if not (0 < lc1 <= l1 and 0 < lc2 <= l2 and I1 > 0 and I2 > 0):
        raise ValueError(f"identified A={A:g} C={C:g} P={P:g} Q={Q:g} is not a physical robot")
    return replace(belief, m1=m1, m2=m2, lc1=lc1, lc2=lc2, I1=I1, I2=I2)


def swapped(r):
    """The same robot hanging from gripper 2 (link 2 is then link 1; CoM distances from the new gripper and the
    shoulder), as the firmware's swapped model (rc_ident_robot, rc_model_make)."""
    return replace(r, m1=r.m2, m2=r.m1, l1=r.l2, l2=r.l1, lc1=r.l2 - r.lc2, lc2=r.l1 - r.lc1, I1=r.I2, I2=r.I1)

def c_header(r):
    lines = ["/* Generated from firmware/config/robot.json by tools/ricochet/params.py: do not edit. */",
             "#ifndef RICOCHET_ROBOT_PARAMS_H", "#define RICOCHET_ROBOT_PARAMS_H", ""]
    for f in fields(Robot):
        lines.append(f"#define RC_ROBOT_{f.name.upper()} ({getattr(r, f.name)!r})")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--c-header", metavar="OUT", help="write the C header")
    ap.add_argument("--params", default=str(PARAMS_FILE))
    a = ap.parse_args(argv)
    r = load(a.params)
    if a.c_header:
        Path(a.c_header).write_text(c_header(r))
    else:
        print(r)


if __name__ == "__main__":
    main()
