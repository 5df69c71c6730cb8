"""Helpers shared by the twin's tests (imported by name: pytest puts tests/sim on the path)."""

import copy

from palpate.config import validate_config
from palpate.sim.phantom import PhantomConfig


def modified(phantom, **changes):
    """A phantom with ``table__key=value`` (or ``table__sub__key=value``) entries replaced."""
    d = copy.deepcopy(phantom.to_dict())
    for dotted, value in changes.items():
        keys = dotted.split("__")
        node = d
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = value
    return validate_config(PhantomConfig, d)
