# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Finding ``range_restricted``: another DOF's excursion took most of a DOF's range.

The seed's case 1A (3.4.2, Fig. 3.17): the surge excursion takes most of the roll
and yaw range, so a roll or yaw cue then would be cut short. One finding per DOF,
at its smallest available range, naming the DOF furthest out (relative to its own
neutral half-range) as the cause; ``t_s`` .. ``t_end_s`` is the stretch below the
threshold around that minimum. :class:`RangeRestricted` takes the recording chunk
by chunk; :func:`find_range_restricted` runs it over one context.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.criteria.context import EvaluationContext
from workspace_limits.criteria.util import fmt, RunAround, RunTracker


class RangeRestricted:
    """The ``range_restricted`` criterion over a recording fed as consecutive contexts."""

    def __init__(self) -> None:
        """Start before the first sample."""
        self.n = 0
        self.n_feasible = 0
        self.runs = [RunTracker() for _ in DOF_NAMES]
        self.around = [RunAround() for _ in DOF_NAMES]
        self.best = np.full(6, np.inf)  # smallest available range, relative
        self.best_t = np.full(6, np.nan)
        self.best_available = np.full(6, np.nan)
        self.best_excursion = np.full((6, 6), np.nan)  # |pose| / neutral half-range there
        self.best_pose = np.full((6, 6), np.nan)
        self.ctx: EvaluationContext | None = None  # the first context: its constants

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next samples."""
        m = ctx.n
        if m == 0:
            return
        if self.ctx is None:
            self.ctx = ctx
        offset = self.n
        self.n_feasible += ctx.n_feasible
        floor = 1.0 - ctx.thresholds.range_restricted_fraction
        pose = ctx.pose
        half = np.where(pose >= 0.0, ctx.neutral_upper, -ctx.neutral_lower)
        rel = np.where(ctx.feasible[:, None], ctx.available_relative, np.inf)
        for k in range(6):
            chunk_runs = self.runs[k].feed(rel[:, k] < floor, ctx.time_s)
            i = int(np.argmin(rel[:, k]))
            if rel[i, k] < self.best[k]:
                self.best[k] = rel[i, k]
                self.best_t[k] = ctx.time_s[i]
                self.best_available[k] = ctx.available[i, k]
                self.best_excursion[k] = np.abs(pose[i]) / half[i]
                self.best_pose[k] = pose[i]
                self.around[k].choose(offset + i, float(ctx.time_s[i]), chunk_runs)
            else:
                self.around[k].update(chunk_runs)
        self.n += m

    def findings(self) -> list[dict[str, Any]]:
        """Return the range-restricted findings, one per DOF at most."""
        if not self.n_feasible or self.ctx is None:
            return []
        ctx = self.ctx
        th = ctx.thresholds
        floor = 1.0 - th.range_restricted_fraction
        found: list[dict[str, Any]] = []
        for k, name in enumerate(DOF_NAMES):
            if not self.best[k] < floor:
                continue
            others = self.best_excursion[k].copy()
            others[k] = -np.inf
            cause = int(np.argmax(others))
            if others[cause] < th.range_cause_min:
                continue
            _, _, t_start, t_end = self.around[k].close(self.n)
            rel, avail, t_i = float(self.best[k]), float(self.best_available[k]), \
                float(self.best_t[k])
            value = float(self.best_pose[k, cause])
            found.append({
                'kind': 'range_restricted', 'dof': name, 't_s': t_start,
                't_end_s': t_end, 'min_t_s': t_i, 'cause_dof': DOF_NAMES[cause],
                'available_range': avail, 'available_range_relative': rel,
                'cause_value': value,
                'cause_excursion_relative': float(others[cause]),
                'message': (f'{name} range down to {rel:.0%} of its neutral range '
                            f'({fmt(avail, k)} of {fmt(ctx.neutral_range[k], k)}) at '
                            f't = {t_i:.2f} s, while {DOF_NAMES[cause]} was at '
                            f'{fmt(value, cause)} ({others[cause]:.0%} of its neutral '
                            'half-range): a cue in that DOF now would be cut short'),
            })
        return found


def find_range_restricted(ctx: EvaluationContext) -> list[dict[str, Any]]:
    """Return the range-restricted findings of one context, one per DOF at most."""
    acc = RangeRestricted()
    acc.add(ctx)
    return acc.findings()
