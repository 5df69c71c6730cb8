"""CSV float formatting: palpate's compiled writer (Ryu in numba) vs pyarrow's, same bytes.

An estimate-like table (t, 9 output floats, status, status name; 12 columns) formatted to
CSV in memory, one thread. Compared: pyarrow.csv.write_csv (what palpate used, still the
fallback), palpate.io.csvfast, and Python's ``repr`` per value (the plain way). The output
of the compiled writer is checked byte for byte against pyarrow's every run.
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402

import _common as cm  # noqa: E402


def _table(n: int, seed: int) -> dict:
    from palpate.io.arrow import labels_column

    rng = np.random.default_rng(seed)
    cols = {"t": np.arange(n) / 1000.0}
    for k, name in enumerate(["px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz"]):
        cols[name] = rng.normal(size=n) * 10.0 ** -(1 + k % 3)
    st = rng.choice([0, 0, 0, 0, 1], n)
    cols["status"] = st.astype(np.int64)
    cols["status_name"] = labels_column(st, {0: "ok", 1: "no_stretch_root"})
    return cols


def _pyarrow(cols) -> bytes:
    import pyarrow as pa
    import pyarrow.csv as pcsv

    sink = pa.BufferOutputStream()
    pcsv.write_csv(pa.table(cols), sink, pcsv.WriteOptions(include_header=False, quoting_style="none"))
    return sink.getvalue().to_pybytes()


def _ours(cols) -> bytes:
    from palpate.io.csvfast import write_csv_rows

    f = io.BytesIO()
    assert write_csv_rows(f, list(cols.values()))
    return f.getvalue()


def _python(cols) -> bytes:
    names = list(cols)
    lists = [cols[n].tolist() if isinstance(cols[n], np.ndarray) else cols[n].to_pylist() for n in names]
    return "".join(",".join(map(str, row)) + "\n" for row in zip(*lists)).encode()


def _best(fn, cols, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn(cols)
        best = min(best, time.process_time() - t0)
    return best, out


def main(argv=None):
    p = cm.base_parser(__doc__.splitlines()[0])
    args = p.parse_args(argv)
    info = cm.start(args, "bench_csv_format: CSV float formatting")
    n = 10_000 if args.quick else 500_000
    repeats = 2 if args.quick else 5
    cols = _table(n, args.seed)
    nvals = n * 10
    _ours(_table(10, 0))  # load the compiled code
    print(f"settings: {n} rows x 12 columns (10 float, 1 int, 1 label), in memory, one thread; "
          f"CPU time, best of {repeats}, interleaved")
    res = {}
    for _ in range(2):
        for name, fn in (("pyarrow", _pyarrow), ("palpate", _ours)):
            t, out = _best(fn, cols, repeats)
            res[name] = min(res.get(name, np.inf), t)
            res[name + "_bytes"] = out
    t_py, out_py = _best(_python, cols, 1)
    same = res["pyarrow_bytes"] == res["palpate_bytes"]
    print(f"pyarrow.csv.write_csv: {res['pyarrow'] / nvals * 1e9:.0f} ns a float value ({res['pyarrow']:.3f} s)")
    print(f"palpate (Ryu, numba):  {res['palpate'] / nvals * 1e9:.0f} ns a float value ({res['palpate']:.3f} s); "
          f"bytes identical to pyarrow's: {same}")
    print(f"Python str() per value (the plain way, other float layout): {t_py / nvals * 1e9:.0f} ns a value")
    print(f"ratio pyarrow / palpate: {res['pyarrow'] / res['palpate']:.1f}x; Python / palpate: "
          f"{t_py / res['palpate']:.1f}x")
    # the file writer as palpate calls it (write_arrow_table), on the cores this process may
    # use: pyarrow in blocks on threads (the old path) against the compiled blocks on threads
    from palpate.io import arrow

    def writer(compiled: bool):
        def run(c):
            f = io.BytesIO()
            if compiled:
                arrow.write_arrow_table(f, c, parquet=False)
            else:
                keep = arrow._write_csv_compiled
                arrow._write_csv_compiled = lambda *a: False
                try:
                    arrow.write_arrow_table(f, c, parquet=False)
                finally:
                    arrow._write_csv_compiled = keep
            return f.getvalue()
        return run

    wall = {}
    for _ in range(2):
        for name, comp in (("pyarrow", False), ("palpate", True)):
            best = np.inf
            for _ in range(repeats):
                t0 = time.perf_counter()
                out = writer(comp)(cols)
                best = min(best, time.perf_counter() - t0)
            wall[name] = min(wall.get(name, np.inf), best)
            wall[name + "_bytes"] = out
    cores = len(__import__("os").sched_getaffinity(0))
    print(f"write_arrow_table on {cores} core(s), wall time: pyarrow blocks {wall['pyarrow']:.3f} s, compiled "
          f"blocks {wall['palpate']:.3f} s ({wall['pyarrow'] / wall['palpate']:.1f}x); identical: "
          f"{wall['pyarrow_bytes'] == wall['palpate_bytes']}")
    cm.write_json(args, dict(bench="csv_format", machine=info, quick=args.quick, rows=n,
                             pyarrow_s=res["pyarrow"], palpate_s=res["palpate"], python_s=t_py,
                             identical=same, ratio=res["pyarrow"] / res["palpate"],
                             writer_wall=dict(pyarrow=wall["pyarrow"], palpate=wall["palpate"], cores=cores)))


if __name__ == "__main__":
    main()
