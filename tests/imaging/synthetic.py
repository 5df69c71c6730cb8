"""Synthetic probing runs on a *linear-spring* tissue, for tests and examples.

The tissue at phantom point (x_t, y_t) has an undeformed surface depth ``e(x, y)``
below the nominal plane and stiffnesses ``k_z(x, y)``, ``k_y(x, y)``; the probe at
indentation ``d`` (below the plane) feels ``F_tz = -k_z (d - e)`` and
``F_ty = -k_y (d - e)`` when ``d > e`` and nothing otherwise (docs/model.md §9 signs). For
this tissue the paper's estimates are exact: ``k_z = -F_tz/d = k_z`` when ``e = 0``,
and ``k*_z = k_z``, ``e = d + F_tz/k*_z`` for any surface when ``k_z`` is the same at
both indentations. The runs have the paper's structure (§III, Fig. 4): an approach
without contact, a contact onset with a pressure jump and a settling transient, then
steady sliding at ``V_y``.

No appendage mechanics here: the "estimates" are the exact tip load plus optional
noise. Use :mod:`palpate.sim` for the physical twin.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from palpate.estimation import EstimatedRun
from palpate.io import RunData, RunInfo
from palpate.units import ATM

__all__ = ["linear_spring_run", "linear_spring_experiment", "gaussian_nodule",
           "PAPER_PRESSURES_ATM"]

# paper §II-C / docs/model.md §10: (before contact, settled after contact) [atm]
PAPER_PRESSURES_ATM = {
    "I": ([0.25, 0.42, 0.5], [0.1, 0.5, 0.7]),
    "II": ([0.41, 0.0, 0.0], [0.3, 0.0, 0.0]),
    "III": ([0.0, 0.0, 0.0], [-0.1, 0.0, 0.05]),
}

Field2D = Callable[[np.ndarray, np.ndarray], np.ndarray]


def gaussian_nodule(k0: float, rise: float, x0: float, y0: float, width: float) -> Field2D:
    """``k(x, y) = k0 (1 + rise · exp(-r²/(2 width²)))``, r the distance to (x0, y0)."""
    def k(x, y):
        r2 = (np.asarray(x) - x0) ** 2 + (np.asarray(y) - y0) ** 2
        return k0 * (1.0 + rise * np.exp(-r2 / (2 * width**2)))
    return k


def linear_spring_run(
    name: str, scenario: str, repeat: int, *, indentation: float, contact_y: float = 0.0,
    contact_x: float = 0.0, pass_x: float = 0.0, kz: Field2D | float = 300.0,
    ky: Field2D | float | None = None, mu: float = 0.3, surface: Field2D | float = 0.0,
    h: float = 0.089, speed: float = 0.007, rate: float = 50.0, t_approach: float = 2.0,
    t_contact: float = 12.0, ramp_s: float = 0.3, settle_tau: float = 0.2,
    pressures_atm: tuple[list[float], list[float]] | None = None, probe: str = "continuum",
    noise_force: float = 0.0, noise_T: float = 0.0, noise_pressure: float = 0.0,
    noise_contact: float = 0.0, seed: int = 0,
) -> EstimatedRun:
    """One run on a linear-spring tissue (see the module docstring).

    Parameters
    ----------
    indentation : m, steady ``d`` below the nominal plane after contact
    contact_y, contact_x : m, the contact point's offset in the base frame
    kz, ky : N/m, constants or callables of (x_t, y_t); ``ky`` defaults to ``mu * kz``
    surface : m, ``e`` (depth below the plane), constant or callable of (x_t, y_t)
    noise_* : standard deviations of white noise on the B load [N], T load [N],
        pressures [Pa] and contact point [m]

    Returns
    -------
    :class:`~palpate.estimation.EstimatedRun` with ``load_B``, ``load_T`` (continuum) or
    ``load_T`` only (rigid), pressures, sim/estimator status 0, and the ``true_*`` truth.
    """
    rng = np.random.default_rng(seed)
    n = int(round((t_approach + t_contact) * rate))
    t = np.arange(n) / rate
    s_y = speed * t
    on = t >= t_approach
    ramp = np.clip((t - t_approach) / ramp_s, 0.0, 1.0)
    d = np.where(on, -0.5e-3 + (indentation + 0.5e-3) * ramp, -0.5e-3)
    c = np.stack([np.full(n, contact_x), np.full(n, contact_y), h + d], axis=1)
    x_t = c[:, 0] + pass_x
    y_t = c[:, 1] + s_y

    def field(f, default=None):
        if f is None:
            return default
        return np.broadcast_to(f(x_t, y_t) if callable(f) else np.asarray(float(f)), (n,)).astype(float)

    kzv = field(kz)
    kyv = field(ky, mu * kzv)
    ev = field(surface)
    pen = np.maximum(d - ev, 0.0)
    F = np.zeros((n, 3))
    F[:, 1] = -kyv * pen
    F[:, 2] = -kzv * pen
    load = np.concatenate([F, np.zeros((n, 3))], axis=1)
    truth = {"true_px": c[:, 0], "true_py": c[:, 1], "true_pz": c[:, 2],
             "true_fx": F[:, 0], "true_fy": F[:, 1], "true_fz": F[:, 2],
             "true_mx": np.zeros(n), "true_my": np.zeros(n), "true_mz": np.zeros(n),
             "true_kz": kzv, "true_ky": kyv, "true_surface": ev}
    load_T = load.copy()
    load_T[:, :3] += noise_T * rng.standard_normal((n, 3))
    contact = c + noise_contact * rng.standard_normal((n, 3))
    if probe == "rigid":
        info = RunInfo(name, "rigid", scenario, repeat, pass_x, indentation=indentation)
        run = RunData(t, None, None, slider_y=s_y, sim_status=np.zeros(n, int), truth=truth,
                      info=info)
        return EstimatedRun(run, contact, load_T=load_T)
    p0, p1 = pressures_atm or PAPER_PRESSURES_ATM.get(scenario, ([0, 0, 0], [0, 0, 0]))
    p0, p1 = np.asarray(p0) * ATM, np.asarray(p1) * ATM
    decay = np.exp(-np.maximum(t - t_approach, 0.0) / settle_tau)[:, None]
    P = np.where(on[:, None], p1 + (p0 - p1) * decay, p0)
    P = P + noise_pressure * rng.standard_normal((n, 3))
    load_B = load.copy()
    load_B[:, :3] += noise_force * rng.standard_normal((n, 3))
    run = RunData(t, P, None, slider_y=s_y, sim_status=np.zeros(n, int), truth=truth,
                  info=RunInfo(name, "continuum", scenario, repeat, pass_x))
    return EstimatedRun(run, contact, load_B=load_B, load_T=load_T, pressures=P,
                        est_status=np.zeros(n, int))


def linear_spring_experiment(
    *, kz: Field2D | float = 300.0, ky: Field2D | float | None = None, mu: float = 0.3,
    surface: Field2D | float = 0.0, passes: tuple[float, ...] = (0.0,), repeats: int = 3,
    indentations: dict[str, float] | None = None, contact_y: dict[str, float] | None = None,
    rigid_indentations: tuple[float, ...] = (), seed: int = 0, **kw,
) -> list[EstimatedRun]:
    """Scenarios I, II, III (and optionally rigid IV) × repeats × passes on one tissue.

    ``indentations`` / ``contact_y`` per scenario default to values resembling the
    paper (I deepest, II shallowest; I bent against, II with the slider motion).
    """
    ind = indentations or {"I": 3.0e-3, "II": 1.2e-3, "III": 2.0e-3}
    cy = contact_y or {"I": -4e-3, "II": 5e-3, "III": 1e-3}
    runs = []
    k = 0
    for px in passes:
        for sc in ind:
            for r in range(1, repeats + 1):
                k += 1
                runs.append(linear_spring_run(
                    f"{sc}-r{r}-x{1e3 * px:g}.csv", sc, r, indentation=ind[sc],
                    contact_y=cy.get(sc, 0.0), pass_x=px, kz=kz, ky=ky, mu=mu,
                    surface=surface, seed=seed + k, **kw))
        for r in range(1, (repeats if rigid_indentations else 0) + 1):
            for di in rigid_indentations:
                k += 1
                kw_r = {kk: v for kk, v in kw.items() if kk not in ("pressures_atm",)}
                runs.append(linear_spring_run(
                    f"IV-r{r}-d{1e3 * di:g}-x{1e3 * px:g}.csv", "IV", r, indentation=di,
                    pass_x=px, kz=kz, ky=ky, mu=mu, surface=surface, probe="rigid",
                    seed=seed + k, **kw_r))
    return runs
