"""End to end with the real kernel: solve -> run file -> ``palpate estimate`` recovers the tip load.

The run file is made by the shooting solver (docs/model.md §8, boundary-value problem) and
estimated by the forward method; the round trip must close to 1e-9.
"""

import json

import numpy as np
import pytest

from palpate import rod
from palpate.app.cli.main import main
from palpate.config import load_robot
from palpate.io import read_estimate, read_shape, write_run
from palpate.units import ATM


@pytest.fixture(scope="module")
def solved():
    robot = load_robot("stiff-flop")
    rng = np.random.default_rng(7)
    n = 12
    p = rng.uniform(-0.1, 0.7, (n, 3)) * ATM
    w = np.zeros((n, 6))
    w[:, :2] = rng.uniform(-0.1, 0.1, (n, 2))
    w[:, 2] = -rng.uniform(0.0, 0.5, n)  # the tissue pushes back up (-z)
    res = rod.solve(robot, p, tip_wrench=w)
    ok = np.asarray(res.converged, bool)
    assert ok.sum() >= 8
    return robot, p[ok], w[ok], np.asarray(res.base_wrench)[ok], np.asarray(res.contact)[ok]


def test_estimate_recovers_tip_load(tmp_path, capsys, solved):
    robot, p, w, base, contact = solved
    n = len(p)
    run = write_run(tmp_path / "run.csv", np.arange(n) * 0.02, p, base, pressure_unit="atm",
                    extra={"true_fz": w[:, 2]})
    out = tmp_path / "est.csv"
    rc = main(["estimate", str(run), "-o", str(out), "--pressure-unit", "atm", "--rtol", "1e-10",
               "--atol", "1e-13", "--keep-columns", "--shape", str(tmp_path / "s.npz"),
               "--shape-points", "5", "--chunk", "5"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    est = read_estimate(out)
    assert (est.status == 0).all()
    np.testing.assert_allclose(est.tip_wrench, w, atol=1e-8)
    # The solver's own integration runs at the kernel's default tolerance.
    np.testing.assert_allclose(est.contact, contact, atol=1e-7)
    np.testing.assert_array_equal(np.array(est.extra["true_fz"], float), w[:, 2])
    shape = read_shape(tmp_path / "s.npz")
    np.testing.assert_allclose(shape["s"], np.linspace(0, robot.module.length, 5))
    # The module starts at the end of the rigid connector, l_b along z (docs/model.md §7).
    np.testing.assert_allclose(shape["shape"][:, 0], np.tile([0, 0, robot.base.length], (n, 1)),
                               atol=1e-12)
    assert f"{n} samples" in captured.out and f"ok {n}" in captured.out


def test_solve_json_matches_library(capsys, solved):
    robot, p, w, base, contact = solved
    # Pressures with a unit suffix, negative ones included (argparse must not take
    # "-0.05atm" for an option).
    argv = ["solve", "--pressure", *(f"{float(x) / ATM!r}atm" for x in p[0]),
            "--tip-force", *(repr(float(x)) for x in w[0, :3])]
    rc = main(argv + ["--json"])
    out = capsys.readouterr().out
    assert rc == 0
    res = json.loads(out)
    assert res["converged"] is True
    np.testing.assert_allclose(res["base_force"], base[0, :3], atol=1e-9)
    np.testing.assert_allclose(res["base_moment"], base[0, 3:], atol=1e-10)
    np.testing.assert_allclose(res["contact"], contact[0], atol=1e-9)
    frame = np.array(res["tip_frame"])
    # R is integrated, not re-orthonormalised: orthogonal to the integration tolerance.
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-6)
    rc = main(argv)
    text = capsys.readouterr().out
    assert rc == 0 and "converged: yes" in text


def test_no_contact_reads_the_weight(capsys):
    # Straight, unpressurised, nothing touching: the base carries the whole weight (+z).
    robot = load_robot("stiff-flop")
    rc = main(["solve", "--pressure", "0", "0", "0", "--tip-force", "0", "0", "0", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert rc == 0
    g = np.array([0, 0, 9.81])
    np.testing.assert_allclose(res["base_force"], robot.total_mass * g, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res["base_moment"], 0, atol=1e-12)
    # Straight down, a little longer than at rest: the module stretches under its weight.
    np.testing.assert_allclose(res["contact"][:2], 0, atol=1e-12)
    assert robot.straight_length < res["contact"][2] < robot.straight_length + 1e-3
