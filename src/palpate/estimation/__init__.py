"""The estimation stage: run records in, estimated runs out (docs/architecture.md).

:func:`estimate_runs` (and :func:`estimate_experiment` for a manifest's runs) prepares
and estimates every run the imaging, the demo and the study use;
:func:`estimate_file` is ``palpate estimate``'s job on one run file, over
:func:`estimate_run`; :func:`estimate_samples` is the batch road from a rig's raw
channels (``palpate validate`` too), :func:`sample_estimator` the same one sample at a
time (``palpate live``). The records are :class:`EstimatedRun` (:mod:`.types`). Importing
this package loads no numba: the kernel loads on the first estimate.
"""

from .batch import EstimateSummary, RunEstimate, estimate_file, estimate_run
from .kernel import estimate_samples
from .settings import EstimationSettings
from .stage import estimate_experiment, estimate_manifest, estimate_runs, experiment_robot, tip_sensor_to_base
from .streaming import sample_estimator
from .types import EstimatedRun

__all__ = ["EstimationSettings", "EstimatedRun", "estimate_runs", "estimate_experiment", "estimate_manifest",
           "experiment_robot", "tip_sensor_to_base", "estimate_file", "estimate_run", "estimate_samples",
           "sample_estimator", "EstimateSummary", "RunEstimate"]
