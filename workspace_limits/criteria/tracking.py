# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Finding ``tracking_error``: the achieved pose does not follow the commanded pose.

Per DOF whose command or achieved pose leaves +-``tracking_min_excursion``: the
achieved peak against the commanded peak (attenuation), the delay that best aligns
them (lag) and their RMS difference relative to the commanded peak. A platform
that does not follow its command points at the actuators, their stroke limiting or
calibration, not at the cueing (seed case 1B). ``t_s`` .. ``t_end_s`` is the span
the command covers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.criteria.context import EvaluationContext
from workspace_limits.criteria.util import fmt, SampleLag

#: Fewest samples a tracking comparison needs (a lag needs a few).
MIN_SAMPLES = 4


class TrackingStats:
    """Per DOF the tracking figures of a recording fed as consecutive contexts.

    Held per DOF: the peaks, the sums of the RMS difference and the lag search's
    running sums (:class:`~workspace_limits.criteria.util.SampleLag`), nothing that
    grows with the length. :meth:`result` is what :func:`tracking_stats` returns for
    the whole recording.
    """

    def __init__(self) -> None:
        """Start before the first sample."""
        self.n = 0
        self.has_command = False
        self.ctx: EvaluationContext | None = None
        self.valid = np.zeros(6, dtype=np.int64)
        self.peak_cmd = np.full(6, -np.inf)  # largest |command|
        self.peak_cmd_value = np.full(6, np.nan)
        self.peak_cmd_t = np.full(6, np.nan)
        self.moved = np.full(6, -np.inf)  # largest |achieved| where commanded
        self.ach_max = np.full(6, -np.inf)
        self.ach_min = np.full(6, np.inf)
        self.sq = np.zeros(6)
        self.span = np.full((6, 2), np.nan)
        self.lags: list[SampleLag] = []

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next samples."""
        self.n += ctx.n
        if ctx.command is None:
            return
        if self.ctx is None:
            self.ctx = ctx
            self.lags = [SampleLag() for _ in DOF_NAMES]
        self.has_command = True
        if ctx.n == 0:
            return
        t = ctx.time_s
        for k in range(6):
            c, a = ctx.command[:, k], ctx.pose[:, k]
            valid = np.isfinite(c)
            if not np.any(valid):
                continue
            self.valid[k] += int(np.count_nonzero(valid))
            abs_c = np.where(valid, np.abs(c), -np.inf)
            j = int(np.argmax(abs_c))
            if abs_c[j] > self.peak_cmd[k]:
                self.peak_cmd[k], self.peak_cmd_value[k] = abs_c[j], c[j]
                self.peak_cmd_t[k] = t[j]
            av = a[valid]
            self.moved[k] = max(self.moved[k], float(np.nanmax(np.abs(av))))
            self.ach_max[k] = max(self.ach_max[k], float(np.nanmax(av)))
            self.ach_min[k] = min(self.ach_min[k], float(np.nanmin(av)))
            d = av - c[valid]
            self.sq[k] += float(np.nansum(d * d))
            span = t[valid]
            if np.isnan(self.span[k, 0]):
                self.span[k, 0] = span[0]
            self.span[k, 1] = span[-1]
            self.lags[k].add(t, c, a)

    def result(self) -> dict[str, dict[str, Any]]:
        """Return per DOF ``command_peak``, ``achieved_peak``, ... (:func:`tracking_stats`)."""
        out: dict[str, dict[str, Any]] = {}
        if not self.has_command or self.n < MIN_SAMPLES or self.ctx is None:
            return out
        for k, name in enumerate(DOF_NAMES):
            if not self.valid[k]:
                continue
            peak_cmd = float(self.peak_cmd_value[k])
            moved = float(self.moved[k])
            if max(abs(peak_cmd), moved) < self.ctx.thresholds.tracking_min_excursion:
                continue
            peak_ach = float(self.ach_max[k] if math.copysign(1.0, peak_cmd) > 0.0
                             else self.ach_min[k])
            out[name] = {
                'command_peak': peak_cmd, 'achieved_peak': peak_ach,
                'peak_ratio': peak_ach / peak_cmd if peak_cmd != 0.0 else math.inf,
                'lag_s': self.lags[k].lag_s(),
                'rms_error': float(np.sqrt(self.sq[k] / self.valid[k])),
                'command_peak_t_s': float(self.peak_cmd_t[k]),
                'start_t_s': float(self.span[k, 0]), 'end_t_s': float(self.span[k, 1]),
            }
        return out

    def findings(self) -> list[dict[str, Any]]:
        """Return the tracking findings of the recording fed so far (as find_tracking_error)."""
        stats = self.result()
        return [] if self.ctx is None else tracking_findings(stats, self.ctx.thresholds)


def tracking_stats(ctx: EvaluationContext) -> dict[str, dict[str, Any]]:
    """Return per DOF ``command_peak``, ``achieved_peak``, ``peak_ratio``, ``lag_s``, ...

    Only DOF that moved (``tracking_min_excursion``); empty without a command.
    """
    def compute() -> dict[str, dict[str, Any]]:
        acc = TrackingStats()
        acc.add(ctx)
        return acc.result()

    result: dict[str, dict[str, Any]] = ctx.memo('tracking', compute)
    return result


def find_tracking_error(ctx: EvaluationContext) -> list[dict[str, Any]]:
    """Return a tracking finding for every DOF that misses a tracking threshold."""
    return tracking_findings(tracking_stats(ctx), ctx.thresholds)


def tracking_findings(stats: dict[str, dict[str, Any]], th: Any) -> list[dict[str, Any]]:
    """Return the tracking findings of the figures of :func:`tracking_stats`."""
    found: list[dict[str, Any]] = []
    for name, st in stats.items():
        k = DOF_NAMES.index(name)
        ratio, lag, rms = st['peak_ratio'], st['lag_s'], st['rms_error']
        problems = []
        if ratio < 1.0 - th.tracking_attenuation:
            problems.append(f'achieved peak {fmt(st["achieved_peak"], k)} is {ratio:.0%} of '
                            f'the commanded {fmt(st["command_peak"], k)}')
        if lag > th.tracking_lag_s:
            problems.append(f'achieved lags the command by {lag:.2f} s')
        scale = max(abs(st['command_peak']), th.tracking_min_excursion)
        if rms > th.tracking_rms_fraction * scale:
            problems.append(f'RMS difference {fmt(rms, k)} is {rms / scale:.0%} of the '
                            'commanded peak')
        if problems:
            found.append({
                'kind': 'tracking_error', 'dof': name, 't_s': st['start_t_s'],
                't_end_s': st['end_t_s'], 'command_peak_t_s': st['command_peak_t_s'],
                'peak_ratio': ratio, 'lag_s': lag, 'rms_error': rms,
                'message': f'{name} does not follow its command: ' + '; '.join(problems),
            })
    return found
