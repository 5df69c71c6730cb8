"""Probing quantities of docs/model.md §9 (paper §II-B), as pure functions over arrays.

Frames and signs (docs/model.md §1, §9): base frame, ``z`` points from the base at the
tissue; the nominal surface is the plane ``z = h``; the phantom slides along ``-y``.
The tip load ``F_t`` is what the tissue applies to the probe, so an indenting probe
sees ``F_tz < 0`` and a dragging phantom ``F_ty < 0``; all stiffnesses come out
positive.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..estimation.types import EstimatedRun

__all__ = [
    "phantom_coordinates",
    "flat_stiffness",
    "pair_stiffness",
    "surface_depth",
    "indentation_fit",
    "surface_fit",
    "sphere_contact",
    "place_contact",
]


def phantom_coordinates(contact: np.ndarray, slider_y: np.ndarray, pass_x: float,
                        surface_height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact point in phantom coordinates and indentation (docs/model.md §9, interfaces.md).

    Parameters
    ----------
    contact : (N, 3) m, contact point ``c`` in the base frame
    slider_y : (N,) m, phantom displacement ``s_y >= 0``
    pass_x : m, offset of this pass across the phantom
    surface_height : m, ``h``

    Returns
    -------
    x_t, y_t, d : (N,) m each; ``x_t = c_x + pass_x``, ``y_t = c_y + s_y``,
    ``d = c_z - h`` (positive below the nominal plane, i.e. into the tissue).
    """
    c = np.asarray(contact, float)
    return c[:, 0] + pass_x, c[:, 1] + np.asarray(slider_y, float), c[:, 2] - surface_height


