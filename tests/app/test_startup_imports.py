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


MISSING = """
import sys
from palpate.app.cli.main import main
rc = main({argv!r})
print(rc, "numba" in sys.modules)
"""


@pytest.mark.parametrize("argv", [
    ["estimate", "{missing}", "-o", "{tmp}/out.csv"],
    ["live", "--replay", "{missing}", "-o", "{tmp}/live.csv"],
    ["sim-sensor", "--run", "{missing}"],
    ["image", "{missing}", "-o", "{tmp}/img"],
])
def test_a_missing_input_file_is_reported_before_any_kernel_loads(tmp_path, argv):
    """Issue 16 case 11: a typo in the input name waited 13-27 s for the kernel to load.
    Now the error comes first, and numba is not even imported."""
    missing = str(tmp_path / "no-such-run.csv")
    argv = [a.format(missing=missing, tmp=tmp_path) for a in argv]
    out = subprocess.run([sys.executable, "-c", MISSING.format(argv=argv)], capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.split() == ["1", "False"], out.stdout + out.stderr
    assert f"{missing}: " in out.stderr and "not found" in out.stderr
