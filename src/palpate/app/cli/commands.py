"""The command registry: module names under :mod:`palpate.app`, in ``palpate --help`` order.

A new command is a module ``app/<command>.py`` with ``NAME``, ``HELP``,
``configure(parser)`` and ``run(args) -> int``, added here (docs/architecture.md).
"""

COMMANDS: tuple[str, ...] = (
    "estimate",
    "solve",
    "simulate",
    "simulate_rig",
    "image",
    "demo",
    "study",
    "live",
    "sim_sensor",
    "sweep",
    "sim_plant",
    "control",
    "import_bag",
    "calibrate",
    "validate",
)
