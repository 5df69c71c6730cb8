"""The experiment manifest (``manifest.json``): the contract between the twin and the imaging.

:class:`Manifest` and :class:`ManifestRun` are frozen pydantic models, validated when
built: the twin (``palpate simulate``) writes one with :func:`manifest_json`, the imaging
reads one with :func:`read_manifest`. Required keys are required; a missing or wrong key
is a :class:`ManifestError` that names the file and the key. The keys are described in
docs/file-formats.md.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from ..config import StrictModel

__all__ = ["MANIFEST_FORMAT", "Manifest", "ManifestRun", "NoduleTruth", "ManifestError",
           "read_manifest", "manifest_json", "manifest_from_dict"]

MANIFEST_FORMAT = "palpate-experiment/1"


class ManifestError(ValueError):
    """A manifest that cannot be used; the message names the file and the key."""




class NoduleTruth(StrictModel):
    """The true nodule centre in phantom coordinates [m]."""

    x_t: float
    y_t: float


class ManifestRun(StrictModel):
    """One run of the experiment.

    Attributes
    ----------
    file : run file, relative to the manifest's directory
    scenario : actuation scenario (``I``, ``II``, ``III``, ``IV``)
    repeat : repeat number, from 1
    probe : ``"continuum"`` or ``"rigid"`` (selects the run-file layout)
    pass_x : lateral offset of the pass [m]: ``x_t = c_x + pass_x``
    line_x : the phantom line x_t [m] the pass follows; runs with the same ``line_x``
        (within 0.5 mm) form one pass of the maps. ``None``: each run's median x_t
        decides (docs/file-formats.md)
    pressures_atm, settled_pressures_atm : continuum runs: pressures before and after
        contact [atm] (for the record)
    indentation : rigid runs: the set indentation [m] (required for them)

    The other keys are the twin's per-run counts and, under a reality, its run-to-run
    draw (``reality``), for the record.
    """

    file: str = Field(min_length=1)
    scenario: str = Field(min_length=1)
    repeat: int = Field(ge=1)
    probe: Literal["continuum", "rigid"]
    pass_x: float
    line_x: float | None = None
    pressures_atm: list[float] | None = None
    settled_pressures_atm: list[float] | None = None
    indentation: float | None = None
    samples: int | None = None
    invalid_samples: int | None = None
    solver_failures: int | None = None
    saturated_samples: int | None = None
    off_phantom_samples: int | None = None
    contact_samples: int | None = None
    contact_time: float | None = None
    slider_start: float | None = None
    variation: dict[str, Any] | None = None
    reality: dict[str, Any] | None = None

    @model_validator(mode="after")
    def _rigid_has_indentation(self) -> ManifestRun:
        if self.probe == "rigid" and self.indentation is None:
            raise ValueError("a rigid-probe run needs 'indentation' [m]")
        return self


class Manifest(StrictModel):
    """A probing experiment: its runs and the set-up the imaging needs.

    Attributes
    ----------
    format : ``"palpate-experiment/1"``
    surface_height : ``h`` [m], the nominal surface plane ``z = h`` (required)
    runs : the runs, at least one
    slider_speed : ``V_y`` [m/s]; needed only for runs without a ``slider_y`` column
    robot : the robot config as a TOML-shaped object; ``None``: the built-in stiff-flop
    phantom : the twin's phantom config (its ``rigid_probe.sensor_offset`` [m] is used
        for rigid-probe runs), or ``None`` for real runs
    nodule : the true nodule centre, if known
    seed, noise, variation, generator, sample_rate, sim_status, summary : for the record
    reality : the twin's ``[reality]`` (docs/simulator.md §7): its table, the phantom's
        draw and the true robot simulated; absent for ``none`` and real runs
    """

    format: str
    generator: str | None = None
    seed: int | None = None
    noise: bool | None = None
    variation: bool | None = None
    robot: dict[str, Any] | None = None
    phantom: dict[str, Any] | None = None
    surface_height: float = Field(gt=0)
    slider_speed: float | None = Field(default=None, gt=0)
    sample_rate: float | None = Field(default=None, gt=0)
    nodule: NoduleTruth | None = None
    sim_status: dict[str, str] | None = None
    summary: dict[str, Any] | None = None
    reality: dict[str, Any] | None = None
    runs: list[ManifestRun] = Field(min_length=1)

    @property
    def rigid_sensor_offset(self) -> float | None:
        """The rigid probe's sensor offset above the contact [m], if the phantom gives it."""
        rp = (self.phantom or {}).get("rigid_probe") or {}
        off = rp.get("sensor_offset")
        return None if off is None else float(off)


def _format_errors(err: ValidationError, source: str) -> str:
    parts = []
    for e in err.errors():
        key = ".".join(str(x) for x in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "missing":
            msg = "missing required key"
        elif e["type"] == "extra_forbidden":
            msg = "unknown key (check its spelling; keys: docs/file-formats.md)"
        parts.append(f"[{key}] {msg}")
    return f"{source}: " + "; ".join(parts)


def manifest_from_dict(data: Any, source: str = "manifest") -> Manifest:
    """Validate a parsed manifest; :class:`ManifestError` names ``source`` and each bad key."""
    if not isinstance(data, dict):
        raise ManifestError(f"{source}: the manifest must be a JSON object")
    try:
        return Manifest.model_validate(data)
    except ValidationError as err:
        raise ManifestError(_format_errors(err, source)) from None


def read_manifest(path: str | Path) -> tuple[Manifest, list[str]]:
    """Read and validate ``manifest.json`` (or a directory holding one).

    Returns
    -------
    (manifest, warnings) : warnings such as an unexpected ``format``

    Raises
    ------
    ManifestError
        Missing file, invalid JSON, or a missing or bad key (named in the message).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "manifest.json"
    if not p.is_file():
        raise ManifestError(f"{p}: manifest not found")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ManifestError(f"{p}: not valid JSON: {err}") from None
    except UnicodeDecodeError as err:
        raise ManifestError(f"{p}: not a UTF-8 text file ({err.reason})") from None
    man = manifest_from_dict(data, str(p))
    warns = []
    if man.format != MANIFEST_FORMAT:
        warns.append(f"{p.name}: format is {man.format!r}, expected {MANIFEST_FORMAT!r}; read anyway")
    return man, warns


def manifest_json(man: Manifest) -> str:
    """The manifest as written by the twin: the keys that were set, in schema order."""
    return json.dumps(man.model_dump(mode="json", exclude_unset=True), indent=2,
                      allow_nan=False) + "\n"
