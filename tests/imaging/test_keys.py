"""Channel and map names: a wrong one fails loudly (imaging/keys.py)."""

import numpy as np
import pytest
from synthetic import linear_spring_experiment

from palpate.imaging import ImagingSettings, Source, process_runs
from palpate.imaging.keys import Channels, is_name
from palpate.imaging.types import Maps


@pytest.mark.parametrize("name", ["kz_B", "ky_star_T", "e_R_true", "sem_kz_star_B", "sigma_kz_B",
                                  "sem_surface_R_true", "x", "d", "dd", "p3", "var_pz", "e_ideal",
                                  "fz_true", "cov_fzpz_B"])
def test_names_of_the_grammar(name):
    assert is_name(name)


@pytest.mark.parametrize("name", ["kz_start_B", "kz", "kz_b", "sem_", "kz_B_true", "fz_X", "", 3])
def test_other_names_are_refused(name):
    assert not is_name(name)
    ch = Channels({"kz_B": np.zeros(2)})
    with pytest.raises(KeyError, match="not a channel or map name"):
        ch[name]
    with pytest.raises(KeyError):
        name in ch  # noqa: B015 - a typo in a test must not read as "absent"
    with pytest.raises(KeyError):
        ch[name] = np.zeros(2)
    with pytest.raises(KeyError):
        Channels({name: np.zeros(2)})


def test_source_key_checks_the_quantity():
    assert Source.B.key("kz_star") == "kz_star_B"
    with pytest.raises(KeyError, match="kz_start"):
        Source.B.key("kz_start")


def test_the_core_results_hold_checked_names():
    runs = linear_spring_experiment(kz=300.0, repeats=1, t_contact=6.0)
    core = process_runs(runs, ImagingSettings(estimation={"tare": "none"}, detection={"bootstrap": 0}))
    assert isinstance(core.maps.values, Channels) and "kz_B" in core.maps.values
    assert all(isinstance(p.channels, Channels) for p in (*core.runs, *core.pairs))
    with pytest.raises(KeyError):
        core.maps.values.get("kz_start_B")
    with pytest.raises(KeyError):
        Maps(np.zeros(1), np.zeros(1), {"kzB": np.zeros((1, 1))})
