# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Evaluation figures and findings of a trajectory against its limits (seed 3.4.2, 4.1).

The seed evaluates motion cueing by looking at the platform trajectory beside its
dynamic workspace limits: case 1A shows that a large surge excursion takes most of
the range of the other DOF (``range_restricted``), case 1B that the pitch tilt fell
short of its coordinated-tilt target although the limits show workspace was left
(``tilt_target_not_reached``: a stroke or calibration fault, not the cueing). This
module is the driver: it builds the shared
:class:`~workspace_limits.criteria.context.EvaluationContext`, computes the per-DOF
figures of merit and runs every registered criterion of
:mod:`workspace_limits.criteria` (one function per finding kind) into the summary
(``summary.json``). Every threshold is a parameter (:class:`Thresholds`, CLI
options). Array code only.
"""

from __future__ import annotations

from dataclasses import asdict
import math
from typing import Any, TYPE_CHECKING

import numpy as np

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.compute import TrajectoryLimits
from workspace_limits.criteria import (context_from_recording, CriteriaRun, CRITERIA, Criterion,
                                       EvaluationContext, FINDING_KINDS, run_criteria, Thresholds)
from workspace_limits.criteria.outside_stroke import MAX_STROKE_FINDINGS
from workspace_limits.criteria.tilt import tilt_segments, TiltSegments
from workspace_limits.criteria.tracking import tracking_stats, TrackingStats
from workspace_limits.criteria.util import DOF_UNITS
from workspace_limits.io.load import Recording

if TYPE_CHECKING:  # pragma: no cover - typing only
    from motion_cueing.model.params import MotionCueingParams
    from workspace_limits.io.chunks import RecordingInfo

__all__ = ['CRITERIA', 'DOF_UNITS', 'FINDING_KINDS', 'MAX_STROKE_FINDINGS', 'Thresholds',
           'DofFigures', 'dof_figures', 'evaluate', 'evaluate_context', 'SummaryRun']

#: Samples per chunk of the evaluation (:func:`evaluate`): its memory, not the length's.
EVAL_CHUNK = 1 << 15


def _clean(value: Any) -> Any:
    """Return ``value`` with numpy scalars as Python numbers and NaN/inf as None."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(float(value)) else None
    return value


def dof_figures(ctx: EvaluationContext) -> dict[str, dict[str, Any]]:
    """Return the per-DOF figures of merit (``summary.json`` ``dofs``, docs/report.md)."""
    t, pose, ok, n, n_ok = ctx.time_s, ctx.pose, ctx.feasible, ctx.n, ctx.n_feasible
    dofs: dict[str, Any] = {}
    for k, name in enumerate(DOF_NAMES):
        entry: dict[str, Any] = {
            'unit': DOF_UNITS[k],
            'range_used': [float(np.min(pose[:, k])), float(np.max(pose[:, k]))]
            if n else [None, None],
            'neutral_lower': float(ctx.neutral_lower[k]),
            'neutral_upper': float(ctx.neutral_upper[k]),
            'neutral_range': float(ctx.neutral_range[k]),
        }
        entry['excursion'] = (entry['range_used'][1] - entry['range_used'][0]) if n else None
        for side, head in (('lower', ctx.headroom_lower[:, k]),
                           ('upper', ctx.headroom_upper[:, k])):
            if n_ok:
                i = int(np.nanargmin(np.where(ok, head, np.nan)))
                entry[f'min_headroom_{side}'] = float(head[i])
                entry[f'min_headroom_{side}_t_s'] = float(t[i])
                entry[f'min_headroom_{side}_relative'] = float(head[i]
                                                               / ctx.neutral_range[k])
            else:
                entry[f'min_headroom_{side}'] = None
                entry[f'min_headroom_{side}_t_s'] = None
                entry[f'min_headroom_{side}_relative'] = None
        entry['fraction_of_time_near_limit'] = (
            float(np.count_nonzero(ctx.near[:, k])) / n_ok if n_ok else None)
        if n_ok:
            rel = ctx.available_relative[:, k]
            i = int(np.nanargmin(np.where(ok, rel, np.nan)))
            entry['min_available_range'] = float(ctx.available[i, k])
            entry['min_available_range_relative'] = float(rel[i])
            entry['min_available_range_t_s'] = float(t[i])
        else:
            entry['min_available_range'] = None
            entry['min_available_range_relative'] = None
            entry['min_available_range_t_s'] = None
        dofs[name] = entry
    for name, stats in tracking_stats(ctx).items():
        dofs[name]['tracking'] = {k: v for k, v in stats.items()
                                  if k not in ('start_t_s', 'end_t_s')}
    for name, segments in tilt_segments(ctx).items():
        dofs[name]['tilt_targets'] = segments
    return dofs


