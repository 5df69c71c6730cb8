"""Digital twin of the paper's probing experiment (Sadati et al., RA-L 2020, §II-C).

A STIFF-FLOP appendage (or a rigid probe) presses on a silicone phantom with an
embedded nut while the phantom slides along -y; every sample is solved to
quasi-static equilibrium by shooting (:func:`palpate.rod.solve`) with the contact law
of :mod:`palpate.sim.contact`, and read by modelled sensors. See docs/simulator.md.

Main entry points: :func:`run_experiment` (the runs and their manifest; the app writes them),
:func:`load_phantom`, :class:`ContactLaw`, :func:`probe_maps` (ground-truth maps);
:class:`palpate.sim.plant.FixedPhantomPlant`, the twin without the slider (pressures in,
readings out, for a controller: docs/control.md).
"""

from .contact import (
                      DIMITRIADIS_BONDED,
                      BoundContactLaw,
                      ContactLaw,
                      ContactSample,
                      nodule_weight,
                      normal_energy,
                      normal_force,
                      normal_stiffness,
                      surface_height_map,
)
from .experiment import (
                      ExperimentRuns,
                      SimulationInputError,
                      plan_runs,
                      run_experiment,
)
from .phantom import RIGID_SCENARIO, PhantomConfig, builtin_phantom_path, load_phantom
from .runs import OFF_PHANTOM, RunResult, RunSpec, SimulationWarning, simulate_continuum_run, simulate_rigid_run
from .sensors import ft_sensor, pressure_transmitter
from .truth import probe_maps, secant_stiffness

__all__ = [
    "run_experiment", "ExperimentRuns", "plan_runs",
    "SimulationInputError", "SimulationWarning",
    "PhantomConfig", "load_phantom", "builtin_phantom_path",
    "RIGID_SCENARIO",
    "ContactLaw", "BoundContactLaw", "ContactSample", "DIMITRIADIS_BONDED",
    "normal_force", "normal_energy", "normal_stiffness", "nodule_weight",
    "surface_height_map",
    "RunSpec", "RunResult", "simulate_continuum_run", "simulate_rigid_run", "OFF_PHANTOM",
    "ft_sensor", "pressure_transmitter",
    "probe_maps", "secant_stiffness",
]
