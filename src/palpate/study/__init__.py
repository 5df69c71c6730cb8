"""Detection performance over many random phantoms, run on Dask (``palpate study``).

:func:`draw_phantom` draws phantom ``i`` of a study from ``(seed, i)`` only;
:func:`run_phantom` simulates, estimates, images and detects one phantom in memory;
:func:`run_study` runs them as Dask tasks; :func:`summarise` gives sensitivity,
specificity, localisation error and the ROC curve. See docs/study.md.
"""

from .config import NUTS, StudyConfig, load_study_config
from .draw import PhantomDraw, build_phantom, check_area, draw_phantom
from .engine import SCHEDULER_ENV, StudyRun, open_client, run_study
from .run import DETECTION_FIELDS, Detection, PhantomResult, PhantomSpec, result_row, run_phantom, twin_seed
from .summary import auc, roc_curve, summarise, wilson

__all__ = [
    "NUTS", "StudyConfig", "load_study_config",
    "PhantomDraw", "draw_phantom", "build_phantom", "check_area",
    "PhantomSpec", "PhantomResult", "Detection", "run_phantom", "result_row", "twin_seed",
    "DETECTION_FIELDS",
    "open_client", "run_study", "StudyRun", "SCHEDULER_ENV",
    "summarise", "roc_curve", "auc", "wilson",
]
