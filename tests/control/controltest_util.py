"""Helpers shared by the controller tests (imported by name: pytest puts tests/control on
the path)."""

from __future__ import annotations

import numpy as np


class SpringSurface:
    """A plane ``z = h`` (base frame, z down into it) pushing back linearly.

    ``F = -k δ (ν + μ ŝ)`` with ``δ = c_z - h`` (0 above the plane), acting at
    ``c + lever``: the moment about ``c`` is ``lever × F``. The closed-form tissue of
    docs/control.md §5.
    """

    def __init__(self, h: float, k: float, mu_s=(0.0, 0.0, 0.0), lever=(0.0, 0.0, 0.0)):
        self.h, self.k = float(h), float(k)
        self.a = np.array([0.0, 0.0, 1.0]) + np.asarray(mu_s, float)
        self.lever = np.asarray(lever, float)

    def depth(self, c) -> float:
        return max(float(c[2]) - self.h, 0.0)

    def __call__(self, c, R) -> np.ndarray:
        F = -self.k * self.depth(c) * self.a
        return np.concatenate([F, np.cross(self.lever, F)])
