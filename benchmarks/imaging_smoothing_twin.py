"""Imaging with the moving average vs the Kalman filter / RTS smoother, against the twin's truth.

Usage: python benchmarks/imaging_smoothing_twin.py SIM_DIR [METHOD ...]

For each smoothing method (default: moving_average kalman rts; the window 25 gives the
filters a lag of at most 12 samples), runs the imaging core with ``confidence=True`` and
prints the k_z map error [%] (flat-surface map vs the truth map), the surface map error
[mm] (fit over all scenarios), the median σ map of k_z against the median repeat scatter,
and the fraction of map points whose truth lies within 1σ / 2σ of the σ map.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from palpate.estimation import estimate_manifest
from palpate.imaging import ImagingSettings, process_runs


def main(sim_dir: str, methods: list[str]) -> None:
    print(f"sim dir: {sim_dir}\n")
    print("| smoothing | k_z map error [%] | k*_z map error [%] | surface error [mm] | σ(k_z) map, median [N/m] "
          "| repeat scatter, median [N/m] | truth within 1σ / 2σ of the σ map | σ(k*_z) map / repeat scatter, "
          "median [N/m] | k*_z truth within 1σ / 2σ | time [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for meth in methods:
        s = ImagingSettings(confidence=True, smoothing={"method": meth})
        t0 = time.perf_counter()
        runs, _, _ = estimate_manifest(f"{sim_dir}/manifest.json", s.for_estimation)
        core = process_runs(runs, s)
        dt = time.perf_counter() - t0
        m = core.metrics.to_dict()
        v = core.maps.values
        k, kt, sg = v["kz_B"], v["kz_true"], v.get("sigma_kz_B")
        f = np.isfinite(k) & np.isfinite(kt) & (np.isfinite(sg) if sg is not None else False)
        z = np.abs(k - kt)[f] / sg[f] if sg is not None else np.array([np.nan])
        ks, kst, ss = v["kz_star_B"], v.get("kz_star_true"), v.get("sigma_kz_star_B")
        if ss is not None and kst is not None:
            fs = np.isfinite(ks) & np.isfinite(kst) & np.isfinite(ss)
            zs = np.abs(ks - kst)[fs] / ss[fs]
            star = (f"{np.nanmedian(ss):.2f} / {np.nanmedian(v['sem_kz_star_B']):.2f} | "
                    f"{100 * np.mean(zs <= 1):.0f} % / {100 * np.mean(zs <= 2):.0f} %")
        else:
            star = "– | –"
        print(f"| {meth} | {m['kz_error_pct']['flat_map']:.2f} | {m['kz_error_pct']['pair_map']:.2f} | "
              f"{m['surface_error_mm']['map']:.3f} | {np.nanmedian(sg):.2f} | {np.nanmedian(v['sem_kz_B']):.2f} | "
              f"{100 * np.mean(z <= 1):.0f} % / {100 * np.mean(z <= 2):.0f} % | {star} | {dt:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:] or ["moving_average", "kalman", "rts"])
