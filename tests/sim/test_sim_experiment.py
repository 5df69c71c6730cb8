"""The experiment driver and ``palpate simulate``: files, manifest, reproducibility."""

import json

import numpy as np
import pytest
from simtest_util import modified

from palpate.app.cli.main import main
from palpate.app.simulate import simulate_experiment
from palpate.io import read_run
from palpate.io.errors import OutputDirectoryError
from palpate.io.manifest import MANIFEST_FORMAT
from palpate.rod import estimate
from palpate.sim.experiment import SimulationInputError, plan_runs
from palpate.sim.runs import CONTINUUM_COLUMNS, RIGID_COLUMNS, SimulationWarning


@pytest.fixture(scope="module")
def tiny(phantom):
    """2 s runs, two rigid indentations: a whole experiment in about a second."""
    return modified(phantom, setup__duration=2.0, nodule__enabled=False, surface__bumps=[],
                    rigid_probe__indentations=[0.0005, 0.001])


def test_plan_follows_the_interface(phantom):
    specs = plan_runs(phantom, ("I", "IV"), repeats=2, passes=1)
    names = [s.file for s in specs]
    assert names[:2] == ["I-r1-x0.csv", "I-r2-x0.csv"]
    assert "IV-r1-d0.4.csv" in names and len(names) == 2 + 2 * 4
    specs = plan_runs(phantom, ("II",), repeats=1, passes=3)
    assert [s.line_x for s in specs] == pytest.approx([-0.004, 0.0, 0.004])
    assert [s.file for s in specs] == ["II-r1-x-4.csv", "II-r1-x0.csv", "II-r1-x4.csv"]
    with pytest.raises(SimulationInputError, match="unknown scenario 'V'"):
        plan_runs(phantom, ("V",))
    with pytest.raises(SimulationInputError, match="repeats"):
        plan_runs(phantom, ("I",), repeats=0)


def test_experiment_files_and_manifest(tmp_path, robot, tiny):
    out = tmp_path / "exp"
    res = simulate_experiment(out, scenarios=("III", "IV"), repeats=2, phantom=tiny,
                              robot=robot, progress=False, noise=False)
    m = json.loads((out / "manifest.json").read_text())
    assert m == res.manifest
    assert m["format"] == MANIFEST_FORMAT and m["seed"] == 0 and m["noise"] is False
    assert m["surface_height"] == 0.089 and m["slider_speed"] == 0.007
    assert m["sample_rate"] == 50.0 and m["nodule"] is None
    assert m["robot"]["module"]["length"] == 0.05
    assert m["phantom"]["tissue"]["youngs_modulus"] == tiny.tissue.youngs_modulus
    runs = m["runs"]
    assert [r["file"] for r in runs] == ["III-r1-x0.csv", "III-r2-x0.csv", "IV-r1-d0.5.csv",
                                         "IV-r1-d1.csv", "IV-r2-d0.5.csv", "IV-r2-d1.csv"]
    for r in runs:
        for k in ("file", "scenario", "repeat", "probe", "pass_x"):
            assert k in r
        assert (out / r["file"]).is_file()
    assert runs[0]["probe"] == "continuum" and runs[0]["pressures_atm"] == [0.0, 0.0, 0.0]
    assert runs[0]["settled_pressures_atm"] == [-0.1, 0.0, 0.05]
    assert runs[2]["probe"] == "rigid" and runs[2]["indentation"] == 0.0005
    assert m["summary"]["runs"] == 6 and m["summary"]["invalid_samples"] == 0
    # headers: the interface columns, in order
    head = (out / "III-r1-x0.csv").read_text().splitlines()[0].split(",")
    assert tuple(head) == CONTINUUM_COLUMNS
    head = (out / "IV-r1-d1.csv").read_text().splitlines()[0].split(",")
    assert tuple(head) == RIGID_COLUMNS
    # the io layer reads them, and the estimator recovers the truth from the file
    run = read_run(out / "III-r1-x0.csv")
    assert run.valid.all()
    est = estimate(robot, run.base_wrench, run.pressures)
    true = np.stack([run.numeric(f"true_{k}") for k in ("fx", "fy", "fz")], axis=1)
    assert np.abs(est.tip_wrench[:, :3] - true).max() <= 1e-6
    c = np.stack([run.numeric(f"true_p{k}") for k in "xyz"], axis=1)
    assert np.abs(est.contact - c).max() <= 1e-6


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path, robot, tiny):
    kw = dict(scenarios=("II", "IV"), repeats=1, phantom=tiny, robot=robot, progress=False)
    a = simulate_experiment(tmp_path / "a", seed=11, **kw)
    simulate_experiment(tmp_path / "b", seed=11, **kw)
    simulate_experiment(tmp_path / "c", seed=12, **kw)
    for f in a.files:
        assert (tmp_path / "a" / f.name).read_bytes() == (tmp_path / "b" / f.name).read_bytes()
        assert (tmp_path / "a" / f.name).read_bytes() != (tmp_path / "c" / f.name).read_bytes()
    assert (tmp_path / "a" / "manifest.json").read_bytes() == \
        (tmp_path / "b" / "manifest.json").read_bytes()


