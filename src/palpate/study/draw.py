"""Random phantoms from a seed: what phantom ``i`` of a study holds.

The draws of phantom ``i`` use their own generator, ``numpy.random.default_rng([seed,
i])`` (a SeedSequence keyed by the pair), so they depend on ``(seed, i)`` only: the
same whatever the number of phantoms, their order, or the number of workers.
Pure functions; nothing here touches files.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..config import validate_config
from ..sim import PhantomConfig
from .config import NUTS, StudyConfig

__all__ = ["PhantomDraw", "draw_phantom", "build_phantom", "check_area"]


@dataclass(frozen=True)
class PhantomDraw:
    """The random content of one phantom (lengths in m, angles in degrees, modulus in Pa).

    ``nodule`` False leaves ``size``, ``depth``, ``rotation``, ``x_t``, ``y_t`` at their
    drawn values but unused (each phantom makes the same number of draws, so adding a
    field later keeps the others). Same for the hump.
    """

    index: int
    nodule: bool
    x_t: float
    y_t: float
    depth: float
    size: str
    rotation: float
    youngs_modulus: float
    hump: bool
    hump_x: float
    hump_y: float
    hump_height: float
    hump_width: float

    def to_dict(self) -> dict:
        return asdict(self)


def draw_phantom(cfg: StudyConfig, seed: int, index: int, base_modulus: float) -> PhantomDraw:
    """Draw phantom ``index`` of the study with ``seed``.

    Parameters
    ----------
    cfg : the study ranges
    seed, index : non-negative integers; the draw depends on these two only
    base_modulus : [Pa] the base phantom's Young's modulus (scaled by U(1 ± r))
    """
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed: must be a non-negative integer, got {seed!r}")
    if not isinstance(index, (int, np.integer)) or isinstance(index, bool) or index < 0:
        raise ValueError(f"index: must be a non-negative integer, got {index!r}")
    rng = np.random.default_rng([int(seed), int(index)])
    n, a, h = cfg.nodule, cfg.area, cfg.hump
    u = rng.random(12)  # a fixed number of draws, in a fixed order
    r = cfg.tissue.modulus_rel
    return PhantomDraw(
        index=int(index),
        nodule=bool(u[0] < n.rate),
        x_t=float(a.x[0] + u[1] * (a.x[1] - a.x[0])),
        y_t=float(a.y[0] + u[2] * (a.y[1] - a.y[0])),
        depth=float(n.depth[0] + u[3] * (n.depth[1] - n.depth[0])),
        size=n.sizes[min(int(u[4] * len(n.sizes)), len(n.sizes) - 1)],
        rotation=float(n.rotation[0] + u[5] * (n.rotation[1] - n.rotation[0])),
        youngs_modulus=float(base_modulus * (1.0 - r + 2.0 * r * u[6])),
        hump=bool(u[7] < h.rate),
        hump_x=float(a.x[0] + u[8] * (a.x[1] - a.x[0])),
        hump_y=float(a.y[0] + u[9] * (a.y[1] - a.y[0])),
        hump_height=float(h.height[0] + u[10] * (h.height[1] - h.height[0])),
        hump_width=float(h.width[0] + u[11] * (h.width[1] - h.width[0])),
    )


def build_phantom(base: PhantomConfig, d: PhantomDraw, duration: float | None = None) -> PhantomConfig:
    """The phantom config of a draw: the base phantom with the drawn nodule, modulus, hump.

    The base phantom's own surface bumps are replaced by the drawn hump (or none). The
    rigid probe's indentations that would reach the drawn nodule are dropped (it keeps
    at least the shallowest half of the nodule depth). ``duration`` replaces
    ``setup.duration`` when given.

    Raises
    ------
    ConfigError
        The drawn phantom is not valid (e.g. a nut outside the block); names the key.
    """
    data = base.to_dict()
    nut = NUTS[d.size]
    data["tissue"]["youngs_modulus"] = d.youngs_modulus
    data["nodule"].update(enabled=d.nodule, centre=[d.x_t, d.y_t], depth=d.depth,
                          across_corners=nut.across_corners, thickness=nut.thickness,
                          rotation=d.rotation)
    data["surface"] = {"bumps": ([{"x_t": d.hump_x, "y_t": d.hump_y, "height": d.hump_height,
                                   "width": d.hump_width}] if d.hump else [])}
    if d.nodule:
        ind = [x for x in data["rigid_probe"]["indentations"] if x < d.depth]
        data["rigid_probe"]["indentations"] = ind or [0.5 * d.depth]
    if duration is not None:
        data["setup"]["duration"] = float(duration)
    return validate_config(PhantomConfig, data, f"study phantom {d.index}")


def check_area(cfg: StudyConfig, base: PhantomConfig) -> None:
    """Raise ValueError naming ``area.x``/``area.y`` if the largest nut can leave the block."""
    r = max(NUTS[s].across_corners for s in cfg.nodule.sizes) / 2.0
    x0, x1, y0, y1 = base.tissue.bounds
    for key, (lo, hi), (b0, b1) in (("x", cfg.area.x, (x0, x1)), ("y", cfg.area.y, (y0, y1))):
        if lo - r < b0 or hi + r > b1:
            raise ValueError(
                f"area.{key}: [{lo}, {hi}] m with a nut of {2e3 * r:.1f} mm across the corners "
                f"reaches outside the tissue block [{b0:.4g}, {b1:.4g}] m")
    if cfg.nodule.rate > 0 and cfg.nodule.depth[1] + max(
            NUTS[s].thickness for s in cfg.nodule.sizes) > base.tissue.size[2]:
        raise ValueError("nodule.depth: the deepest, thickest nut sticks out of the block")
