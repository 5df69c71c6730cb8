"""The one strict base of every config model, and finding and reading config files.

Every config of palpate (robot, phantom, reality, study, imaging settings, manifest) is a
:class:`StrictModel`: unknown keys are errors, models are frozen, ``inf``/``nan`` refused.
:func:`validate_config` builds one from a parsed mapping and raises :class:`ConfigError`
naming the file (``source``) and the key; :func:`read_config_toml` reads a file or a
built-in config by name.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

__all__ = ["ConfigError", "StrictModel", "validate_config", "format_validation", "builtin_names",
           "builtin_config_path", "builtin_robot_path", "read_config_toml"]

#: the configs shipped with the package
_CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the file and key."""


class _KeyProblem(ValueError):
    """A cross-field check that failed; ``key`` names the offending key.

    ``key`` is relative to the table whose validator raised it (``"braid_angle"`` in
    ``[chambers]``) or dotted from the top level (``"chambers.offset"``), so the
    message can point at the key rather than at the table.
    """

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class StrictModel(BaseModel):
    """The one base of every config model (robot, phantom, imaging settings).

    Unknown keys are errors (a misspelt key must not fall back to a default), models
    are frozen, and ``inf`` / ``nan`` are refused: for a length or a modulus they are a
    typo, not a value. Report its :class:`~pydantic.ValidationError` with
    :func:`format_validation`.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)



#: the table that marks a shipped config as one of its kind (for the list in an error)
_KIND_TABLE = {"robot": "module", "phantom": "scenarios", "study": "area"}


def builtin_names(kind: str = "robot", pattern: str = "*.toml") -> list[str]:
    """Names of the configs of this kind shipped with the package (sorted)."""
    table = _KIND_TABLE.get(kind)
    names = []
    for q in sorted(_CONFIG_DIR.glob(pattern)):
        if table is not None:
            try:
                if table not in tomllib.loads(q.read_text(encoding="utf-8")):
                    continue
            except (OSError, tomllib.TOMLDecodeError):
                continue
        names.append(q.stem)
    return names


def builtin_config_path(name: str, kind: str = "robot", pattern: str = "*.toml") -> Path:
    """Path of a config shipped with the package; ``kind`` and ``pattern`` name the family."""
    p = _CONFIG_DIR / f"{name}.toml"
    if not p.exists():
        avail = ", ".join(builtin_names(kind, pattern))
        raise ConfigError(f"no built-in {kind} named {name!r}; available: {avail}")
    return p


def builtin_robot_path(name: str = "stiff-flop") -> Path:
    """Path of a robot config shipped with the package (``stiff-flop``)."""
    return builtin_config_path(name, "robot")


def read_config_toml(path: str | Path, kind: str) -> tuple[dict[str, Any], Path]:
    """Parse a config TOML file, or a built-in one given by name; errors name the file.

    Returns the parsed mapping and the path it came from.
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and (_CONFIG_DIR / f"{p.name}.toml").exists():
        p = _CONFIG_DIR / f"{p.name}.toml"
    if not p.exists():
        hint = ""
        if p.suffix == "" and p.parent == Path("."):  # a name, not a path: perhaps a mistyped built-in
            names = builtin_names(kind)
            close = difflib.get_close_matches(p.name, names, n=1)
            hint = (f" and no built-in {kind} of that name" + (f" (did you mean {close[0]!r}?)" if close else "")
                    + f"; built-in {kind}s: {', '.join(names)}")
        raise ConfigError(f"{path}: {kind} config file not found{hint}")
    if p.is_dir():
        raise ConfigError(f"{p}: is a directory, expected a {kind} config (.toml) file")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8")), p
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{p}: not valid TOML: {err}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file, expected a {kind} config (.toml)") from None
    except OSError as err:
        raise ConfigError(f"{p}: cannot read {kind} config: {err.strerror}") from None


_KEY_PREFIX = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*): (.*)$", re.DOTALL)


def format_validation(err: ValidationError, source: str) -> str:
    """One line per problem, ``SOURCE: [table.key] message``, for every config model.

    A validator names the key it is about by raising :class:`_KeyProblem`, or by
    starting its message with ``key: ``.
    """
    lines = []
    for e in err.errors():
        loc = [str(x) for x in e["loc"]]
        msg = e["msg"].removeprefix("Value error, ")
        problem = (e.get("ctx") or {}).get("error")
        prefixed = _KEY_PREFIX.match(msg) if e["type"] == "value_error" else None
        if isinstance(problem, _KeyProblem):
            loc.append(problem.key)
        elif prefixed:
            loc.append(prefixed.group(1))
            msg = prefixed.group(2)
        elif e["type"] not in ("missing", "extra_forbidden") and not isinstance(
            e.get("input"), (dict, list, tuple)
        ):
            msg += f" (got {e['input']!r})"  # show the offending value itself
        key = ".".join(loc) or "(top level)"
        lines.append(f"{source}: [{key}] {msg}")
    return "\n".join(lines)


M = TypeVar("M", bound=BaseModel)


def validate_config(model: type[M], data: Any, source: str = "<dict>") -> M:
    """Build ``model`` from a parsed mapping; a problem raises :class:`ConfigError`, one
    line per key, each ``SOURCE: [table.key] message`` (see :func:`format_validation`)."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation(err, source)) from None