class DofFigures:
    """:func:`dof_figures` over a recording fed as consecutive contexts (chunks).

    Held: per DOF the extremes so far and where, the near-limit counts; the tracking
    and tilt figures come from ``tracking`` / ``tilt`` (accumulators fed elsewhere,
    e.g. a :class:`~workspace_limits.criteria.CriteriaRun`'s) or are fed here.
    """

    def __init__(self, tracking: TrackingStats | None = None,
                 tilt: TiltSegments | None = None) -> None:
        """Start before the first chunk."""
        self.n = self.n_ok = 0
        self.ctx: EvaluationContext | None = None
        self.pose_min = np.full(6, np.inf)
        self.pose_max = np.full(6, -np.inf)
        self.near = np.zeros(6, dtype=np.int64)
        # [lower headroom, upper headroom, available relative]: value, time, available
        self.best = np.full((3, 6), np.nan)
        self.best_t = np.full((3, 6), np.nan)
        self.best_available = np.full(6, np.nan)
        self._feed = (tracking is None, tilt is None)
        self.tracking = TrackingStats() if tracking is None else tracking
        self.tilt = TiltSegments() if tilt is None else tilt

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next chunk."""
        if self.ctx is None:
            self.ctx = ctx
        if self._feed[0]:
            self.tracking.add(ctx)
        if self._feed[1]:
            self.tilt.add(ctx)
        if ctx.n == 0:
            return
        self.n += ctx.n
        self.pose_min = np.minimum(self.pose_min, np.min(ctx.pose, axis=0))
        self.pose_max = np.maximum(self.pose_max, np.max(ctx.pose, axis=0))
        if not ctx.n_feasible:
            return
        self.n_ok += ctx.n_feasible
        self.near += np.count_nonzero(ctx.near, axis=0)
        ok = ctx.feasible[:, None]
        for j, values in enumerate((ctx.headroom_lower, ctx.headroom_upper,
                                    ctx.available_relative)):
            masked = np.where(ok, values, np.nan)
            for k in range(6):
                if np.all(np.isnan(masked[:, k])):
                    continue
                i = int(np.nanargmin(masked[:, k]))
                # Strictly smaller: in a tie the first sample stays (as np.nanargmin's).
                if np.isnan(self.best[j, k]) or masked[i, k] < self.best[j, k]:
                    self.best[j, k] = values[i, k]
                    self.best_t[j, k] = ctx.time_s[i]
                    if j == 2:
                        self.best_available[k] = ctx.available[i, k]

    def result(self) -> dict[str, dict[str, Any]]:
        """Return what :func:`dof_figures` returns for the whole recording."""
        ctx = self.ctx
        assert ctx is not None, 'no chunk fed'
        n, n_ok = self.n, self.n_ok
        dofs: dict[str, Any] = {}
        for k, name in enumerate(DOF_NAMES):
            entry: dict[str, Any] = {
                'unit': DOF_UNITS[k],
                'range_used': [float(self.pose_min[k]), float(self.pose_max[k])]
                if n else [None, None],
                'neutral_lower': float(ctx.neutral_lower[k]),
                'neutral_upper': float(ctx.neutral_upper[k]),
                'neutral_range': float(ctx.neutral_range[k]),
            }
            entry['excursion'] = (entry['range_used'][1] - entry['range_used'][0]) if n else None
            for j, side in enumerate(('lower', 'upper')):
                ok = n_ok > 0
                entry[f'min_headroom_{side}'] = float(self.best[j, k]) if ok else None
                entry[f'min_headroom_{side}_t_s'] = float(self.best_t[j, k]) if ok else None
                entry[f'min_headroom_{side}_relative'] = (
                    float(self.best[j, k] / ctx.neutral_range[k]) if ok else None)
            entry['fraction_of_time_near_limit'] = (float(self.near[k]) / n_ok if n_ok
                                                    else None)
            entry['min_available_range'] = float(self.best_available[k]) if n_ok else None
            entry['min_available_range_relative'] = float(self.best[2, k]) if n_ok else None
            entry['min_available_range_t_s'] = float(self.best_t[2, k]) if n_ok else None
            dofs[name] = entry
        for name, stats in self.tracking.result().items():
            dofs[name]['tracking'] = {k: v for k, v in stats.items()
                                      if k not in ('start_t_s', 'end_t_s')}
        for name, segments in self.tilt.result().items():
            dofs[name]['tilt_targets'] = segments
        return dofs


def _evaluation(findings: list[Any], not_evaluated: list[dict[str, Any]],
                dofs: dict[str, Any], criteria: tuple[Criterion, ...]) -> dict[str, Any]:
    kinds = list(dict.fromkeys(k for c in criteria for k in c.kinds))
    skipped = {n['criterion'] for n in not_evaluated}
    return {'dofs': dofs, 'findings': findings,
            'finding_counts': {kind: sum(1 for f in findings if f['kind'] == kind)
                               for kind in kinds},
            'criteria_evaluated': [c.name for c in criteria if c.name not in skipped],
            'not_evaluated': not_evaluated}


def evaluate_context(ctx: EvaluationContext, criteria: tuple[Criterion, ...] = CRITERIA
                     ) -> dict[str, Any]:
    """Return the data-dependent part of ``summary.json`` for a context.

    Keys: ``dofs``, ``findings``, ``finding_counts``, ``criteria_evaluated``,
    ``not_evaluated``.
    """
    findings, not_evaluated = run_criteria(ctx, criteria)
    return _evaluation(findings, not_evaluated, dof_figures(ctx), criteria)


def evaluate_chunks(contexts: Any, criteria: tuple[Criterion, ...] = CRITERIA
                    ) -> tuple[dict[str, Any], int]:
    """Return (what :func:`evaluate_context` returns, samples outside the stroke).

    ``contexts``: the consecutive chunks of a recording (at least one, possibly
    empty); held is what the accumulators hold, not the recording.
    """
    run = CriteriaRun(criteria)
    dof = DofFigures(run.accumulators.get('tracking'), run.accumulators.get('tilt'))
    outside = 0
    for ctx in contexts:
        run.add(ctx)
        dof.add(ctx)
        outside += ctx.n - ctx.n_feasible
    findings, not_evaluated = run.result()
    return _evaluation(findings, not_evaluated, dof.result(), criteria), outside


class SummaryRun:
    """``summary.json`` of a recording fed chunk by chunk (:mod:`workspace_limits.io.chunks`).

    Each chunk is evaluated :data:`EVAL_CHUNK` samples at a time into the criteria's
    accumulators (:func:`evaluate_chunks`); :meth:`result` adds what the recording's
    :class:`~workspace_limits.io.chunks.RecordingInfo` says.
    """

    def __init__(self, params: MotionCueingParams | None = None,
                 thresholds: Thresholds | None = None,
                 criteria: tuple[Criterion, ...] = CRITERIA) -> None:
        """Start before the first chunk; ``params`` None: the packaged defaults."""
        if params is None:
            from motion_cueing.model.params import load_params

            params = load_params(None)
        self.params = params
        self.thresholds = thresholds or Thresholds()
        self.criteria = criteria
        self.run = CriteriaRun(criteria)
        self.dof = DofFigures(self.run.accumulators.get('tracking'),
                              self.run.accumulators.get('tilt'))
        self.outside = 0

    def add(self, chunk: Recording, limits: TrajectoryLimits) -> None:
        """Feed the next chunk and its limits (rows of the chunk)."""
        n = chunk.samples_used
        for start in range(0, max(n, 1), EVAL_CHUNK):
            ctx = context_from_recording(chunk, limits, self.thresholds, self.params,
                                         rows=slice(start, start + EVAL_CHUNK))
            self.run.add(ctx)
            self.dof.add(ctx)
            self.outside += ctx.n - ctx.n_feasible

    def result(self, info: RecordingInfo, settings: Any) -> dict[str, Any]:
        """Return the summary (NaN as None) of everything fed; ``settings``: the limits'."""
        findings, not_evaluated = self.run.result()
        result = _evaluation(findings, not_evaluated, self.dof.result(), self.criteria)
        n = info.samples_used
        skipped = dict(info.skipped)
        med = info.median_dt_s
        summary = {
            'input': {'name': info.name, 'kind': info.kind, 'source': info.source,
                      'topics': info.topics, 'signals': list(info.signal_keys)},
            'samples_total': info.total_samples,
            'samples_used': n,
            'samples_skipped': int(sum(skipped.values())),
            'skipped_by_reason': skipped,
            'samples_outside_stroke': int(self.outside),
            'duration_s': float(info.last_time_s - info.first_time_s) if n else 0.0,
            'rate_hz': float(1.0 / med) if n >= 2 and med > 0 else None,
            'start_stamp_ns': info.t0_ns,
            'timeline': info.timeline,
            'settings': {**asdict(settings), 'thresholds': asdict(self.thresholds)},
            **result,
        }
        return _clean(summary)


def evaluate(recording: Recording, limits: TrajectoryLimits,
             thresholds: Thresholds | None = None,
             params: MotionCueingParams | None = None) -> dict[str, Any]:
    """Return the summary (``summary.json`` content) with its ``findings``.

    ``params``: the report's parameters file (tilt time constants, geometry); None:
    the packaged defaults. Keys are documented in docs/report.md. NaN values become
    ``None`` (JSON null). The recording as one chunk of :class:`SummaryRun`.
    """
    from workspace_limits.io.chunks import info_of

    run = SummaryRun(params, thresholds)
    run.add(recording, limits)
    return run.result(info_of(recording), limits.settings)
