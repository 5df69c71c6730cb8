"""The continuum probe alone (scenarios I–III) on twin phantoms it was not tuned on:
a nut whose centre, depth, size and rotation the study draws from a seed is found
near where it is, and a surface hump alone is not taken for one.

The study's own path (:func:`palpate.study.run.run_phantom`): the embedded-nut twin,
the estimator on the simulated base readings, the imaging and its detection policy,
at the study's default size (2 repeats, 3 passes, 12 s runs).
"""

from __future__ import annotations

from palpate.config import load_robot, validate_config
from palpate.sim import load_phantom
from palpate.study import StudyConfig
from palpate.study.run import PhantomSpec, run_phantom

SEED = 7  # drawn once, not chosen by outcome


def _spec(nodule_rate: float, hump_rate: float, index: int = 0, **experiment) -> PhantomSpec:
    cfg = validate_config(StudyConfig, {"nodule": {"rate": nodule_rate, "depth": [0.001, 0.003]},
                                  "hump": {"rate": hump_rate}, "experiment": experiment},
                          "test study")
    base, robot = load_phantom(cfg.phantom), load_robot(cfg.robot)
    return PhantomSpec(index, SEED, cfg, base.to_dict(),
                       robot.model_dump(mode="json", exclude_none=True))


def test_drawn_nut_is_found_by_the_continuum_probe_and_its_null_twin_pairs():
    res = run_phantom(_spec(1.0, 0.0, null_twins=True))
    assert res.status == "ok", res.status
    d, det = res.draw, res.detections["I+II+III"]
    assert d.nodule and not d.hump
    assert det.detected and det.found, (d, det)
    assert det.error_mm <= 3.0, (d, det)
    # the twin (nut off) is paired on the two surveys, whatever either's second look did:
    # its C map has the same cells, and the nut's own rise shows over the disc
    tw = res.twin
    assert tw["declared"] == 0, tw
    assert tw["paired_rise_pct"] > 20.0 and tw["paired_z"] >= 5.0, tw
    assert tw["tip_over"] == 1 and tw["detectable"] == 1, tw


def test_drawn_hump_alone_is_not_a_nodule():
    res = run_phantom(_spec(0.0, 1.0))
    assert res.status == "ok", res.status
    d, det = res.draw, res.detections["I+II+III"]
    assert d.hump and not d.nodule
    assert not det.detected, (d, det)
