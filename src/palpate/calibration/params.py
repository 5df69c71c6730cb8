"""The quantities a calibration can fit, and how a vector of them becomes a robot config.

Each :class:`Param` names one scalar, its unit, a typical size (the fit works in units of
it) and whether changing it needs the rod model re-run (``kind``). Tracker parameters
belong to the rig (``tracker_rx``: the ``[tracker]`` table) or to a remount named in the
calibration (``tracker_rx@NoLoad``: ``[tracker.recordings.NoLoad]``), never to a file name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import RobotConfig, robot_from_dict
from .setup import rotation_from_vector, vector_from_rotation

__all__ = ["Param", "CATALOGUE", "param", "values_of", "apply_values", "tracker_names"]

# kind: "model" re-runs shooting and forward; "input" re-runs the forward estimator only;
# "cheap" changes only how a measurement is compared.


@dataclass(frozen=True)
class Param:
    name: str
    unit: str
    scale: float
    kind: str
    doc: str
    lower: float = -np.inf
    upper: float = np.inf


_AX = "xyz"
_BIAS = ("fx", "fy", "fz", "mx", "my", "mz")


def _catalogue() -> dict[str, Param]:
    c = [
        Param("youngs_modulus", "Pa", 1e4, "model", "module.youngs_modulus (G = E/3 held)", 1e3, 1e7),
        Param("stiffening", "-", 1.0, "model", "module.stiffening, beta of the strain-stiffening law", 0.0, 1e3),
        Param("layout_angle", "deg", 1.0, "model", "chambers.layout_angle", -180, 180),
        Param("tip_mass", "kg", 1e-3, "model", "tip.mass (tip body and whatever hangs from it)", 0.0, 1.0),
        Param("base_length", "m", 1e-2, "model", "base.length, sensor origin to module base", 0.0, 1.0),
        Param("tip_length", "m", 1e-2, "model", "tip.length, module tip to contact point", 0.0, 1.0),
        *[Param(f"pressure_offset{k + 1}", "Pa", 300.0, "model", f"pressure.offsets[{k}]") for k in range(3)],
        *[Param(f"mount_r{a}", "deg", 1.0, "input", f"mount.rotation, rotation vector {a}") for a in _AX],
        *[Param(f"mount_o{a}", "m", 1e-3, "input", f"mount.offset {a}") for a in _AX],
        Param("force_scale", "-", 0.05, "input", "mount.force_scale", 0.1, 10),
        Param("moment_scale", "-", 0.05, "input", "mount.moment_scale", 0.1, 10),
        *[Param(f"base_gain_{a}{b}", "-", 0.05, "input", f"mount.force_gain, row {a} column {b}")
          for a in _AX for b in _AX],
        *[Param(f"base_bias_{b}", "N" if b[0] == "f" else "N·m", 0.01 if b[0] == "f" else 3e-4, "input",
                f"bias.base {b} beyond the model's free-hanging reading") for b in _BIAS],
        *[Param(f"tip_r{a}", "deg", 1.0, "cheap", f"mount.tip_rotation, rotation vector {a}") for a in _AX],
        Param("tip_cap_mass", "kg", 1e-3, "cheap", "mount.tip_mass_beyond, the cap beyond the tip sensor", 0.0, 1.0),
        *[Param(f"tip_bias_{b}", "N" if b[0] == "f" else "N·m", 0.01 if b[0] == "f" else 3e-4, "cheap",
                f"bias.tip {b}") for b in _BIAS],
    ]
    return {p.name: p for p in c}


CATALOGUE = _catalogue()

_TRACKER = {
    **{f"tracker_r{a}": Param(f"tracker_r{a}", "deg", 1.0, "cheap", f"tracker.rotation, rotation vector {a}")
       for a in _AX},
    **{f"tracker_o{a}": Param(f"tracker_o{a}", "m", 1e-3, "cheap", f"tracker.offset {a}") for a in _AX},
    **{f"tracker_s{a}": Param(f"tracker_s{a}", "m", 1e-3, "cheap", f"tracker.tip_sensor_offset {a}")
       for a in _AX},
    **{f"tracker_q{a}": Param(f"tracker_q{a}", "deg", 1.0, "cheap",
                              f"tracker.tip_sensor_rotation, rotation vector {a}") for a in _AX},
}


def tracker_names(registration: str | None = None, orientation: bool = True) -> list[str]:
    """Names of the rig's (``registration`` None) or one remount's tracker-registration parameters."""
    keys = [k for k in _TRACKER if orientation or not k.startswith("tracker_q")]
    return [k if registration is None else f"{k}@{registration}" for k in keys]


GAIN_NAMES = [f"base_gain_{a}{b}" for a in _AX for b in _AX]


def param(name: str) -> Param:
    """The :class:`Param` of ``name`` (``tracker_*@REC`` included); KeyError names the choices."""
    if name in CATALOGUE:
        return CATALOGUE[name]
    base, _, rec = name.partition("@")
    if base in _TRACKER:
        p = _TRACKER[base]
        return Param(name, p.unit, p.scale, p.kind, f"{p.doc}" + (f" ({rec})" if rec else ""), p.lower, p.upper)
    raise KeyError(f"unknown calibration parameter {name!r}; known: {', '.join(CATALOGUE)}, "
                   f"{', '.join(_TRACKER)} (the rig), {', '.join(k + '@REMOUNT' for k in _TRACKER)}")


def _registration(data: dict, rec: str | None) -> dict:
    trk = data.get("tracker")
    if trk is None:
        # a remount alone does not calibrate the rig's own table
        trk = data["tracker"] = {} if rec is None else {"calibrated": False}
    if rec is None:
        return trk
    regs = trk.setdefault("recordings", {})
    return regs.setdefault(rec, {})


def _current_registration(robot: RobotConfig, rec: str | None):
    if robot.tracker is None:
        return None
    if rec is None:
        return robot.tracker  # its fields are the rig's registration, calibrated or not
    return robot.tracker.recordings.get(rec)


def values_of(robot: RobotConfig, names: list[str]) -> np.ndarray:
    """Current values of ``names`` in ``robot`` (the fit's starting point)."""
    d = robot.model_dump()
    out = []
    for n in names:
        out.append(_get(d, robot, n))
    return np.array(out, dtype=float)


def _get(d: dict, robot: RobotConfig, n: str) -> float:
    base, _, rec = n.partition("@")
    if base in _TRACKER:
        reg = _current_registration(robot, rec or None)
        key = base[len("tracker_")]
        ax = _AX.index(base[-1])
        if reg is None:
            return 0.0
        if key == "r":
            return math.degrees(vector_from_rotation(reg.rotation)[ax])
        if key == "q":
            return math.degrees(vector_from_rotation(reg.tip_sensor_rotation)[ax])
        if key == "o":
            return reg.offset[ax]
        return reg.tip_sensor_offset[ax]
    simple = {"youngs_modulus": ("module", "youngs_modulus"), "stiffening": ("module", "stiffening"),
              "tip_mass": ("tip", "mass"), "base_length": ("base", "length"), "tip_length": ("tip", "length"),
              "force_scale": ("mount", "force_scale"), "moment_scale": ("mount", "moment_scale")}
    if n in simple:
        a, b = simple[n]
        return float(d[a][b])
    if n == "layout_angle":
        return float(d["chambers"]["layout_angle"]) if d.get("chambers") else 0.0
    if n.startswith("pressure_offset"):
        return float(d["pressure"]["offsets"][int(n[-1]) - 1])
    if n.startswith("mount_r"):
        return math.degrees(vector_from_rotation(d["mount"]["rotation"])[_AX.index(n[-1])])
    if n.startswith("tip_r"):
        return math.degrees(vector_from_rotation(d["mount"]["tip_rotation"])[_AX.index(n[-1])])
    if n.startswith("mount_o"):
        return float(d["mount"]["offset"][_AX.index(n[-1])])
    if n.startswith("base_gain_"):
        return float(d["mount"]["force_gain"][_AX.index(n[-2])][_AX.index(n[-1])])
    if n.startswith("base_bias_"):
        return 0.0  # beyond the model's free-hanging reading, which the fit adds itself
    if n.startswith("tip_bias_"):
        return float(d["bias"]["tip"][_BIAS.index(n[len("tip_bias_"):])])
    if n == "tip_cap_mass":
        return float(d["mount"]["tip_mass_beyond"])
    raise KeyError(n)


def apply_values(robot: RobotConfig, names: list[str], values, base_rest: np.ndarray | None = None) -> RobotConfig:
    """A copy of ``robot`` with the parameters ``names`` set to ``values``.

    ``base_rest`` (6,): the model's free-hanging base reading (base frame, about the
    backbone's base point); the base bias becomes that reading in the sensor frame plus
    the ``base_bias_*`` values (the recording was biased at rest, docs/file-formats.md).
    """
    d: dict[str, Any] = robot.model_dump()
    if d.get("tracker") is None:
        d["tracker"] = None
    vals = dict(zip(names, (float(v) for v in values), strict=True))
    rot = {"mount_r": None, "tip_r": None}
    bias_delta = np.zeros(6)
    tvecs: dict = {}
    for n, v in vals.items():
        base, _, rec = n.partition("@")
        if base in _TRACKER:
            reg = _registration(d, rec or None)
            if rec == "":
                reg["calibrated"] = True
            cur = _current_registration(robot, rec or None)
            key, ax = base[len("tracker_")], _AX.index(base[-1])
            field = {"r": "rotation", "q": "tip_sensor_rotation", "o": "offset", "s": "tip_sensor_offset"}[key]
            if field not in reg:
                reg[field] = list(np.asarray(getattr(cur, field)).tolist()) if cur is not None else (
                    np.eye(3).tolist() if key in "rq" else [0.0, 0.0, 0.0])
            if key in "rq":
                # the whole rotation vector is set before one conversion: near a half turn the
                # vector of a matrix can come back as another equivalent one, and components
                # set one by one across conversions would mix the two
                slot = (rec, field)
                if slot not in tvecs:
                    tvecs[slot] = (reg, vector_from_rotation(reg[field]))
                tvecs[slot][1][ax] = math.radians(v)
            else:
                vec = list(reg[field])
                vec[ax] = v
                reg[field] = vec
            continue
        if n == "youngs_modulus":
            d["module"]["youngs_modulus"] = v
            d["module"]["shear_modulus"] = v / 3.0
        elif n == "stiffening":
            d["module"]["stiffening"] = v
        elif n == "layout_angle":
            d["chambers"]["layout_angle"] = v
        elif n == "tip_mass":
            d["tip"]["mass"] = v
        elif n == "base_length":
            d["base"]["length"] = v
        elif n == "tip_length":
            d["tip"]["length"] = v
        elif n in ("force_scale", "moment_scale"):
            d["mount"][n] = v
        elif n.startswith("pressure_offset"):
            offs = list(d["pressure"]["offsets"])
            offs[int(n[-1]) - 1] = v
            d["pressure"]["offsets"] = offs
        elif n.startswith(("mount_r", "tip_r")):
            key = "mount_r" if n.startswith("mount_r") else "tip_r"
            field = "rotation" if key == "mount_r" else "tip_rotation"
            if rot[key] is None:
                rot[key] = vector_from_rotation(d["mount"][field])
            rot[key][_AX.index(n[-1])] = math.radians(v)
        elif n.startswith("mount_o"):
            offs = list(d["mount"]["offset"])
            offs[_AX.index(n[-1])] = v
            d["mount"]["offset"] = offs
        elif n.startswith("base_gain_"):
            k = [list(row) for row in d["mount"]["force_gain"]]
            k[_AX.index(n[-2])][_AX.index(n[-1])] = v
            d["mount"]["force_gain"] = k
        elif n.startswith("base_bias_"):
            bias_delta[_BIAS.index(n[len("base_bias_"):])] = v
        elif n == "tip_cap_mass":
            d["mount"]["tip_mass_beyond"] = v
        elif n.startswith("tip_bias_"):
            b = list(d["bias"]["tip"])
            b[_BIAS.index(n[len("tip_bias_"):])] = v
            d["bias"]["tip"] = b
        else:
            raise KeyError(n)
    for (_, field), (reg, vec) in tvecs.items():
        reg[field] = rotation_from_vector(vec).tolist()
    if rot["mount_r"] is not None:
        d["mount"]["rotation"] = rotation_from_vector(rot["mount_r"]).tolist()
    if rot["tip_r"] is not None:
        d["mount"]["tip_rotation"] = rotation_from_vector(rot["tip_r"]).tolist()
    if base_rest is not None:
        m = d["mount"]
        R = np.asarray(m["rotation"])
        F0, M0 = np.asarray(base_rest[:3]), np.asarray(base_rest[3:])
        fs = np.linalg.solve(np.asarray(m["force_gain"]), R.T @ F0) / m["force_scale"]
        ms = R.T @ (M0 - np.cross(np.asarray(m["offset"]), F0)) / m["moment_scale"]
        d["bias"]["base"] = (np.concatenate([fs, ms]) + bias_delta).tolist()
    if d.get("tracker") is not None:
        d["tracker"].setdefault("recordings", {})
    return robot_from_dict(d, "<calibration>")