def test_worker_count_changes_nothing(tmp_path, robot, tiny):
    """Runs simulated on two processes are the serial runs byte for byte, in plan order."""
    kw = dict(scenarios=("I", "III", "IV"), repeats=1, phantom=tiny, robot=robot, progress=False,
              seed=5)
    serial = simulate_experiment(tmp_path / "one", workers=1, **kw)
    seen = []
    from palpate.sim import run_experiment

    par = run_experiment(kw["scenarios"], 1, 1, 5, True, tiny, robot, workers=2,
                         progress=lambda done, total, what: seen.append((done, total)))
    assert [r.spec.file for r in par.runs] == [f.name for f in serial.files]
    simulate_experiment(tmp_path / "two", workers=2, **kw)
    for f in serial.files:
        assert (tmp_path / "two" / f.name).read_bytes() == f.read_bytes(), f.name
    assert (tmp_path / "two" / "manifest.json").read_bytes() == \
        (tmp_path / "one" / "manifest.json").read_bytes()
    assert seen[-1][0] == seen[-1][1] and all(a <= b for (a, _), (b, _) in zip(seen, seen[1:]))


def test_never_overwrites_without_force(tmp_path, robot, tiny):
    out = tmp_path / "exp"
    kw = dict(repeats=1, phantom=tiny, robot=robot, progress=False)
    simulate_experiment(out, scenarios=("III",), **kw)
    before = (out / "III-r1-x0.csv").read_bytes()
    with pytest.raises(OutputDirectoryError, match="not empty"):
        simulate_experiment(out, scenarios=("III",), seed=3, **kw)
    assert (out / "III-r1-x0.csv").read_bytes() == before
    (out / "notes.txt").write_text("mine")
    simulate_experiment(out, scenarios=("II",), seed=3, force=True, **kw)
    assert not (out / "III-r1-x0.csv").exists()  # stale run of the old manifest
    assert (out / "notes.txt").read_text() == "mine"
    assert [r["file"] for r in json.loads((out / "manifest.json").read_text())["runs"]] == \
        ["II-r1-x0.csv"]


def test_probe_never_reaching_the_tissue_is_reported(tmp_path, robot, tiny):
    far = modified(tiny, setup__surface_height=0.2)
    with pytest.warns(SimulationWarning, match="never reached the tissue"):
        res = simulate_experiment(tmp_path / "x", scenarios=("III",), repeats=1, phantom=far,
                                  robot=robot, progress=False)
    assert res.summary["runs_without_contact"] == 1


def test_cli_simulate(tmp_path, tiny, capsys):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(_toml(tiny.to_dict()))
    out = tmp_path / "cli"
    rc = main(["simulate", "--out", str(out), "--scenarios", "III", "IV", "--repeats", "1",
               "--seed", "4", "--no-noise", "--phantom", str(cfg), "--quiet"])
    assert rc == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["seed"] == 4 and m["noise"] is False and len(m["runs"]) == 3
    rc = main(["simulate", "--out", str(out), "--scenarios", "III", "--phantom", str(cfg), "-q"])
    assert rc == 1
    assert "--force" in capsys.readouterr().err
    rc = main(["simulate", "--out", str(tmp_path / "o2"), "--scenarios", "V", "-q",
               "--phantom", str(cfg)])
    assert rc == 1 and "unknown scenario" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(_toml({**tiny.to_dict(), "nodule": {"centre": [0.5, 0.1]}}))
    rc = main(["simulate", "--out", str(tmp_path / "o3"), "-q", "--phantom", str(bad)])
    err = capsys.readouterr().err
    assert rc == 1 and "nodule.centre" in err and "outside the tissue block" in err


def _toml(d, prefix=""):
    """Minimal TOML writer for the phantom dict (tables, arrays of tables, scalars)."""
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                tables.append(("[" + k, item))
        else:
            lines.append(f"{k} = {_val(v)}")
    out = "\n".join(lines) + "\n"
    for k, v in tables:
        if k.startswith("["):
            out += f"[[{prefix}{k[1:]}]]\n" + _toml(v, "")
        else:
            name = f"{prefix}{k}"
            sub = _toml(v, name + ".")
            out += f"[{name}]\n" + sub
    return out


def _val(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    return repr(v)


def test_bad_worker_count_is_refused(robot, tiny):
    from palpate.sim import run_experiment

    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers must be a positive integer"):
            run_experiment(("III",), 1, 1, 0, True, tiny, robot, workers=bad)
