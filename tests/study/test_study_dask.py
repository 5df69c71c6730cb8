"""``palpate study`` on Dask: worker count, resume, a killed worker, bad options.

Tiny studies (two 2.5 s runs per phantom) on loopback LocalClusters; every cluster and
client is closed, and every wait is bounded in time.
"""

import argparse
import math
import os
import signal
import threading
import time

import distributed
import pytest

from palpate.app import study as app
from palpate.app.cli.main import main

TINY = """
[area]
x = [-0.001, 0.001]
y = [0.098, 0.102]
[experiment]
scenarios = ["I", "II"]
repeats = 1
passes = 1
duration = 2.5
subsets = [["I"]]
"""
#: columns that say where and how long, not what
COST = {"time_s", "cpu_s", "worker"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    p = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    p.write_text(TINY)
    return str(p)


def _args(tiny, out, n=4, **kw):
    a = dict(phantoms=n, seed=5, scenarios=None, repeats=None, passes=None, scheduler=None,
             workers=None, config=tiny, out=str(out), no_progress=True)
    a.update(kw)
    return argparse.Namespace(**a)


def _cluster(n):
    import logging

    cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                       silence_logs=logging.ERROR, memory_limit=0)
    return cluster, distributed.Client(cluster)


@pytest.fixture(scope="module")
def one_worker():
    cluster, client = _cluster(1)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def two_workers():
    cluster, client = _cluster(2)
    yield client
    client.close()
    cluster.close()


def _rows(out):
    from palpate.io.study_results import StudyResults
    t = StudyResults._read(out / "results.csv")[0]
    return t


def _same(a, b):
    """Rows equal column by column (NaN equals NaN), cost columns left out."""
    assert sorted(a) == sorted(b)
    for i in a:
        ra, rb = a[i], b[i]
        assert set(ra) == set(rb)
        for k in ra:
            if k in COST:
                continue
            va, vb = ra[k], rb[k]
            assert va == vb or (isinstance(va, float) and math.isnan(va) and math.isnan(vb)), (i, k, va, vb)


@pytest.fixture(scope="module")
def reference(tiny, one_worker, tmp_path_factory):
    """The study on one worker, in two steps: 2 phantoms, then resumed to 4."""
    out = tmp_path_factory.mktemp("ref") / "study"
    first = app.run_in_dir(_args(tiny, out, n=2), client=one_worker, figures=False)
    second = app.run_in_dir(_args(tiny, out, n=4), client=one_worker)
    return out, first, second


def test_resume_skips_finished_phantoms(reference):
    out, first, second = reference
    assert (first["ran_now"], first["skipped_finished"]) == (2, 0)
    assert (second["ran_now"], second["skipped_finished"]) == (2, 2)
    assert second["phantoms"] == 4 and second["workers"] == 1
    rows = _rows(out)
    assert sorted(rows) == [0, 1, 2, 3]
    assert all(r["status"] == "ok" for r in rows.values())
    assert len((out / "results.csv").read_text().splitlines()) == 5     # header + 4, no duplicate
    for k in ("phantoms", "sensitivity", "specificity", "auc", "localisation_error_mm",
              "elapsed_s", "workers"):
        assert k in second
    assert (out / "index.html").exists() and (out / "plot" / "roc.png").exists()



def test_a_finished_study_runs_nothing(reference, tiny, one_worker):
    again = app.run_in_dir(_args(tiny, reference[0]), client=one_worker, figures=False)
    assert (again["ran_now"], again["skipped_finished"], again["phantoms"]) == (0, 4, 4)


def test_two_workers_equal_one_worker_row_for_row(reference, tiny, two_workers, tmp_path, monkeypatch):
    # through the scheduler's address, as on a cluster (DASK_SCHEDULER_ADDRESS = --scheduler)
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", two_workers.scheduler.address)
    res = app.run_in_dir(_args(tiny, tmp_path / "s2"), figures=False)
    assert res["workers"] == 2 and res["ran_now"] == 4
    rows = _rows(tmp_path / "s2")
    _same(rows, _rows(reference[0]))
    assert len({r["worker"] for r in rows.values()}) == 2   # both workers took part


def test_other_settings_in_the_same_dir_is_an_error(reference, tiny, capsys):
    rc = main(["study", "--phantoms", "4", "--seed", "5", "--config", tiny, "--repeats", "2",
               "-o", str(reference[0]), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 1 and "other settings" in err and "experiment.repeats: 1 there, 2 now" in err


def test_killed_worker_gives_a_complete_unduplicated_table(reference, tiny, two_workers, tmp_path):
    out = tmp_path / "killed"
    result, error = {}, {}

    def go():
        try:
            result["study"] = app.run_in_dir(_args(tiny, out, n=2), client=two_workers, delay_s=1.5,
                                             figures=False)
        except BaseException as err:  # noqa: BLE001 - re-raised in the test thread
            error["e"] = err

    th = threading.Thread(target=go, daemon=True)
    th.start()
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        busy = {w: ts for w, ts in two_workers.processing().items() if ts}
        victim = next(iter(busy), None)
        time.sleep(0.1)
    assert victim is not None, "no task started within 60 s"
    pid = two_workers.run(os.getpid, workers=[victim])[victim]
    os.kill(pid, signal.SIGKILL)                 # dies mid-task; the nanny restarts it
    th.join(timeout=240)
    assert not th.is_alive(), "study did not finish within 240 s of the kill"
    assert "e" not in error, error.get("e")
    assert result["study"]["failed"] == {}
    rows = _rows(out)
    assert len((out / "results.csv").read_text().splitlines()) == 3     # header + 2, no duplicate
    ref = _rows(reference[0])
    _same(rows, {i: ref[i] for i in (0, 1)})


@pytest.mark.parametrize("argv, msg", [
    (["--phantoms", "0"], "--phantoms: expected a positive integer"),
    (["--phantoms", "2", "--workers", "0"], "--workers: expected a positive integer"),
    (["--phantoms", "2", "--seed", "-3"], "--seed: expected a non-negative integer"),
])
def test_bad_numbers_are_usage_errors(argv, msg, tmp_path, capsys):
    assert main(["study", *argv, "-o", str(tmp_path / "x")]) == 2
    assert msg in capsys.readouterr().err


@pytest.mark.parametrize("extra, msg", [
    (["--scenarios", "I", "V"], "unknown scenario(s) V"),
    (["--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], "--workers: not with --scheduler"),
    (["--config", "nowhere.toml"], "study config file not found"),
])
def test_bad_options_are_clear_errors(extra, msg, tmp_path, capsys):
    rc = main(["study", "--phantoms", "2", "-o", str(tmp_path / "x"), "--no-progress", *extra])
    assert rc == 1
    assert msg in capsys.readouterr().err
