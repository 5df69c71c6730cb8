"""The set-up tables of a robot config: validation naming the key, and how they map raw channels."""

from __future__ import annotations

import numpy as np
import pytest

from palpate.calibration.setup import (
    base_reading,
    pair_pressures,
    rotation_from_vector,
    tip_reading,
    tracked_tip,
    vector_from_rotation,
)
from palpate.config import ConfigError, robot_from_dict
from palpate.rod import pack_params

BASE = {"module": {"length": 0.05, "outer_radius": 0.0125, "youngs_modulus": 1e5},
        "chambers": {"radius": 0.0025, "offset": 0.0085, "pair_half_angle": 20.3},
        "environment": {"gravity": [0, 0, 9.81]}}


def _with(**tables):
    d = {k: dict(v) for k, v in BASE.items()}
    d.update(tables)
    return robot_from_dict(d, "r.toml")


@pytest.mark.parametrize("tables, key", [
    ({"mount": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}}, "[mount.rotation]"),
    ({"mount": {"tip_rotation": [[0, 1, 0], [1, 0, 0], [0, 0, 1]]}}, "[mount.tip_rotation]"),  # det -1
    ({"mount": {"moment_scale": 0}}, "[mount.moment_scale]"),
    ({"pressure": {"pairs": [1, 1, 2]}}, "[pressure.pairs]"),
    ({"pressure": {"offsets": [0, 0]}}, "[pressure.offsets"),
    ({"bias": {"base": [0, 0, 0]}}, "[bias.base"),
    ({"tracker": {"offset": [0, 0, 0], "colour": 1}}, "[tracker.colour]"),
    ({"tracker": {"recordings": {"A": {"rotation": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}}}},
     "[tracker.recordings.A.rotation]"),
    ({"module": {**BASE["module"], "stiffening": -1}}, "[module.stiffening]"),
    ({"chambers": {**BASE["chambers"], "layout_angle": 200}}, "[chambers.layout_angle]"),
])
def test_bad_setup_key_is_named(tables, key):
    with pytest.raises(ConfigError) as err:
        _with(**tables)
    assert "r.toml" in str(err.value) and key in str(err.value)


