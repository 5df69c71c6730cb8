"""Start-up of ``palpate estimate``: building its parser loads neither numba nor the other
commands' packages (so the run file is read while the kernel loads), and the lazily
loaded public names of ``palpate`` and ``palpate.rod`` are the real objects."""

import subprocess
import sys

import pytest

PROBE = """
import sys
from palpate.app.cli.main import build_parser
build_parser({only!r})
heavy = [m for m in ("numba", "palpate.rod.forward", "palpate.imaging", "palpate.sim", "palpate.live")
         if m in sys.modules]
print(",".join(heavy))
"""


def _loaded(only):
    out = subprocess.run([sys.executable, "-c", PROBE.format(only=only)], capture_output=True, text=True,
                         timeout=120, check=True)
    return out.stdout.strip()


def test_estimate_parser_loads_no_kernel_and_no_other_command():
    assert _loaded("estimate") == ""


def test_full_parser_still_builds_every_command():
    # the check above must be able to fail: the full tree does import the other packages
    assert "palpate.imaging" in _loaded(None)


def test_lazy_public_names_are_the_real_objects():
    import palpate
    import palpate.rod
    from palpate.rod import forward, state

    assert palpate.estimate is forward.estimate and palpate.rod.Estimator is forward.Estimator
    assert palpate.Status is state.Status and palpate.rod.DEFAULT_RTOL == forward.DEFAULT_RTOL
    assert "estimate_file" in dir(palpate) and "solve" in dir(palpate.rod)
    with pytest.raises(AttributeError, match="no_such_name"):
        palpate.no_such_name  # noqa: B018
    with pytest.raises(AttributeError, match="no_such_name"):
        palpate.rod.no_such_name  # noqa: B018
