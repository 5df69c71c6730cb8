"""Every column name of palpate's files, defined once (formats: docs/file-formats.md).

Run files (the twin writes them, ``read_run`` and the imaging read them), estimator
output, and the twin's ground truth. Tuples, in file order.
"""

from __future__ import annotations

__all__ = [
    "WRENCH_KEYS", "TIME_COLUMN", "SLIDER_COLUMN", "SIM_STATUS_COLUMN",
    "PRESSURE_COLUMNS", "BASE_COLUMNS", "TIP_COLUMNS", "PROBE_COLUMNS",
    "REQUIRED_COLUMNS", "RIGID_REQUIRED_COLUMNS", "OPTIONAL_COLUMNS",
    "TRUTH_COLUMNS", "TRUE_PRESSURE_COLUMNS", "CONTINUUM_COLUMNS", "RIGID_COLUMNS",
    "CONTACT_COLUMNS", "TIP_LOAD_COLUMNS", "ESTIMATE_COLUMNS", "TIP_FRAME_COLUMNS",
    "STD_COLUMNS", "UNCERTAINTY_COLUMNS",
    "TRACKER_TIP_COLUMNS", "TRACKER_QUAT_COLUMNS", "TRACKER_BASE_COLUMNS",
    "CONTROL_PHASE_COLUMN", "TRACK_PHASE",
]

#: components of a wrench: force [N] then moment [N·m]
WRENCH_KEYS = ("fx", "fy", "fz", "mx", "my", "mz")

TIME_COLUMN = "t"
SLIDER_COLUMN = "slider_y"
SIM_STATUS_COLUMN = "sim_status"
#: a force-controlled sweep's phase per sample (``palpate sweep``, ``palpate control``;
#: docs/control.md §4): an integer, :class:`palpate.control.controller.Phase`
CONTROL_PHASE_COLUMN = "control_phase"
#: the phase value of a sweep's tracking samples (force held, contact point along the
#: lane): the samples the imaging uses (``Phase.TRACK`` is defined as this)
TRACK_PHASE = 4
#: gauge chamber pressures (unit given when reading; Pa in the twin's files)
PRESSURE_COLUMNS = ("p1", "p2", "p3")
#: base force/torque sensor reading, base frame, about the sensor origin
BASE_COLUMNS = tuple(f"base_{k}" for k in WRENCH_KEYS)
#: tip force/torque sensor reading, sensor frame (rigid probe: base axes)
TIP_COLUMNS = tuple(f"tip_{k}" for k in WRENCH_KEYS)
#: the rigid probe's contact point [m], base frame
PROBE_COLUMNS = ("probe_x", "probe_y", "probe_z")

#: a continuum run file must have these
REQUIRED_COLUMNS = (TIME_COLUMN, *PRESSURE_COLUMNS, *BASE_COLUMNS)
#: a rigid-probe run file must have these
RIGID_REQUIRED_COLUMNS = (TIME_COLUMN, *PROBE_COLUMNS, *TIP_COLUMNS)
#: and may have these
OPTIONAL_COLUMNS = (*TIP_COLUMNS, SLIDER_COLUMN, SIM_STATUS_COLUMN, CONTROL_PHASE_COLUMN)

#: the twin's ground truth (contact point, tip load, stiffness, surface, indentation)
TRUTH_COLUMNS = ("true_px", "true_py", "true_pz", "true_fx", "true_fy", "true_fz",
                 "true_mx", "true_my", "true_mz", "true_kz", "true_ky", "true_surface",
                 "true_indentation")
TRUE_PRESSURE_COLUMNS = ("true_p1", "true_p2", "true_p3")
#: the twin's continuum run file, in order
CONTINUUM_COLUMNS = (TIME_COLUMN, SLIDER_COLUMN, *PRESSURE_COLUMNS, *BASE_COLUMNS, *TIP_COLUMNS,
                     SIM_STATUS_COLUMN, *TRUTH_COLUMNS, *TRUE_PRESSURE_COLUMNS)
#: the twin's rigid-probe run file, in order
RIGID_COLUMNS = (TIME_COLUMN, SLIDER_COLUMN, *PROBE_COLUMNS, *TIP_COLUMNS, SIM_STATUS_COLUMN,
                 *TRUTH_COLUMNS)

#: estimator output: contact point c [m], tip load [N, N·m] (base frame, about c)
CONTACT_COLUMNS = ("px", "py", "pz")
TIP_LOAD_COLUMNS = WRENCH_KEYS
ESTIMATE_COLUMNS = (TIME_COLUMN, *CONTACT_COLUMNS, *TIP_LOAD_COLUMNS, "status")
#: tip frame R(l_m), row-major
TIP_FRAME_COLUMNS = tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))

#: estimator output with ``--uncertainty``: 1σ of each output [m, N, N·m], then the check
STD_COLUMNS = tuple(f"{n}_std" for n in (*CONTACT_COLUMNS, *TIP_LOAD_COLUMNS))
UNCERTAINTY_COLUMNS = (*STD_COLUMNS, "nonlinearity", "uncertainty_flag", "uncertainty_flag_name")
#: recordings of a real rig (read_recording): tracked tip sensor position [m] and
#: orientation (unit quaternion, scalar first), tracked base sensor [m]; tracker frame
TRACKER_TIP_COLUMNS = ("em_tip_x", "em_tip_y", "em_tip_z")
TRACKER_QUAT_COLUMNS = ("em_tip_qw", "em_tip_qx", "em_tip_qy", "em_tip_qz")
TRACKER_BASE_COLUMNS = ("em_base_x", "em_base_y", "em_base_z")