def flat_stiffness(force: np.ndarray, d: np.ndarray, min_indentation: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Flat-surface stiffness ``k_z = -F_tz/d``, ``k_y = -F_ty/d`` (docs/model.md §9).

    Parameters
    ----------
    force : (..., 3) N, tip force ``F_t`` in the base frame
    d : (...) m, indentation below the nominal plane
    min_indentation : m; points with ``d < min_indentation`` give NaN (the ratio is
        meaningless out of contact and blows up near ``d = 0``).

    Returns
    -------
    k_y, k_z : (...) N/m
    """
    f = np.asarray(force, float)
    d = np.asarray(d, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = d >= max(min_indentation, np.finfo(float).tiny)
        kz = np.where(ok, -f[..., 2] / np.where(ok, d, 1.0), np.nan)
        ky = np.where(ok, -f[..., 1] / np.where(ok, d, 1.0), np.nan)
    return ky, kz


def pair_stiffness(force_a: np.ndarray, d_a: np.ndarray, force_b: np.ndarray,
                   d_b: np.ndarray, min_delta: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Two-run stiffness ``k*_z = -(F_tzA - F_tzB)/(d_A - d_B)`` and likewise ``k*_y``.

    docs/model.md §9 (paper §II-B, ``k* = Δf_t/Δρ_tz``). Both runs are sampled at the same
    ``y_t``. Points where ``|d_A - d_B| < min_delta`` give NaN: equal indentations carry
    no stiffness information.

    Parameters
    ----------
    force_a, force_b : (..., 3) N
    d_a, d_b : (...) m

    Returns
    -------
    k*_y, k*_z : (...) N/m
    """
    fa, fb = np.asarray(force_a, float), np.asarray(force_b, float)
    dd = np.asarray(d_a, float) - np.asarray(d_b, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = np.abs(dd) >= max(min_delta, np.finfo(float).tiny)
        den = np.where(ok, dd, 1.0)
        kz = np.where(ok, -(fa[..., 2] - fb[..., 2]) / den, np.nan)
        ky = np.where(ok, -(fa[..., 1] - fb[..., 1]) / den, np.nan)
    return ky, kz


def surface_depth(d: np.ndarray, fz: np.ndarray, kz_star: np.ndarray) -> np.ndarray:
    """Undeformed surface depth below the nominal plane ``e = d + F_tz / k*_z`` [m].

    docs/model.md §9 (paper: ``z_t = ρ_tz - f_tz/k*``, with our sign of ``F_t``). For a pair,
    both runs give the same ``e`` by construction.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(d, float) + np.asarray(fz, float) / np.asarray(kz_star, float)


def indentation_fit(forces: np.ndarray, d: np.ndarray, min_delta: float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares ``F_t = -k* (d - e)`` over K runs at different indentations.

    The generalisation of :func:`pair_stiffness` to K >= 2 runs (used for the rigid
    probe's several indentations); for K = 2 it gives exactly ``k*`` and ``e`` of the
    pair formulas. Per grid point, runs with a NaN are left out; fewer than two runs,
    or an indentation spread (max - min) below ``min_delta``, gives NaN.

    Parameters
    ----------
    forces : (K, G, 3) N
    d : (K, G) m

    Returns
    -------
    k*_y, k*_z : (G,) N/m;  e : (G,) m, surface depth from the z fit.
    """
    f = np.asarray(forces, float)
    d = np.asarray(d, float)
    out = []
    for comp in (1, 2):
        y = f[..., comp]
        m = np.isfinite(y) & np.isfinite(d)
        n = m.sum(axis=0)
        dm = np.where(m, d, 0.0)
        ym = np.where(m, y, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean_d = dm.sum(0) / n
            mean_y = ym.sum(0) / n
            sdd = (np.where(m, d - mean_d, 0.0) ** 2).sum(0)
            sdy = (np.where(m, (d - mean_d) * (y - mean_y), 0.0)).sum(0)
            spread = np.where(m, d, -np.inf).max(0) - np.where(m, d, np.inf).min(0)
            ok = (n >= 2) & (spread >= max(min_delta, np.finfo(float).tiny))
            slope = np.where(ok, sdy / np.where(ok, sdd, 1.0), np.nan)
        k = -slope
        out.append((k, mean_d, mean_y))
    (ky, _, _), (kz, md, my) = out
    with np.errstate(invalid="ignore", divide="ignore"):
        e = md + my / kz
    return ky, kz, e


def surface_fit(fz: np.ndarray, d: np.ndarray, exponent: float = 1.0,
                min_delta: float = 0.0) -> np.ndarray:
    """Undeformed surface depth ``e`` from K >= 2 runs at different indentations.

    Fits ``-F_tz = C (d - e)^n`` per grid point by least squares on the linearised form
    ``(-F_tz)^(1/n) = C^(1/n) (d - e)``. With ``n = 1`` this is exactly the paper's
    ``e = d + F_tz / k*_z`` (docs/model.md §9; for two runs the pair formula). ``n = 1.5`` is
    Hertz's law for a sphere on an elastic half-space, which removes the bias of the
    linear extrapolation on tissue that stiffens with indentation.

    Parameters
    ----------
    fz : (K, G) N, tip force z (negative when pressing)
    d : (K, G) m, indentation below the nominal plane
    exponent : n (> 0)
    min_delta : m, smallest indentation spread for a fit

    Returns
    -------
    e : (G,) m (NaN where fewer than two runs press, or the spread is too small)
    """
    f = np.asarray(fz, float)
    d = np.asarray(d, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        y = np.where(f < 0, (-f) ** (1.0 / exponent), np.nan)
    m = np.isfinite(y) & np.isfinite(d)
    n = m.sum(0)
    with np.errstate(invalid="ignore", divide="ignore"):
        md = np.where(m, d, 0).sum(0) / n
        my = np.where(m, y, 0).sum(0) / n
        sdd = np.where(m, (d - md) ** 2, 0).sum(0)
        sdy = np.where(m, (d - md) * (y - my), 0).sum(0)
        spread = np.where(m, d, -np.inf).max(0) - np.where(m, d, np.inf).min(0)
        ok = (n >= 2) & (spread >= max(min_delta, np.finfo(float).tiny)) & (sdy > 0)
        slope = sdy / np.where(ok, sdd, 1.0)
        return np.where(ok, md - my / slope, np.nan)


def sphere_contact(contact: np.ndarray, tip_frame: np.ndarray, radius: float,
                   down: np.ndarray | None = None) -> np.ndarray:
    """Lowest point of the tip sphere, from docs/model.md's contact point ``c``.

    docs/model.md §7 puts ``c`` on the tip axis, ``c = ρ(l_m) + R [0, 0, l_t]``. A tilted
    sphere of radius ``r`` (centre ``o = c - r d3``) touches a level surface at
    ``o + r ẑ`` instead, where ``ẑ`` points into the tissue (+z in the base frame);
    for a 40° tilt and r = 5 mm that point is 1.2 mm deeper and 3 mm off along y.

    Parameters
    ----------
    contact : (N, 3) m, ``c`` in the base frame
    tip_frame : (N, 3, 3) R(l_m)
    radius : m, tip sphere radius
    down : (3,) unit vector into the tissue (default [0, 0, 1])

    Returns
    -------
    (N, 3) m
    """
    z = np.array([0.0, 0.0, 1.0]) if down is None else np.asarray(down, float)
    R = np.asarray(tip_frame, float)
    return np.asarray(contact, float) + radius * (z[None, :] - R[:, :, 2])


def place_contact(run: EstimatedRun, contact_point: str, h: float) -> EstimatedRun:
    """The run with the contact point the maps use (docs/model.md §9.1).

    ``"axis"``: §7's ``c`` on the tip axis, as estimated (the run unchanged). ``"sphere"``:
    the lowest point of the tip sphere (:func:`sphere_contact`) for a continuum run with
    a tip sphere; its true contact point moves likewise: x, y with the estimated tip
    frame (error r·δθ, tens of µm), z from the twin's ``true_indentation`` +
    ``true_surface`` when present (exact), else the frame too; the flat-surface truth k
    is recomputed with this d, so the estimate and the truth use one definition.

    Parameters
    ----------
    run : an estimated run
    contact_point : ``"sphere"`` or ``"axis"``
    h : m, the nominal surface height
    """
    r_s = run.sphere_radius
    if contact_point != "sphere" or r_s <= 0 or run.probe != "continuum" or run.tip_frame is None:
        return run
    frame = run.tip_frame
    truth = dict(run.truth)
    if all(k in truth for k in ("true_px", "true_py", "true_pz")):
        c = np.stack([truth["true_px"], truth["true_py"], truth["true_pz"]], 1)
        cs = sphere_contact(c, frame, r_s)
        if "true_indentation" in truth and "true_surface" in truth:
            ind = truth["true_indentation"]
            cs[:, 2] = np.where(ind > 0, h + truth["true_surface"] + ind, cs[:, 2])
        truth["true_px"], truth["true_py"], truth["true_pz"] = cs[:, 0], cs[:, 1], cs[:, 2]
        if "true_fz" in truth:
            d = cs[:, 2] - h
            pressing = truth["true_fz"] < 0
            with np.errstate(invalid="ignore", divide="ignore"):
                truth["true_kz"] = np.where(pressing & (d > 0), -truth["true_fz"] / d, np.nan)
                if "true_fy" in truth:
                    truth["true_ky"] = np.where(pressing & (d > 0), -truth["true_fy"] / d, np.nan)
    return replace(run, contact=sphere_contact(run.contact, frame, r_s), truth=truth)
