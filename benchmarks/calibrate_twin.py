"""Calibration table of the twin against the paper's own figures (§III, Fig. 9, Table I).

Simulates the experiment with a phantom (default: the shipped one), images it with the
refined settings (docs/model.md §9.1: sphere contact point, Hertz exponent 1.5), and
measures on the imaging maps, the same way for every row (:func:`paper_rises`), with
the project's one definition of the paper's figures,
:func:`palpate.imaging.paper_comparison` (the row over the nodule, the soft
level away from it, the k_z peak "almost on top", the k_y peak "just before", the
rigid/continuum k*_z ratio of the soft levels).

Table I: the MSTD of the base force f_b per continuum scenario.

Usage::

    python benchmarks/calibrate_twin.py [--passes 1] [--repeats 1] [--seed 0]
        [--phantom P.toml] [--set nodule.vertical_support_factor=2 ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

#: the paper's figures (§III, Fig. 9 discussion; Table I) and the targets (±30 %)
PAPER = {
    "rigid_kz_rise_pct": (100.0, 70.0, 130.0),
    "rigid_ky_rise_pct": (100.0, 70.0, 130.0),
    "continuum_kz_rise_pct": (17.0, 12.0, 22.0),
    "continuum_ky_rise_pct": (50.0, 35.0, 65.0),
    "kstar_ratio_rigid_continuum": (10.0, 5.0, 20.0),
}
#: paper Table I, MSTD of the base force [N], scenarios I, II, III
PAPER_TABLE1 = {"f_bx": (0.0051, 0.009, 0.018), "f_by": (0.0066, 0.015, 0.022),
                "f_bz": (0.051, 0.016, 0.036)}


def _peak_y(maps, name: str, centre, lo: float, hi: float) -> tuple[float, float]:
    """y_t of the maximum and minimum of map ``name`` on the row over the nodule [mm
    from the centre], with the windows of :mod:`palpate.imaging.paper_figures`."""
    from palpate.imaging.paper_figures import nodule_row

    if name not in maps.values:
        return math.nan, math.nan
    V = maps.values[name]
    i = nodule_row(maps.x, V, centre[0])
    if i is None:
        return math.nan, math.nan
    y = np.asarray(maps.y, float)
    r = np.asarray(V[i], float)
    m = np.isfinite(r) & (y >= centre[1] + lo) & (y <= centre[1] + hi)
    if not m.any():
        return math.nan, math.nan
    idx = np.flatnonzero(m)
    return (1e3 * (y[idx[np.argmax(r[m])]] - centre[1]),
            1e3 * (y[idx[np.argmin(r[m])]] - centre[1]))


def paper_rises(core) -> dict:
    """The paper-comparison figures of one imaging result (the project's one definition,
    :func:`palpate.imaging.paper_comparison`), plus where the peaks lie."""
    from palpate.imaging import paper_comparison
    from palpate.imaging.paper_figures import KY_BEFORE, KZ_HALF_WINDOW

    out = {k: (math.nan if v is None else v) for k, v in paper_comparison(core).to_dict().items()}
    c = core.true_nodule
    for key, name, lo in (("rigid_kz", "kz_R", -KZ_HALF_WINDOW), ("rigid_ky", "ky_R", -KY_BEFORE),
                          ("continuum_kz", "kz_B", -KZ_HALF_WINDOW),
                          ("continuum_ky", "ky_B", -KY_BEFORE)):
        out[f"{key}_peak_mm"], out[f"{key}_min_mm"] = _peak_y(core.maps, name, c, lo,
                                                              KZ_HALF_WINDOW)
    return out


def table1_base_mstd(core) -> dict:
    """MSTD [N] of f_bx, f_by, f_bz per continuum scenario (Table I 'exp.' rows)."""
    res: dict = {}
    for row in core.table:
        if row.quantity in PAPER_TABLE1:
            res.setdefault(row.quantity, {})[row.scenario] = float(row.stat.MSTD)
    return res


def _apply(d: dict, dotted: str, value):
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value


def calibrate(phantom_dict: dict, *, passes=1, repeats=1, seed=0, scenarios=("I", "II", "III", "IV"),
              noise=True, windows=(25, 100), keep=None, from_dir=None) -> dict:
    """Simulate, image and measure; returns the figures and Table I MSTDs.

    The imaging uses the refined settings with each smoothing window of ``windows``
    (25 samples: the imaging default; 100: the paper's Matlab ``smooth`` window, with
    which its Fig. 9 figures were made). The first window's figures are ``figures``.
    """
    from palpate.app.simulate import simulate_experiment
    from palpate.config import validate_config
    from palpate.estimation import estimate_manifest
    from palpate.imaging import ImagingSettings, process_runs
    from palpate.sim import PhantomConfig

    ph = validate_config(PhantomConfig, phantom_dict)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        out = Path(from_dir or keep or Path(tmp) / "exp")
        invalid = None
        if from_dir is None:
            exp = simulate_experiment(out, scenarios=scenarios, repeats=repeats,
                                      passes=passes, seed=seed, phantom=ph, progress=False,
                                      noise=noise, force=keep is not None)
            invalid = exp.summary.get("invalid_samples")
        t_sim = time.perf_counter() - t0
        s0 = ImagingSettings(stiffness={"contact_point": "sphere", "surface_exponent": 1.5})
        runs, man, warns = estimate_manifest(out / "manifest.json", s0.for_estimation)
    if from_dir is not None:
        ph = validate_config(PhantomConfig, man.phantom)
        invalid = (man.summary or {}).get("invalid_samples")
    res = {"sim_seconds": t_sim, "invalid_samples": invalid, "by_window": {}}
    for w in windows:
        s = ImagingSettings(stiffness={"contact_point": "sphere", "surface_exponent": 1.5}, smoothing={"window": w})
        core = process_runs(runs, s, surface_height=ph.setup.surface_height,
                            true_nodule=tuple(ph.nodule.centre) if ph.nodule.enabled else None,
                            warnings=warns)
        res["by_window"][w] = {"figures": paper_rises(core),
                               "table1": table1_base_mstd(core)}
    res.update(res["by_window"][windows[0]])
    return res


def _fmt(v, nd=0):
    return "—" if v is None or not math.isfinite(v) else f"{v:+.{nd}f}" if nd == 0 else f"{v:.{nd}f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phantom", default=None)
    ap.add_argument("--passes", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-noise", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default=None)
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="simulate into DIR and keep it (default: a temporary directory)")
    ap.add_argument("--from", dest="from_dir", default=None, metavar="DIR",
                    help="image the experiment already in DIR instead of simulating")
    a = ap.parse_args(argv)
    from palpate.sim import builtin_phantom_path
    path = Path(a.phantom) if a.phantom else builtin_phantom_path()
    d = tomllib.loads(path.read_text())
    for item in a.set:
        k, v = item.split("=", 1)
        try:
            val = json.loads(v)
        except json.JSONDecodeError:
            val = v
        _apply(d, k, val)
    res = calibrate(d, passes=a.passes, repeats=a.repeats, seed=a.seed, noise=not a.no_noise,
                    keep=a.keep, from_dir=a.from_dir)
    what = (f"experiment {a.from_dir}" if a.from_dir else
            f"phantom {path.name} {' '.join(a.set)}; passes {a.passes}, repeats {a.repeats}, "
            f"seed {a.seed}; simulated in {res['sim_seconds']:.1f} s")
    print(f"{what}; {res['invalid_samples']} invalid samples")
    for w, r in res["by_window"].items():
        _print_table(r, w)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


def _print_table(res, window):
    f = res["figures"]
    print(f"\nsmoothing window {window} samples")
    print("| quantity | paper | target | twin |\n|---|---|---|---|")
    for k, (p, lo, hi) in PAPER.items():
        v = f.get(k, math.nan)
        ok = "ok" if math.isfinite(v) and lo <= v <= hi else "MISS"
        print(f"| {k} | {p:g} | {lo:g}…{hi:g} | {v:.3g} ({ok}) |")
    print(f"| k_y lead (k_z peak − k_y peak), continuum | > 0 | > 0 | {f['ky_lead_mm']:.1f} mm |")
    print(f"| peaks rel. centre [mm]: rigid kz {f['rigid_kz_peak_mm']:.1f}, ky "
          f"{f['rigid_ky_peak_mm']:.1f}; continuum kz {f['continuum_kz_peak_mm']:.1f}, ky "
          f"{f['continuum_ky_peak_mm']:.1f}, ky min {f['continuum_ky_min_mm']:.1f} |")
    for q, vals in PAPER_TABLE1.items():
        tw = res["table1"].get(q, {})
        print(f"| MSTD {q} [N] I/II/III | {'/'.join(f'{v:g}' for v in vals)} | | "
              f"{'/'.join(f'{tw.get(s, math.nan):.2g}' for s in ('I', 'II', 'III'))} |")


if __name__ == "__main__":
    sys.exit(main())
