"""`palpate estimate --uncertainty / --covariance / --smooth` end to end on a small run file."""

import csv

import numpy as np
import pytest

from palpate.app.cli.main import main
from palpate.io import write_run
from palpate.rod import solve
from palpate.rod.uncertainty import STD_COLUMNS
from palpate.sim.phantom import load_phantom
from palpate.sim.sensors import ft_sensor, pressure_transmitter


@pytest.fixture(scope="module")
def run_file(tmp_path_factory, robot):
    """A slow press (0 → 0.6 N over 120 samples at 50 Hz) read by the twin's sensors."""
    n = 120
    t = np.arange(n) * 0.02
    p = np.tile([0.2, 0.1, 0.05], (n, 1)) * 101325.0
    tip = np.zeros((n, 6))
    tip[:, 2] = -np.linspace(0.0, 0.6, n)
    r = solve(robot, p, tip)
    assert r.converged.all()
    sens = load_phantom().sensors
    rng = np.random.default_rng(0)
    w = ft_sensor(r.base_wrench, sens.base, rng, t)[0]
    pm = pressure_transmitter(p, sens.pressure, rng)[0]
    path = tmp_path_factory.mktemp("run") / "run.csv"
    write_run(path, t, pm, w)
    return path, np.concatenate([r.contact, r.tip_wrench], axis=1)


def _read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def test_uncertainty_columns_and_covariance_file(tmp_path, run_file):
    from palpate.io.covariance import read_covariance

    run, _ = run_file
    out, cov = tmp_path / "est.csv", tmp_path / "cov.parquet"
    assert main(["estimate", str(run), "-o", str(out), "--uncertainty", "--covariance", str(cov), "-q"]) == 0
    rows = _read(out)
    assert list(rows[0])[:11] == ["t", "px", "py", "pz", "fx", "fy", "fz", "mx", "my", "mz", "status"]
    for c in (*STD_COLUMNS, "nonlinearity", "uncertainty_flag", "uncertainty_flag_name"):
        assert c in rows[0]
    std = np.array([[float(r[c]) for c in STD_COLUMNS] for r in rows])
    t, status, C = read_covariance(cov)
    assert C.shape == (len(rows), 9, 9) and (status == 0).all()
    np.testing.assert_allclose(np.sqrt(np.einsum("nii->ni", C)), std, rtol=1e-12)
    np.testing.assert_allclose(C, np.swapaxes(C, 1, 2))
    # never overwrite without --force
    assert main(["estimate", str(run), "-o", str(tmp_path / "other.csv"), "--covariance", str(cov), "-q"]) == 1


def test_smoothing_reduces_the_error(tmp_path, run_file):
    """Every component whose error is noise rather than signal gets better. Not pz: during
    the press the contact point's height moves 7 mm, ~100x its white-noise σ, so
    smoothing it can only add lag (docs/uncertainty.md)."""
    run, truth = run_file
    errs = {}
    for method in ("none", "rts"):
        out = tmp_path / f"{method}.csv"
        assert main(["estimate", str(run), "-o", str(out), "--smooth", method, "--smooth-lag", "4", "-q"]) == 0
        rows = _read(out)
        v = np.array([[float(r[c]) for c in ("px", "py", "pz", "fx", "fy", "fz")] for r in rows])
        e = v - truth[:, :6]
        e -= e.mean(axis=0)  # the run's bias is common to both
        errs[method] = np.sqrt(np.mean(e**2, axis=0))
    keep = [0, 1, 3, 4, 5]  # px, py, fx, fy, fz
    assert np.all(errs["rts"][keep] < 0.8 * errs["none"][keep]), errs


def test_without_a_noise_table_the_error_says_what_to_add(tmp_path, run_file, capsys):
    from palpate.config import builtin_robot_path

    text = builtin_robot_path().read_text()
    bare = tmp_path / "bare.toml"
    bare.write_text(text[: text.index("[noise]")])
    run, _ = run_file
    rc = main(["estimate", str(run), "-o", str(tmp_path / "e.csv"), "--robot", str(bare), "--uncertainty"])
    assert rc == 1
    assert "[noise]" in capsys.readouterr().err
