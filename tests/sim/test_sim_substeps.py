"""The time sub-steps that retry a sample whose equilibrium is lost (docs/simulator.md §3).

The shooting solve of one chosen sample is made to fail (a stand-in around
:func:`palpate.rod.solve`), so the cascade runs on a short flat run in a second.
"""

from dataclasses import replace

import numpy as np
import pytest

import palpate.sim.runs as runs
from palpate.rod import Status
from palpate.sim.contact_kernel import _SY
from palpate.sim.runs import RunSpec, simulate_continuum_run

K = 60  # the sample made to fail: in contact, the pressures settling
SPEC = RunSpec("III-r1-x0.csv", "III", 1, "continuum", 0.0, (7, 1, 0, 0))


def _forced(monkeypatch, fail_at: float, how_many: int):
    """Make the first ``how_many`` solves whose law is bound at slider position
    ``fail_at`` fail; return the log of (slider y, homotopy allowed, failed) per solve."""
    real = runs.solve
    log, left = [], [how_many]

    def solve(robot, p, *a, contact_law=None, homotopy=True, **kw):
        r = real(robot, p, *a, contact_law=contact_law, homotopy=homotopy, **kw)
        y = None if contact_law is None else float(contact_law.P[_SY])
        fail = y == fail_at and left[0] > 0
        if fail:
            left[0] -= 1
            r = replace(r, converged=False, status=Status.NOT_CONVERGED)
        log.append((y, homotopy, fail))
        return r

    monkeypatch.setattr(runs, "solve", solve)
    return log


@pytest.fixture(scope="module")
def plain(robot, short_phantom):
    return simulate_continuum_run(robot, short_phantom, SPEC, noise=False)


def test_a_lost_sample_is_rescued_by_two_substeps(robot, short_phantom, plain, monkeypatch):
    y_k = float(plain.columns["slider_y"][K])
    log = _forced(monkeypatch, y_k, 1)
    res = simulate_continuum_run(robot, short_phantom, SPEC, noise=False)
    assert res.info["substepped_samples"] == 1
    assert np.all(res.status == 0)
    mine = [i for i, e in enumerate(log) if e[0] == y_k]
    # the sample's own solve (homotopy allowed) failed; the march's half step and its
    # end at t_k are solved without the homotopy
    assert [log[i][1:] for i in mine] == [(True, True), (False, False)]
    assert log[mine[1] - 1][1] is False  # the half step
    # the same equilibrium as the unforced run, to the solver's tolerance
    for c in ("true_px", "true_py", "true_pz"):
        assert abs(res.columns[c][K] - plain.columns[c][K]) <= 1e-9
    for c in ("true_fx", "true_fy", "true_fz"):
        assert abs(res.columns[c][K] - plain.columns[c][K]) <= 1e-8
    # the other samples are the same numbers
    others = np.arange(len(res.status)) != K
    assert np.array_equal(res.columns["base_fz"][others][:K], plain.columns["base_fz"][others][:K])


def test_a_sample_still_lost_after_four_substeps_is_marked(robot, short_phantom, plain,
                                                           monkeypatch):
    y_k = float(plain.columns["slider_y"][K])
    log = _forced(monkeypatch, y_k, 10 ** 6)
    res = simulate_continuum_run(robot, short_phantom, SPEC, noise=False)
    assert res.status[K] == Status.NOT_CONVERGED
    assert np.isnan(res.columns["base_fz"][K]) and np.isnan(res.columns["true_fz"][K])
    assert res.info["substepped_samples"] == 0 and res.info["solver_failures"] == 1
    # solves of sample K's interval: its own, then 2 and 4 sub-steps each ending at t_k
    # (the steps before the end converge); no finer march
    first = next(i for i, e in enumerate(log) if e[0] == y_k)
    tried = log[first:first + 7]
    assert [e[2] for e in tried] == [True, False, True, False, False, False, True]
    assert [e[1] for e in tried] == [True] + [False] * 6
    # the next sample starts from the last good one and converges as usual
    assert log[first + 7][0] == float(plain.columns["slider_y"][K + 1])
    assert np.all(res.status[K + 1:] == 0)
