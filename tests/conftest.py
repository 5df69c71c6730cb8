"""The suite's order: the longest test files first.

``make test`` runs two workers with ``--dist loadfile --no-loadscope-reorder``: pytest-xdist
hands out whole files in collection order (without ``--no-loadscope-reorder`` it orders
them by their number of tests, which put the long files, a few tests each, last), and a
long file handed out last runs alone at the end while the other worker idles. Collected
first, the long files are spread over both workers and the short ones fill in after. The
list is the files' CPU time in a full run (20 Dec 2026, per-file totals); a file not
listed keeps its place after them. The order changes no test: each file's tests keep theirs.
"""

from __future__ import annotations

#: the longest files, longest first (CPU s of a full run, 20 Dec 2026, after the plant's
#: compiled law: the sweeps about half of what they were)
LONGEST = (
    "tests/benchmarks/test_bench_quick.py",
    "tests/app/test_sweep_active.py",
    "tests/study/test_calibration_loop.py",
    "tests/app/test_sweep_cli.py",
    "tests/control/test_two_force_kstar.py",
    "tests/imaging/test_imaging_pipeline.py",
    "tests/study/test_study_dask.py",
    "tests/rod/test_rod_kernel_cache.py",
    "tests/study/test_study_detection.py",
    "tests/estimation/test_estimation_stream.py",
    "tests/imaging/test_matched_filter.py",
    "tests/sim/test_sim_reality.py",
    "tests/imaging/test_imaging_twin.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {f: k for k, f in enumerate(LONGEST)}
    last = len(LONGEST)
    # a stable sort: unlisted files (and every file's own tests) keep their order
    items.sort(key=lambda it: rank.get(it.nodeid.split("::", 1)[0], last))
