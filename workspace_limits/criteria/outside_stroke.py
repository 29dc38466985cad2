# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Finding ``outside_stroke``: samples whose pose itself is outside the stroke (seed 3.3.2).

Such a pose has no dynamic limits (every actuator must be within the stroke for
the limits to exist); the report keeps it with NaN limits and says where.
:class:`OutsideStroke` takes the recording chunk by chunk (the first 20 runs and a
count of the rest); :func:`find_outside_stroke` runs it over one context.
"""

from __future__ import annotations

import math
from typing import Any

from workspace_limits.criteria.context import EvaluationContext
from workspace_limits.criteria.util import RunTracker

#: At most this many runs are reported one by one; the rest in one summary finding.
MAX_STROKE_FINDINGS = 20


class OutsideStroke:
    """The ``outside_stroke`` criterion over a recording fed as consecutive contexts."""

    def __init__(self) -> None:
        """Start before the first sample."""
        self.tracker = RunTracker()
        self.listed: list[tuple[int, int, float, float]] = []
        self.rest_runs = 0
        self.rest_samples = 0
        self.rest_t_s = self.rest_t_end_s = math.nan
        self.stroke_m = math.nan

    def _closed(self, start: int, stop: int, t0: float, t1: float) -> None:
        if len(self.listed) < MAX_STROKE_FINDINGS:
            self.listed.append((start, stop, t0, t1))
            return
        if self.rest_runs == 0:
            self.rest_t_s = t0
        self.rest_runs += 1
        self.rest_samples += stop - start
        self.rest_t_end_s = t1

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next samples."""
        self.stroke_m = ctx.stroke_m
        for start, stop, t0, t1 in self.tracker.feed(~ctx.feasible, ctx.time_s):
            if stop is not None:
                self._closed(start, stop, t0, t1)

    def findings(self) -> list[dict[str, Any]]:
        """Return one finding per run of infeasible samples (at most 20, plus a summary)."""
        last = self.tracker.finish()
        if last is not None:
            self._closed(*last)
        found: list[dict[str, Any]] = []
        for start, stop, t0, t1 in self.listed:
            found.append({
                'kind': 'outside_stroke', 'dof': None, 't_s': t0, 't_end_s': t1,
                'duration_s': t1 - t0, 'samples': stop - start,
                'message': (f'pose outside the {self.stroke_m} m stroke for {stop - start} '
                            f'sample(s) from t = {t0:.2f} s: no limits there'),
            })
        if self.rest_runs:
            found.append({
                'kind': 'outside_stroke', 'dof': None, 't_s': self.rest_t_s,
                't_end_s': self.rest_t_end_s, 'samples': self.rest_samples,
                'message': f'{self.rest_runs} more runs outside the stroke',
            })
        return found


def find_outside_stroke(ctx: EvaluationContext) -> list[dict[str, Any]]:
    """Return one finding per run of infeasible samples (at most 20, plus a summary)."""
    acc = OutsideStroke()
    acc.add(ctx)
    return acc.findings()
