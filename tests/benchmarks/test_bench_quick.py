"""Every benchmark runs (``--quick``, a smoke run) and ``run_all.py`` turns its JSON into a
row of results.md. This checks that they run, not how fast: nothing here is timed.

All of them run in one fresh interpreter (``run_all.py --in-process``), which imports numpy,
numba and the kernels once rather than eleven times; each benchmark's exit and row are
still checked one by one."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))
from run_all import BENCHES  # noqa: E402

#: the words of each benchmark's row in results.md
ROW = {"bench_estimate": "batch forward estimation", "bench_stream": "streaming `Estimator.update`",
       "bench_shooting": "shooting `solve`, warm start", "bench_startup": "kernel compile (no numba cache)",
       "bench_estimate_e2e": "`palpate estimate` end to end", "bench_live": "live, 1 kHz over loopback",
       "bench_uncertainty": "`estimate_uncertainty`", "bench_simulate": "twin: the paper's probing set",
       "bench_study": "`palpate study`", "bench_csv_format": "CSV float formatting",
       "bench_control": "control step"}


def test_every_benchmark_is_in_run_all():
    scripts = {p.stem for p in BENCH.glob("bench_*.py")}
    assert scripts == set(BENCHES) == set(ROW)


@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory):
    """(results.md text, the run's output, its exit code) of every benchmark's --quick run."""
    md = tmp_path_factory.mktemp("bench") / "results.md"
    out = subprocess.run([sys.executable, str(BENCH / "run_all.py"), "--quick", "--in-process", "-o", str(md)],
                         capture_output=True, text=True, timeout=1200)
    return (md.read_text() if md.exists() else ""), out.stdout + out.stderr, out.returncode


@pytest.mark.parametrize("name", BENCHES)
def test_quick_run_writes_its_row(name, quick_runs):
    text, log, rc = quick_runs
    ends = re.findall(rf"^\({name}: \d+ s, exit (-?\d+)\)$", log, flags=re.M)
    start = log.find(f"$ {name}.py")
    assert ends == ["0"], log[start:start + 6000] if start >= 0 else log[-6000:]
    assert "(--quick: small sizes, indicative only)" in text
    assert not re.search(rf"^Failed or skipped: .*\b{name}\b", text, flags=re.M), text
    assert ROW[name] in text, text


def test_every_quick_run_passed(quick_runs):
    text, log, rc = quick_runs
    assert rc == 0 and "Failed or skipped" not in text, log[-3000:]


def test_run_all_keeps_the_hand_written_history(tmp_path):
    from run_all import HISTORY, write_md

    md = tmp_path / "results.md"
    md.write_text(f"# old figures\n\n{HISTORY}\n\n## History\n\nmeasured by hand\n")
    write_md({"bench_estimate": None}, True, md)
    text = md.read_text()
    assert "old figures" not in text and "Failed or skipped: bench_estimate." in text
    assert text.endswith(f"{HISTORY}\n\n## History\n\nmeasured by hand\n")
