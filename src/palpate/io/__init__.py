"""Reading and writing palpate's files: run CSVs, estimator output, backbone shapes.

Formats are described in ``docs/file-formats.md``. All writers are atomic (a temporary
file moved into place) and refuse to replace an existing file unless ``force=True``.
Readers raise :class:`RunFileError` with the file, line number, 1-based data row and
column in the message.

One module per file contract: :mod:`~palpate.io.columns` (every column name),
:mod:`~palpate.io.manifest` (the experiment manifest), :mod:`~palpate.io.table` (the one
table reader and writer), :mod:`~palpate.io.atomic` (the one atomic writer). Importing
this package does not import the numba kernel.
"""

from .errors import OutputDirectoryError, OutputExistsError, OutputWriteError, RowProblem, RunFileError
from .estimates import (
    ESTIMATE_COLUMNS,
    TIP_FRAME_COLUMNS,
    EstimateTable,
    read_estimate,
    read_shape,
    write_estimate,
    write_shape,
)
from .experiment import Experiment, read_experiment
from .manifest import Manifest, ManifestError, ManifestRun, read_manifest
from .plausibility import PlausibilityWarning, PressureUnitWarning, check_pressure_units
from .runs import (
    OPTIONAL_COLUMNS,
    REQUIRED_COLUMNS,
    RunData,
    RunInfo,
    read_run,
    run_from_columns,
    write_run,
)
from .table import read_table, write_table

__all__ = [
    "RunFileError",
    "OutputExistsError",
    "OutputWriteError",
    "RowProblem",
    "RunData",
    "RunInfo",
    "read_run",
    "run_from_columns",
    "read_experiment",
    "Experiment",
    "write_run",
    "REQUIRED_COLUMNS",
    "OPTIONAL_COLUMNS",
    "ESTIMATE_COLUMNS",
    "TIP_FRAME_COLUMNS",
    "EstimateTable",
    "write_estimate",
    "read_estimate",
    "write_shape",
    "read_shape",
    "read_table",
    "write_table",
    "OutputDirectoryError",
    "Manifest",
    "ManifestRun",
    "ManifestError",
    "read_manifest",
    "PlausibilityWarning",
    "PressureUnitWarning",
    "check_pressure_units",
]
