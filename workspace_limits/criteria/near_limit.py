# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Finding ``near_limit``: a DOF came close to one of its dynamic limits (seed 3.4.2).

One finding per DOF, at its closest approach, when the headroom fell below
``near_limit_fraction`` of the DOF's neutral range. ``t_s`` .. ``t_end_s`` is the
stretch of samples near a limit around that approach. :class:`NearLimit` takes the
recording chunk by chunk (what it holds does not grow with the length);
:func:`find_near_limit` runs it over one context.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.criteria.context import EvaluationContext
from workspace_limits.criteria.util import fmt, RunAround, RunTracker

SIDES = ('lower', 'upper')


class NearLimit:
    """The ``near_limit`` criterion over a recording fed as consecutive contexts."""

    def __init__(self) -> None:
        """Start before the first sample."""
        self.n = 0
        self.n_feasible = 0
        self.first_t = self.last_t = math.nan
        self.near_count = np.zeros(6, dtype=np.int64)
        self.runs = [RunTracker() for _ in DOF_NAMES]
        # Per DOF and side: the smallest headroom, its sample, time, limit, pose value.
        self.best = np.full((6, 2), np.inf)
        self.best_t = np.full((6, 2), np.nan)
        self.best_limit = np.full((6, 2), np.nan)
        self.best_value = np.full((6, 2), np.nan)
        self.around = [[RunAround(), RunAround()] for _ in DOF_NAMES]
        self.ctx: EvaluationContext | None = None  # the first context: its constants

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next samples."""
        m = ctx.n
        if m == 0:
            return
        if self.ctx is None:
            self.ctx = ctx
            self.first_t = float(ctx.time_s[0])
        offset = self.n
        self.last_t = float(ctx.time_s[-1])
        self.n_feasible += ctx.n_feasible
        self.near_count += np.count_nonzero(ctx.near, axis=0)
        for k in range(6):
            chunk_runs = self.runs[k].feed(ctx.near[:, k], ctx.time_s)
            for j, (head, limit) in enumerate(((ctx.headroom_lower, ctx.lower),
                                               (ctx.headroom_upper, ctx.upper))):
                around = self.around[k][j]
                h = np.where(ctx.feasible, head[:, k], np.inf)
                i = int(np.argmin(h))
                if h[i] < self.best[k, j]:
                    self.best[k, j] = h[i]
                    self.best_t[k, j] = ctx.time_s[i]
                    self.best_limit[k, j] = limit[i, k]
                    self.best_value[k, j] = ctx.pose[i, k]
                    around.choose(offset + i, float(ctx.time_s[i]), chunk_runs)
                else:
                    around.update(chunk_runs)
        self.n += m

    def findings(self) -> list[dict[str, Any]]:
        """Return the near-limit findings, one per DOF at most."""
        if not self.n_feasible or self.ctx is None:
            return []
        th = self.ctx.thresholds
        found: list[dict[str, Any]] = []
        for k, name in enumerate(DOF_NAMES):
            j = 0 if self.best[k, 0] <= self.best[k, 1] else 1
            head = float(self.best[k, j])
            scale = th.near_limit_fraction * self.ctx.neutral_range[k]
            if not head < scale:
                continue
            _, _, t_start, t_end = self.around[k][j].close(self.n)
            share = float(self.near_count[k]) / self.n_feasible
            t_i = float(self.best_t[k, j])
            limit = float(self.best_limit[k, j])
            found.append({
                'kind': 'near_limit', 'dof': name, 't_s': t_start,
                't_end_s': t_end, 'closest_t_s': t_i,
                'side': SIDES[j], 'headroom': head, 'limit': limit,
                'value': float(self.best_value[k, j]),
                'time_near_limit_s': float(share * (self.last_t - self.first_t)),
                'message': (f'{name} came within {fmt(head, k)} of its {SIDES[j]} limit '
                            f'{fmt(limit, k)} at t = {t_i:.2f} s '
                            f'(threshold {th.near_limit_fraction:.0%} of its neutral range); '
                            f'{share:.1%} of the time near a limit'),
            })
        return found


def find_near_limit(ctx: EvaluationContext) -> list[dict[str, Any]]:
    """Return the near-limit findings of one context, one per DOF at most."""
    acc = NearLimit()
    acc.add(ctx)
    return acc.findings()
