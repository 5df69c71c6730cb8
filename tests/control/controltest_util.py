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

    def force(self, c) -> float:
        """The normal force [N] at the contact point ``c``."""
        return self.k * self.depth(c)

    def __call__(self, c, R) -> np.ndarray:
        F = -self.k * self.depth(c) * self.a
        return np.concatenate([F, np.cross(self.lever, F)])


class SpringPlant:
    """The appendage (shooting to equilibrium) on a :class:`SpringSurface`, fed by a pump:
    ideal sensors, for the controller's closed-form tests. Keeps the true contact point
    and normal force of every step (``surface.force(c)``), and the base readings."""

    def __init__(self, robot, surface: SpringSurface, pump=None):
        from palpate.config import PumpConfig

        self.robot, self.surface = robot, surface
        self.pump = pump if pump is not None else (robot.pump or PumpConfig())
        self.p = np.full(3, self.pump.vent_pressure)
        self.t = 0.0
        self.x = None
        self.contact: list[np.ndarray] = []
        self.force: list[float] = []
        self.pressure: list[np.ndarray] = []
        self.base: list[np.ndarray] = []

    def step(self, command, dt):
        from palpate.rod import solve

        self.p = self.pump.step(self.p, command, dt)
        self.t += dt
        r = solve(self.robot, self.p, contact_law=self.surface, x0=self.x)
        if not r.converged:
            raise RuntimeError(f"the spring plant lost its equilibrium at t = {self.t} s")
        self.x = r.base_wrench
        self.contact.append(r.contact.copy())
        self.force.append(self.surface.force(r.contact))
        self.pressure.append(self.p.copy())
        self.base.append(self.x.copy())
        return self.t, self.x.copy(), self.p.copy()
