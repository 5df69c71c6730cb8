"""Smoothing of per-sample estimates over time: Kalman filter (causal) and RTS smoother.

Pure numpy functions over arrays; see :mod:`palpate.filtering.kalman` and
docs/uncertainty.md.
"""

from .kalman import (
    SmoothResult,
    kalman_filter,
    process_noise_for_lag,
    rts_smoother,
    smooth,
    steady_state_gain,
)

__all__ = ["SmoothResult", "kalman_filter", "rts_smoother", "smooth", "steady_state_gain",
           "process_noise_for_lag"]
