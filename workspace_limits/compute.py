# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Compute the dynamic workspace limits of a loaded trajectory (seed 3.3.2, 3.4.2).

Thin layer over the limits engine: the exact closed-form limits
(:func:`workspace_limits.exact.dynamic_limits`) or the seed's constant-step
steepest descent (:func:`workspace_limits.seed_method.seed_limits`, eq. 3-15,
3-16, Fig. 3.1) with its Table 3.1 targets, plus the limits of the neutral pose
that the evaluation compares against, and the display filter of seed 3.4.2.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.params import MotionCueingParams
from workspace_limits import ReportInputError

if TYPE_CHECKING:  # the engine reads no files: a loaded Recording is only passed in
    from workspace_limits.io.load import Recording

FloatArray = NDArray[np.float64]

METHODS = ('exact', 'steepest_descent')


@dataclass(frozen=True)
class LimitSettings:
    """How the limits are computed: ``method``, half ``stroke_m``, seed ``step``."""

    method: str
    stroke_m: float
    step: float
    filter_tau_s: float


@dataclass
class TrajectoryLimits:
    """Limits of every sample and of the neutral pose.

    ``lower`` / ``upper`` (N, 6): unfiltered limits, NaN where not ``feasible``
    (N,). ``neutral_lower`` / ``neutral_upper`` (6,): limits of the null pose.
    """

    lower: FloatArray
    upper: FloatArray
    feasible: NDArray[np.bool_]
    neutral_lower: FloatArray
    neutral_upper: FloatArray
    settings: LimitSettings


def make_settings(params: MotionCueingParams, *, method: str = 'exact',
                  stroke_m: float | None = None, step: float | None = None,
                  filter_tau_s: float | None = None) -> LimitSettings:
    """Return validated settings, defaults from ``params``; raise ReportInputError."""
    if method not in METHODS:
        raise ReportInputError(f'--method must be one of {", ".join(METHODS)}, got {method!r}')
    geometry = params.platform
    stroke = geometry.usable_stroke_m if stroke_m is None else float(stroke_m)
    if not (math.isfinite(stroke) and 0.0 < stroke <= geometry.stroke_m):
        raise ReportInputError(f'--stroke-m must be in (0, {geometry.stroke_m}] m '
                               f'(platform.stroke_m), got {stroke_m}')
    step_v = params.limits.seed_step if step is None else float(step)
    if not (math.isfinite(step_v) and 0.0 < step_v < 0.5):
        raise ReportInputError(f'--step must be in (0, 0.5), got {step}')
    tau = params.limits.filter_tau_s if filter_tau_s is None else float(filter_tau_s)
    if not (math.isfinite(tau) and tau >= 0.0):
        raise ReportInputError(f'--filter-tau-s must be >= 0, got {filter_tau_s}')
    return LimitSettings(method=method, stroke_m=stroke, step=step_v, filter_tau_s=tau)


def limits_of_poses(poses: FloatArray, params: MotionCueingParams,
                    settings: LimitSettings) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Return (lower (N, 6), upper (N, 6), feasible (N,)) of poses (N, 6) by the method."""
    geometry = params.platform
    poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 6)
    if poses.shape[0] == 0:
        return np.zeros((0, 6)), np.zeros((0, 6)), np.zeros(0, dtype=bool)
    if settings.method == 'exact':
        from workspace_limits.exact import dynamic_limits

        res = dynamic_limits(poses, geometry, settings.stroke_m)
    else:
        from workspace_limits.seed_method import seed_limits

        res = seed_limits(poses, geometry, settings.stroke_m,
                          targets_lower=params.limits.table_3_1_lower,
                          targets_upper=params.limits.table_3_1_upper,
                          step=settings.step,
                          max_iterations=int(params.limits.seed_max_iterations),
                          min_gradient=params.limits.seed_min_gradient)
    lower = np.asarray(res.lower, dtype=np.float64).reshape(-1, 6)
    upper = np.asarray(res.upper, dtype=np.float64).reshape(-1, 6)
    feasible = np.asarray(res.feasible, dtype=bool).reshape(-1)
    return lower, upper, feasible


def neutral_limits(params: MotionCueingParams, settings: LimitSettings) -> TrajectoryLimits:
    """Return the limits of the neutral pose (no samples); raise if it is outside the stroke."""
    n_lo, n_up, n_ok = limits_of_poses(np.zeros((1, 6)), params, settings)
    if not n_ok[0]:
        raise ReportInputError('the neutral pose is outside the stroke '
                               f'{settings.stroke_m} m: check --stroke-m and the geometry')
    return TrajectoryLimits(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros(0, dtype=bool),
                            n_lo[0], n_up[0], settings)


def chunk_limits(poses: FloatArray, params: MotionCueingParams, settings: LimitSettings,
                 neutral: TrajectoryLimits) -> TrajectoryLimits:
    """Return the limits of poses (N, 6) (a chunk's: each sample's limits are its own)."""
    lower, upper, feasible = limits_of_poses(poses, params, settings)
    return TrajectoryLimits(lower, upper, feasible, neutral.neutral_lower,
                            neutral.neutral_upper, settings)


def compute_limits(recording: Recording, params: MotionCueingParams,
                   settings: LimitSettings) -> TrajectoryLimits:
    """Return the limits of every sample of ``recording`` and of the neutral pose."""
    return chunk_limits(recording.pose, params, settings, neutral_limits(params, settings))


def low_pass(time_s: FloatArray, values: FloatArray, tau_s: float) -> FloatArray:
    """First-order low-pass of limit signals for display (seed 3.4.2), NaN-tolerant.

    :func:`workspace_limits.filtering.low_pass`: a NaN sample (pose outside the
    stroke) stays NaN and the filter restarts after it. ``tau_s = 0``: a copy.
    """
    from workspace_limits.filtering import low_pass as engine_low_pass

    return np.asarray(engine_low_pass(time_s, values, tau_s), dtype=np.float64)
