"""Force-controlled palpation by the appendage's own pressures (docs/control.md).

The controller sees only what a real rig gives it: the base F/T reading and the
measured chamber pressures, read through the estimator's kernel. It holds the normal
force at a set-point while the contact point follows a path (hybrid control), with
feedforward from the model's Jacobian of (contact point, normal force) w.r.t. the
pressures (:mod:`.jacobian`, compiled), integral feedback on the estimates, approach
and contact detection, lift-off between lanes, safety limits and a venting watchdog
(:mod:`.controller`). It never imports the twin: a plant is anything with the
:class:`~palpate.control.loop.Plant` protocol (the twin, a pump on UDP, a test spring).
"""

from .jacobian import ContactModel

__all__ = ["ContactModel"]
