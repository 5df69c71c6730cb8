"""Shared pieces of the benchmarks: machine report, one-core pinning, realistic inputs,
accuracy against a tight reference, choice of the scipy baseline's tolerances."""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

# one core, no thread pools: set before numpy / numba are imported
for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

ATM = 101325.0
#: pressure range [atm] of the benchmark inputs (the working range of the accuracy target)
P_RANGE_ATM = (-0.1, 0.7)
#: tip force magnitude bound [N]
F_MAX = 1.0
#: tight tolerances that define "the exact answer" for the accuracy figures
TIGHT_REF = dict(rtol=1e-12, atol=1e-14, method="DOP853")
TIGHT_OURS = dict(rtol=1e-12, atol=1e-15)


def pin_one_core() -> int | None:
    """Pin this process (and its children) to one CPU; returns it."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
        cpu = cpus[-1]
        os.sched_setaffinity(0, {cpu})
        return cpu
    except (AttributeError, OSError):
        return None


def machine_info() -> dict:
    import numba
    import scipy

    cpu = platform.processor() or "unknown"
    mhz = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and cpu in ("unknown", "", platform.machine()):
                cpu = line.split(":", 1)[1].strip()
            if line.startswith("cpu MHz") and mhz is None:
                mhz = float(line.split(":", 1)[1])
    except OSError:
        pass
    try:
        allowed = len(os.sched_getaffinity(0))
    except AttributeError:
        allowed = None
    return dict(cpu=cpu, mhz=mhz, cores=os.cpu_count(), cores_used=allowed,
                python=platform.python_version(), numpy=np.__version__, scipy=scipy.__version__,
                numba=numba.__version__, platform=platform.platform(),
                openblas_coretype=os.environ.get("OPENBLAS_CORETYPE"),
                loadavg=list(os.getloadavg()) if hasattr(os, "getloadavg") else None)


def print_machine(info: dict, title: str) -> None:
    print(f"== {title}")
    mhz = f" @ {info['mhz']:.0f} MHz" if info.get("mhz") else ""
    print(f"machine: {info['cpu']}{mhz}; {info['cores']} cores, benchmark pinned to "
          f"{info['cores_used']}; {info['platform']}"
          + (f"; load average {info['loadavg'][0]:.2f} (other processes share the machine)"
             if info.get("loadavg") and info["loadavg"][0] > 0.3 else ""))
    print(f"python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, "
          f"numba {info['numba']}" + (f"; OPENBLAS_CORETYPE={info['openblas_coretype']}"
                                       if info.get("openblas_coretype") else ""))


def base_parser(desc: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=desc)
    p.add_argument("--quick", action="store_true", help="small sizes, a few seconds")
    p.add_argument("--seed", type=int, default=1, help="random seed of the inputs")
    p.add_argument("--json", metavar="PATH", default=None, help="also write the results as JSON")
    p.add_argument("--no-pin", action="store_true", help="do not pin to one core")
    return p


def start(args, title: str) -> dict:
    cpu = None if args.no_pin else pin_one_core()
    info = machine_info()
    info["pinned_cpu"] = cpu
    print_machine(info, title)
    return info


def write_json(args, payload: dict) -> None:
    if args.json:
        Path(args.json).write_text(json.dumps(payload, indent=2, default=float))


def robot():
    from palpate.config import load_robot

    return load_robot("stiff-flop")


def random_loads(n: int, seed: int):
    """n random cases: pressures (n,3) [Pa] uniform in P_RANGE_ATM per pair, tip loads (n,6)
    with |F| <= F_MAX (uniform direction and magnitude) and no moment (point contact)."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(*P_RANGE_ATM, size=(n, 3)) * ATM
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    F = d * rng.uniform(0.0, F_MAX, size=(n, 1))
    return P, np.concatenate([F, np.zeros((n, 3))], axis=1)


def realistic_inputs(rob, n: int, seed: int, verbose: bool = True):
    """Base readings made by shooting (``solve``) from random tip loads and pressures.

    Returns (W (m,6), P (m,3), T (m,6), n_dropped): the non-converged cases are dropped.
    """
    from palpate.rod import solve

    P, T = random_loads(n, seed)
    t0 = time.perf_counter()
    res = solve(rob, P, T, warm_start=False)
    dt = time.perf_counter() - t0
    ok = res.converged
    if verbose:
        print(f"inputs: {n} random cases (|F| <= {F_MAX} N, p in {list(P_RANGE_ATM)} atm, seed "
              f"{seed}) shot to base readings in {dt:.2f} s; {int((~ok).sum())} did not converge "
              f"and are dropped")
    return res.base_wrench[ok], P[ok], T[ok], int((~ok).sum())


