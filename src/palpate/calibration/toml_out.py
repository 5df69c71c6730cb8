"""A robot config as TOML text, with a comment on every fitted value (its standard error)."""

from __future__ import annotations

import math

from ..config import RobotConfig
from .params import param

__all__ = ["robot_toml"]

_ORDER = ("module", "chambers", "base", "tip", "environment", "mount", "pressure", "noise", "bias", "tracker", "pump")


def _val(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write non-finite value {v} to TOML")
        return repr(round(v, 12))
    if isinstance(v, (list, tuple)):
        if v and isinstance(v[0], (list, tuple)):
            return "[" + ", ".join(_val(x) for x in v) + "]"
        return "[" + ", ".join(_val(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _key_of(name: str) -> tuple[str, str]:
    """(table, key) of a calibration parameter in the config, or of a dotted ``table.key``."""
    if "." in name and "@" not in name:
        table, _, key = name.rpartition(".")
        if key[-2:] in ("_x", "_y", "_z"):
            key = key[:-2]  # one component of a vector or a rotation vector
        return table, key
    doc = param(name).doc
    first = doc.split(" ")[0].split(",")[0]
    table, _, key = first.partition(".")
    base, _, rec = name.partition("@")
    if rec:
        table = f"tracker.recordings.{rec}"
    return table, key


def robot_toml(robot: RobotConfig, header: str = "", fitted: dict[str, tuple[float, float, str]] | None = None) -> str:
    """TOML text of ``robot``. ``fitted``: parameter name (or a dotted ``table.key`` fitted
    outside the catalogue, e.g. ``mount.tip_mass_beyond``) → (value, standard error, unit);
    each becomes a comment beside its key (``# fitted: 1.2e5 ± 3e3 Pa``)."""
    d = robot.model_dump()
    notes: dict[tuple[str, str], list[str]] = {}
    for name, (v, se, unit) in (fitted or {}).items():
        notes.setdefault(_key_of(name), []).append(f"{name} = {v:.6g} ± {se:.2g} {unit}")
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    for table in _ORDER:
        sec = d.get(table)
        if sec is None:
            continue
        recs = sec.pop("recordings", None) if table == "tracker" else None
        lines += ["", f"[{table}]"]
        for k, v in sec.items():
            if v is None:
                continue
            note = notes.get((table, k))
            lines.append(f"{k} = {_val(v)}" + (f"  # fitted: {'; '.join(note)}" if note else ""))
        for rec, reg in (recs or {}).items():
            lines += ["", f"[tracker.recordings.{rec}]"]
            for k, v in reg.items():
                note = notes.get((f"tracker.recordings.{rec}", k))
                lines.append(f"{k} = {_val(v)}" + (f"  # fitted: {'; '.join(note)}" if note else ""))
    return "\n".join(lines) + "\n"
