# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Tilt findings: a sustained coordinated-tilt target that the platform did not reach.

Tilt coordination (seed 2.2.2.3, eq. 2-28, 2-42) tilts the platform towards the
target atan(f_c / g) at a rate set by gamma: a first-order lag of time constant
1 / (gamma g). A held target the platform stays short of has one of three causes,
each its own finding:

- ``near_limit`` with ``reason: tilt_target_beyond_limit``: the target lay beyond
  the workspace limit (the workspace kept it short; no fault);
- ``tilt_command_short``: the commanded tilt itself fell short of the target (the
  cueing: gains, scaling and limiting, the tilt rate gamma), whatever the platform did;
- ``tilt_target_not_reached``: the command reached the target and the workspace had
  room, but the platform did not follow (tracking, stroke limiting, calibration: the
  seed's case 1B, Fig. 3.18). Without a recorded command the two causes cannot be
  told apart and this kind is reported, saying so.

The target a tilt is checked against is *sustained*: the largest level the target
held for at least ``tilt_sustain_fraction`` of the tilt time constant (a spike of
0.1 s, e.g. yaw acceleration on the lever arm at an engine cut, is no target the
tilt channel can follow). Segments are runs with |target| >= ``tilt_min_rad``
lasting ``tilt_min_duration_s``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.criteria.context import EvaluationContext
from workspace_limits.criteria.util import fmt, runs, sliding_min

TILT_DOFS = ((0, 3), (1, 4))  # (tilt_target column, DOF index): roll, pitch


def sustained_level(time_s: Any, values: Any, hold_s: float) -> tuple[float, int, int]:
    """Return (level, start, stop): the largest level held for ``hold_s`` and where.

    ``values`` (M,) at ``time_s`` (M,); the hold is counted in samples at the median
    spacing. ``level`` is -inf when the values span less than ``hold_s``.
    """
    v = np.asarray(values, dtype=np.float64)
    t = np.asarray(time_s, dtype=np.float64)
    if v.size == 0:
        return -math.inf, 0, 0
    dt = float(np.median(np.diff(t))) if t.size >= 2 else math.inf
    width = 1 if hold_s <= 0.0 or not dt > 0.0 else int(math.ceil(hold_s / dt - 1e-9)) + 1
    mins = sliding_min(v, width)
    if mins.size == 0:
        return -math.inf, 0, 0
    a = int(np.argmax(mins))
    return float(mins[a]), a, a + width


def segment_figures(t: Any, target: Any, pose_k: Any, upper_k: Any, lower_k: Any,
                    feasible: Any, command_k: Any, clamped: Any, th: Any, tau: float
                    ) -> dict[str, Any] | None:
    """Return the figures of one held segment (its samples only), or None if not checked.

    ``t``, ``target``, ``pose_k``, ``upper_k``, ``lower_k``, ``feasible`` (M,): the
    segment's samples of the DOF; ``command_k`` (M,) or None, ``clamped`` (M,) or None;
    ``th`` the :class:`Thresholds`; ``tau`` the tilt time constant, s. None when the
    segment is shorter than ``tilt_min_duration_s`` or holds no sustained target.
    """
    if t[-1] - t[0] < th.tilt_min_duration_s:
        return None
    m = int(np.argmax(np.abs(target)))
    sign = math.copysign(1.0, float(target[m]))
    level, a, b = sustained_level(t, target * sign, th.tilt_sustain_fraction * tau)
    if not level >= th.tilt_min_rad:
        return None  # no sustained target in this segment
    # Room: the limit wherever the target asked for at least that level.
    asked = np.flatnonzero(target * sign >= level)
    room_dir = (upper_k[asked] if sign > 0 else -lower_k[asked])
    room_dir = np.where(feasible[asked], room_dir, -np.inf)
    m_room = int(np.argmin(room_dir))
    i = int(asked[m_room])  # the tightest limit there
    limit = float(upper_k[i] if sign > 0 else lower_k[i])
    room = bool(feasible[i] and room_dir[m_room] >= level)
    j = int(np.argmax(pose_k * sign))
    entry: dict[str, Any] = {
        't_s': float(t[0]), 't_end_s': float(t[-1]),
        'duration_s': float(t[-1] - t[0]),
        'target_peak': float(target[m]), 'sustained_target': sign * level,
        'sustained_t_s': float(t[a]),
        'sustained_end_s': float(t[b - 1]),
        'achieved_peak': float(pose_k[j]), 'achieved_t_s': float(t[j]),
        'reached_fraction': float(pose_k[j] * sign / level),
        'command_peak': None, 'command_reached_fraction': None,
        'workspace_left': room, 'limit': limit, 'limit_t_s': float(t[i]),
        'clamped_samples': None, 'time_constant_s': tau,
    }
    if command_k is not None:
        cs = command_k * sign
        if np.any(np.isfinite(cs)):
            jc = int(np.nanargmax(cs))
            entry['command_peak'] = float(sign * cs[jc])
            entry['command_reached_fraction'] = float(cs[jc] / level)
    if clamped is not None:
        entry['clamped_samples'] = int(np.count_nonzero(clamped))
    return entry


#: Columns a held segment keeps of each sample while it lasts.
_SEGMENT_COLUMNS = ('t', 'target', 'pose', 'upper', 'lower', 'feasible', 'command', 'clamped')


class TiltSegments:
    """The checked tilt segments of a recording fed as consecutive contexts.

    A segment is held while it lasts (its samples of the one DOF: what its figures
    need), so memory follows the longest held tilt target, not the recording.
    :meth:`result` is what :func:`tilt_segments` returns for the whole recording.
    """

    def __init__(self) -> None:
        """Start before the first sample."""
        self.n = 0
        self.has_target = False
        self.ctx: EvaluationContext | None = None
        self.open: list[list[dict[str, Any]]] = [[], []]  # per tilt DOF: parts of a run
        self.checked: list[list[dict[str, Any]]] = [[], []]

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next samples."""
        self.n += ctx.n
        if ctx.tilt_target is None or ctx.n == 0:
            return
        if self.ctx is None:
            self.ctx = ctx
        self.has_target = True
        for d, (col, k) in enumerate(TILT_DOFS):
            target = ctx.tilt_target[:, col]
            held = np.isfinite(target) & (np.abs(target) >= ctx.thresholds.tilt_min_rad)
            local = runs(held)
            if self.open[d] and not (local and local[0][0] == 0):
                self._close(d)  # the run ended with the previous context
            for start, stop in local:
                seg = slice(start, stop)
                self.open[d].append({
                    't': ctx.time_s[seg], 'target': target[seg], 'pose': ctx.pose[seg, k],
                    'upper': ctx.upper[seg, k], 'lower': ctx.lower[seg, k],
                    'feasible': ctx.feasible[seg],
                    'command': None if ctx.command is None else ctx.command[seg, k],
                    'clamped': None if ctx.clamped is None else ctx.clamped[seg]})
                if stop < ctx.n:
                    self._close(d)

    def _close(self, d: int) -> None:
        parts, self.open[d] = self.open[d], []
        if not parts or self.ctx is None:
            return
        cols = {c: (None if parts[0][c] is None else np.concatenate([p[c] for p in parts]))
                for c in _SEGMENT_COLUMNS}
        col, _ = TILT_DOFS[d]
        entry = segment_figures(cols['t'], cols['target'], cols['pose'], cols['upper'],
                                cols['lower'], cols['feasible'], cols['command'],
                                cols['clamped'], self.ctx.thresholds,
                                float(self.ctx.tilt_time_constant_s[col]))
        if entry is not None:
            self.checked[d].append(entry)

    def result(self) -> dict[str, list[dict[str, Any]]]:
        """Return per tilt DOF (roll, pitch) the checked segments (:func:`tilt_segments`)."""
        if not self.has_target or self.n < 2:
            return {}
        for d in range(len(TILT_DOFS)):
            self._close(d)
        return {DOF_NAMES[k]: list(self.checked[d]) for d, (_, k) in enumerate(TILT_DOFS)}

    def findings(self) -> list[dict[str, Any]]:
        """Return the tilt findings of the recording fed so far (:func:`find_tilt`)."""
        segments = self.result()
        return [] if self.ctx is None else tilt_findings(segments, self.ctx.thresholds)


def tilt_segments(ctx: EvaluationContext) -> dict[str, list[dict[str, Any]]]:
    """Return per tilt DOF (roll, pitch) the checked segments with their figures.

    Each: ``t_s``, ``t_end_s``, ``duration_s``, ``target_peak`` (largest target),
    ``sustained_target`` (the level held ``tilt_sustain_fraction`` time constants),
    ``sustained_t_s`` .. ``sustained_end_s`` (where), ``achieved_peak``,
    ``achieved_t_s``, ``reached_fraction`` (achieved / sustained target),
    ``command_peak``, ``command_reached_fraction`` (None without a command),
    ``workspace_left`` (the sustained target lay within the limits wherever the
    target was at or above it), ``limit``, ``limit_t_s`` (the tightest limit
    there), ``clamped_samples`` (None without clamp info),
    ``time_constant_s``. Empty without a tilt target.
    """
    def compute() -> dict[str, list[dict[str, Any]]]:
        acc = TiltSegments()
        acc.add(ctx)
        return acc.result()

    result: dict[str, list[dict[str, Any]]] = ctx.memo('tilt', compute)
    return result


def _platform_advice(seg: dict[str, Any]) -> str:
    clamped = seg['clamped_samples']
    if clamped:
        return (f'actuator commands were clamped in {clamped} sample(s) of the hold: check '
                'the actuator stroke limiting and calibration (seed case 1B)')
    if clamped == 0:
        return ('no actuator command was clamped: check the actuator tracking and '
                'calibration')
    return 'check the actuator tracking, stroke limiting and calibration (seed case 1B)'


def find_tilt(ctx: EvaluationContext) -> list[dict[str, Any]]:
    """Return the tilt findings of every sustained target the platform fell short of."""
    return tilt_findings(tilt_segments(ctx), ctx.thresholds)


def tilt_findings(segments_by_dof: dict[str, list[dict[str, Any]]], th: Any
                  ) -> list[dict[str, Any]]:
    """Return the tilt findings of the checked segments (:func:`tilt_segments`)."""
    found: list[dict[str, Any]] = []
    for name, segments in segments_by_dof.items():
        k = DOF_NAMES.index(name)
        for seg in segments:
            best = seg['reached_fraction']
            if best >= th.tilt_reached_fraction:
                continue
            target = seg['sustained_target']
            base = {'dof': name, 't_s': seg['t_s'], 't_end_s': seg['t_end_s'],
                    'target': target, 'target_t_s': seg['sustained_t_s'],
                    'target_peak': seg['target_peak'], 'achieved': seg['achieved_peak'],
                    'achieved_t_s': seg['achieved_t_s'], 'limit': seg['limit'],
                    'reached_fraction': best,
                    'command_reached_fraction': seg['command_reached_fraction'],
                    'clamped_samples': seg['clamped_samples'],
                    'segment_start_s': seg['t_s'], 'segment_duration_s': seg['duration_s']}
            held = (f'{fmt(target, k)}, held from t = {seg["sustained_t_s"]:.2f} s')
            cmd = seg['command_reached_fraction']
            if not seg['workspace_left']:
                found.append({
                    'kind': 'near_limit', 'reason': 'tilt_target_beyond_limit', **base,
                    'message': (f'{name} tilt target {held} lies beyond the workspace '
                                f'limit {fmt(seg["limit"], k)} (t = {seg["limit_t_s"]:.2f} '
                                's): the workspace, not a fault, kept the tilt short'),
                })
            elif cmd is not None and cmd < th.tilt_reached_fraction:
                follow = best / cmd if cmd > 0.0 else math.nan
                found.append({
                    'kind': 'tilt_command_short', **base, 'cause': 'command',
                    'message': (f'{name} tilt command reached only {cmd:.0%} of its '
                                f'sustained tilt target {held} '
                                f'({seg["duration_s"]:.1f} s, '
                                f'{seg["duration_s"] / seg["time_constant_s"]:.1f} tilt '
                                f'time constants), and the platform followed the command '
                                f'({follow:.0%} of it): the cueing fell short, not the '
                                'platform; look at the cueing gains (tilt rate gamma), '
                                'the scaling and limiting, not the actuators'),
                })
            else:
                if cmd is None:
                    why = ('the commanded pose was not recorded, so a short command '
                           'cannot be told from a platform that did not follow; ')
                    cause = 'unknown'
                else:
                    why = (f'its command reached {cmd:.0%}, so the platform did not follow '
                           'its command; ')
                    cause = 'platform'
                found.append({
                    'kind': 'tilt_target_not_reached', **base, 'cause': cause,
                    'message': (f'{name} reached only {best:.0%} of its sustained tilt '
                                f'target {held} (best {fmt(seg["achieved_peak"], k)}) '
                                f'although the workspace limit there was '
                                f'{fmt(seg["limit"], k)}: ' + why + _platform_advice(seg)),
                })
    return found