def tiled(a: np.ndarray, n: int) -> np.ndarray:
    reps = -(-n // len(a))
    return np.ascontiguousarray(np.tile(a, (reps, 1))[:n])


# ------------------------------------------------------------------ accuracy
def tight_truth(rob, W, P):
    """(contact, tip_wrench) of the tight scipy reference (DOP853, rtol 1e-12) and the max
    difference from the tight compiled estimate (an independent cross-check)."""
    from palpate.rod import estimate
    from palpate.rod.reference import ReferenceModel, reference_forward

    mdl = ReferenceModel(rob)
    C = np.empty((len(W), 3))
    Wt = np.empty((len(W), 6))
    for i in range(len(W)):
        r = reference_forward(rob, W[i], P[i], model=mdl, **TIGHT_REF)
        C[i], Wt[i] = r["contact"], r["tip_wrench"]
    e = estimate(rob, W, P, **TIGHT_OURS)
    cross = dict(contact=float(np.nanmax(np.abs(e.contact - C))),
                 force=float(np.nanmax(np.abs(e.tip_wrench[:, :3] - Wt[:, :3]))),
                 moment=float(np.nanmax(np.abs(e.tip_wrench[:, 3:] - Wt[:, 3:]))))
    return C, Wt, cross


def errors(C, Wt, C0, W0) -> dict:
    """Max and median errors of (contact, force, moment) against the truth (C0, W0)."""
    ec = np.linalg.norm(C - C0, axis=1)
    ef = np.linalg.norm(Wt[:, :3] - W0[:, :3], axis=1)
    em = np.linalg.norm(Wt[:, 3:] - W0[:, 3:], axis=1)
    return dict(contact_max=float(np.max(ec)), contact_median=float(np.median(ec)),
                force_max=float(np.max(ef)), force_median=float(np.median(ef)),
                moment_max=float(np.max(em)), moment_median=float(np.median(em)))


def no_worse(e: dict, ref: dict) -> bool:
    """Max errors of contact, force and moment all at most those of ``ref``."""
    return all(e[k] <= ref[k] for k in ("contact_max", "force_max", "moment_max"))


def fmt_err(e: dict) -> str:
    return (f"contact {e['contact_max']:.2e} m (median {e['contact_median']:.1e}), "
            f"force {e['force_max']:.2e} N (median {e['force_median']:.1e}), "
            f"moment {e['moment_max']:.2e} N·m")


def run_reference(rob, W, P, method, rtol, atol, stretch="walk"):
    """Reference on all samples: (contact, tip_wrench, seconds per sample, mean nfev, failures)."""
    from palpate.rod.reference import ReferenceModel, reference_forward

    mdl = ReferenceModel(rob, stretch_rule=stretch)
    C = np.empty((len(W), 3))
    Wt = np.empty((len(W), 6))
    nfev = 0
    bad = 0
    t0 = time.perf_counter()
    for i in range(len(W)):
        r = reference_forward(rob, W[i], P[i], rtol=rtol, atol=atol, method=method, model=mdl)
        C[i], Wt[i] = r["contact"], r["tip_wrench"]
        nfev += r["nfev"]
        bad += r["status"] != "ok"
    dt = (time.perf_counter() - t0) / len(W)
    return C, Wt, dt, nfev / len(W), bad


def baseline_times(rob, W, P, spec: str, n: int):
    """Per-sample seconds (n,) of the plain scipy estimator at ``spec`` (METHOD:RTOL,
    atol = rtol * 1e-3) on n samples cycled from W, P; returns (method, rtol, times)."""
    from palpate.rod.reference import ReferenceModel, reference_forward

    method, rtol = parse_baseline(spec)
    mdl = ReferenceModel(rob)
    dt = np.empty(n)
    for i in range(n):
        a = time.perf_counter()
        reference_forward(rob, W[i % len(W)], P[i % len(P)], rtol=rtol, atol=rtol * 1e-3, method=method,
                          model=mdl)
        dt[i] = time.perf_counter() - a
    return method, rtol, dt


#: baseline candidates, loosest first per method; atol = rtol * 1e-3 like our defaults
BASELINE_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
BASELINE_METHODS = ("RK45", "DOP853")


def choose_baseline(rob, W, P, C0, W0, ours: dict, verbose=True, methods=BASELINE_METHODS,
                    rtols=BASELINE_RTOLS):
    """The fastest solve_ivp setting whose max errors are all at most ours.

    Returns a dict (method, rtol, atol, sec_per_sample, nfev, errors) and the list of
    all candidates tried.
    """
    tried = []
    best = None
    for method in methods:
        for rtol in rtols:
            atol = rtol * 1e-3
            C, Wt, dt, nfev, bad = run_reference(rob, W, P, method, rtol, atol)
            e = errors(C, Wt, C0, W0) if bad == 0 else None
            ok = e is not None and no_worse(e, ours)
            cand = dict(method=method, rtol=rtol, atol=atol, sec_per_sample=dt, nfev=nfev,
                        errors=e, failures=bad, meets=ok)
            tried.append(cand)
            if verbose:
                print(f"  scipy {method:6s} rtol {rtol:.0e} atol {atol:.0e}: {dt * 1e3:7.2f} ms/sample, "
                      f"{nfev:5.0f} rhs evals; " + (fmt_err(e) if e else f"{bad} failures")
                      + ("  <- as accurate as ours" if ok else ""))
            if ok:
                if best is None or dt < best["sec_per_sample"]:
                    best = cand
                break  # tighter ones of this method are slower
    return best, tried


def parse_baseline(text: str | None):
    """``METHOD:RTOL`` -> (method, rtol), or None."""
    if not text:
        return None
    m, r = text.split(":")
    return m, float(r)


def pct(a, q):
    return float(np.percentile(a, q))