def test_defaults_change_nothing():
    r = _with()
    raw = np.arange(12.0).reshape(2, 6)
    np.testing.assert_array_equal(base_reading(r, raw), raw)
    np.testing.assert_array_equal(tip_reading(r, raw), raw)
    p = np.array([[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(pair_pressures(r, p), p)


def test_default_law_packs_as_before():
    # stiffening 0 and layout 0 leave the kernel parameters of the model.md law untouched
    r = _with()
    r2 = _with(module={**BASE["module"], "stiffening": 0.0}, chambers={**BASE["chambers"], "layout_angle": 0.0})
    np.testing.assert_array_equal(pack_params(r), pack_params(r2))


def test_channel_map_and_offsets():
    r = _with(pressure={"pairs": [2, 3, 1], "offsets": [10.0, 20.0, 30.0]})
    out = pair_pressures(r, np.array([[110.0, 220.0, 330.0]]))
    # p1 drives pair 2, p2 pair 3, p3 pair 1
    np.testing.assert_allclose(out, [[300.0, 100.0, 200.0]])


def test_mount_transform():
    R = rotation_from_vector([0, 0, np.pi / 2])
    r = _with(mount={"rotation": R.tolist(), "offset": [0.0, 0.0, 0.01], "moment_scale": 0.5},
              bias={"base": [1, 0, 0, 0, 0, 0]})
    w = base_reading(r, np.array([[0.0, 0.0, 0.0, 2e-3, 0.0, 0.0]]))[0]
    # bias adds 1 N along sensor x = base y; moment 2e-3 about sensor x = base y, halved,
    # plus offset x F = [0, 0, 0.01] x [0, 1, 0] = [-0.01, 0, 0]
    np.testing.assert_allclose(w, [0, 1, 0, -0.01, 1e-3, 0], atol=1e-15)


def test_tracker_registration():
    R = rotation_from_vector([0.1, -0.2, 0.3])
    r = _with(tracker={"rotation": R.tolist(), "offset": [0.01, 0.02, 0.03],
                       "recordings": {"B": {"offset": [1.0, 0.0, 0.0]}}})
    x, f = tracked_tip(r.tracker.registration(), np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0, 0, 0]]))
    np.testing.assert_allclose(x[0], R @ [0, 0, 1] + [0.01, 0.02, 0.03])
    np.testing.assert_allclose(f[0], R)
    xb, _ = tracked_tip(r.tracker.registration("B"), np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(xb[0], [1.0, 0.0, 1.0])


def test_remount_is_chosen_by_name_only():
    # a recording called B is still scored against the rig's registration unless B is asked for
    from palpate.calibration.setup import registration_of

    r = _with(tracker={"offset": [0.01, 0.0, 0.0], "recordings": {"B": {"offset": [1.0, 0.0, 0.0]}}})
    assert registration_of(r).offset == (0.01, 0.0, 0.0)
    assert registration_of(r, "B").offset == (1.0, 0.0, 0.0)
    with pytest.raises(KeyError, match=r"no tracker registration \[tracker.recordings.C\]; the config has: B"):
        registration_of(r, "C")


def test_uncalibrated_tracker_refuses():
    from palpate.calibration.setup import registration_of
    from palpate.config import UncalibratedTrackerError

    with pytest.raises(UncalibratedTrackerError, match="no \\[tracker\\] table"):
        registration_of(_with())
    r = _with(tracker={"calibrated": False, "recordings": {"B": {"offset": [1.0, 0.0, 0.0]}}})
    with pytest.raises(UncalibratedTrackerError, match="never calibrated"):
        registration_of(r)
    assert registration_of(r, "B").offset == (1.0, 0.0, 0.0)  # the remount itself is registered


def test_force_gain_and_tip_cap():
    from palpate.calibration.setup import tip_cap_weight

    K = [[1.1, 0.0, 0.0], [0.0, 0.9, 0.0], [0.2, 0.3, 0.5]]
    r = _with(mount={"force_gain": K, "tip_mass_beyond": 0.004, "tip_com": [0.0, 0.0, 0.003]})
    w = base_reading(r, np.array([[1.0, 2.0, 3.0, 0.0, 0.0, 0.0]]))[0]
    np.testing.assert_allclose(w[:3], np.asarray(K) @ [1.0, 2.0, 3.0])
    # tip frame tilted 90 deg about x: gravity (0, 0, 9.81) is -y in the tip frame's axes
    Rx = rotation_from_vector([np.pi / 2, 0, 0])
    cap = tip_cap_weight(r, Rx[None])[0]
    np.testing.assert_allclose(cap[:3], [0.0, 0.004 * 9.81, 0.0], atol=1e-12)
    np.testing.assert_allclose(cap[3:], np.cross([0, 0, 0.003], cap[:3]), atol=1e-15)
    # the reading has the cap's weight removed, so a free-air reading of it alone is zero
    raw = cap[None]
    np.testing.assert_allclose(tip_reading(r, raw, Rx[None]), 0.0, atol=1e-15)
    with pytest.raises(ValueError, match="needs the tip frame"):
        tip_reading(r, raw)
    with pytest.raises(ConfigError, match=r"\[mount.force_gain\].*invertible"):
        _with(mount={"force_gain": [[1, 0, 0], [0, 1, 0], [0, 0, 0]]})


@pytest.mark.parametrize("v", [[0.1, 3.13, 0.2], [0, np.pi, 0], [0.3, -0.2, 0.1], [1e-13, 0, 0], [0.01, -3.1, 0.03]])
def test_rotation_vector_round_trip(v):
    np.testing.assert_allclose(rotation_from_vector(vector_from_rotation(rotation_from_vector(v))),
                               rotation_from_vector(v), atol=1e-12)


def test_estimate_path_applies_the_setup():
    from palpate.calibration.setup import raw_to_model

    base = np.arange(12.0).reshape(2, 6)
    p = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    w, q = raw_to_model(_with(), base, p)
    assert w is base and q is p  # no set-up tables: channels untouched
    w, q = raw_to_model(_with(pressure={"pairs": [3, 1, 2]}, mount={"moment_scale": 2.0}), base, p)
    np.testing.assert_array_equal(q, p[:, [1, 2, 0]])
    np.testing.assert_array_equal(w[:, 3:], 2 * base[:, 3:])
