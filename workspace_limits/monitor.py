# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Live findings: the report's criteria over a sliding window, as start and end events.

The seed closes (4.2) with the limits method as a way "to detect possible
real-time hardware or software anomalies". :class:`FindingMonitor` is that, without
ROS: samples are appended as they arrive (platform pose, commanded pose, tilt
target, actuator commands, any other signal a criterion needs) into ring buffers;
the dynamic limits of new poses are computed in one batch per update with the
report's own function (:func:`workspace_limits.compute.limits_of_poses`, exact
closed form), so monitor and report see the same numbers; every ``step_s`` of
scenario time the registered criteria (:data:`workspace_limits.criteria.CRITERIA`,
the report's code) run on the last ``window_s`` of samples, and their findings are
turned into events: a finding is *started* once, when a window first reports it,
and *ended* once, when the criterion no longer reports it or its stretch ended
more than one step before the window's end. The same episode seen by successive
windows (its span overlaps the episode's) is one finding.

Time is the report's: seconds after the first accepted pose stamp. A window ends
at a step boundary ``k * step_s`` once every subscribed signal has reached it (or
lags it by more than ``signal_wait_s``), so the evaluation does not depend on when
messages arrive: a bag replayed message by message gives the same events as the
live run. docs/nodes.md ("motion_monitor_node") documents the events.

Perception: when ``aircraft/imu`` is among the signals, the monitor also computes both
pilots' perceived motion row by row with the report's numbers
(:class:`motion_cueing.perception.incremental.IncrementalPerception`, fed from the
pose and ``imu``, ``pilot_specific_force``, ``angular_acceleration``, ``tilt_rate``)
into an internal signal ``perception`` and runs the report's perception criteria on
it (:func:`workspace_limits.criteria.perception.perception_criterion`: every kind but
``cue_lag``, which needs the whole record). A row is ready half a differentiation
window after its pose; the last ones on :meth:`FindingMonitor.flush`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any, Iterable, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from workspace_limits.criteria import CRITERIA, Criterion, run_criteria, Thresholds
from workspace_limits.criteria.context import (clamped_on, EvaluationContext, interp_on,
                                               tilt_time_constants)

if TYPE_CHECKING:  # pragma: no cover - typing only
    from motion_cueing.model.params import MotionCueingParams
    from workspace_limits.io.load import Recording

FloatArray = NDArray[np.float64]

#: Signals the context has its own fields for; every other signal goes to ``ctx.extra``.
CONTEXT_SIGNALS = ('pose_command', 'tilt_target', 'extensions_command')
#: Signals the perception rows are computed from (besides the pose).
PERCEPTION_INPUTS = ('imu', 'pilot_specific_force', 'angular_acceleration', 'tilt_rate')
#: Widths of the known signals (values per sample).
SIGNAL_WIDTHS = {'pose_command': 6, 'tilt_target': 2, 'extensions_command': 6,
                 'extensions': 6, 'imu': 6, 'scaled_input': 6,
                 'centroid_specific_force': 3, 'platform_acceleration': 3,
                 'pilot_specific_force': 3, 'angular_acceleration': 3, 'tilt_rate': 2,
                 'perception': 15}
#: Kinds that point at a fault (ERROR); every other kind, new ones too, is a WARN.
ERROR_KINDS = frozenset({'tilt_target_not_reached', 'tracking_error', 'outside_stroke'})
#: Threshold that delays when a kind's criterion can first be met after its ``t_s``.
KIND_MIN_DURATION = {'tilt_target_not_reached': 'tilt_min_duration_s',
                     'tilt_command_short': 'tilt_min_duration_s'}
#: Signal buffers keep this much before the window start (interpolation neighbours).
SIGNAL_MARGIN_S = 2.0


@dataclass(frozen=True)
class MonitorSettings:
    """Window of the live evaluation.

    - ``window_s``: length of the sliding window, s. It bounds the context a criterion
      sees: a tilt hold or a tracking comparison longer than it is judged on its last
      ``window_s`` (docs/nodes.md explains the 30 s default).
    - ``step_s``: scenario time between evaluations, s (also the start-time resolution
      of an episode first seen late, and the extra delay of an end event).
    - ``signal_wait_s``: how long an evaluation waits for a late signal, s of stamps.
    - ``confirm_steps``: a finding starts when this many successive windows report
      it: a whole-window criterion (tracking) that a short window makes fire and a
      longer one clears (a command still rising at the window's end) is no finding.
    """

    window_s: float = 30.0
    step_s: float = 0.25
    signal_wait_s: float = 0.5
    confirm_steps: int = 5

    def __post_init__(self) -> None:
        for key in ('window_s', 'step_s', 'signal_wait_s'):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'monitor {key} must be a finite number >= 0, got {value}')
        if not self.step_s > 0.0:
            raise ValueError(f'monitor step_s must be > 0, got {self.step_s}')
        if not (isinstance(self.confirm_steps, int) and self.confirm_steps >= 1):
            raise ValueError(f'monitor confirm_steps must be an integer >= 1, got '
                             f'{self.confirm_steps}')
        if self.window_s < self.step_s:
            raise ValueError(f'monitor window_s ({self.window_s}) must be >= step_s '
                             f'({self.step_s})')


class Ring:
    """Growing ring buffer of rows (double-mapped: the ordered rows are one slice)."""

    def __init__(self, width: int, dtype: Any = np.float64, capacity: int = 1024) -> None:
        self.width = width
        self._dtype = dtype
        self._cap = capacity
        self._buf = np.zeros((2 * capacity, width), dtype=dtype)
        self._start = 0
        self.n = 0

    def append(self, row: Any) -> None:
        """Append one row (grows when full: dropping is :meth:`drop_front`'s job)."""
        if self.n == self._cap:
            self._grow()
        i = (self._start + self.n) % self._cap
        self._buf[i] = row
        self._buf[i + self._cap] = row
        self.n += 1

    def _grow(self) -> None:
        rows = self.view().copy()
        self._cap *= 2
        self._buf = np.zeros((2 * self._cap, self.width), dtype=self._dtype)
        self._buf[:self.n] = rows
        self._buf[self._cap:self._cap + self.n] = rows
        self._start = 0

    def drop_front(self, count: int) -> None:
        """Forget the ``count`` oldest rows."""
        count = min(max(count, 0), self.n)
        self._start = (self._start + count) % self._cap
        self.n -= count

    def view(self) -> Any:
        """Return the rows, oldest first (a view: copy before keeping)."""
        return self._buf[self._start:self._start + self.n]

    def set_tail(self, rows: Any) -> None:
        """Overwrite the newest ``len(rows)`` rows (both mappings)."""
        m = len(rows)
        for j in range(m):
            i = (self._start + self.n - m + j) % self._cap
            self._buf[i] = rows[j]
            self._buf[i + self._cap] = rows[j]


class _Series:
    """Stamps (int64 ns) and values of one signal."""

    def __init__(self, width: int) -> None:
        self.t_ns = Ring(1, np.int64)
        self.values = Ring(width)
        self.last_ns: int | None = None

    def add(self, t_ns: int, values: Any) -> None:
        self.t_ns.append(t_ns)
        self.values.append(values)
        self.last_ns = t_ns

    def prune(self, keep_from_ns: int) -> None:
        t = self.t_ns.view()[:, 0]
        # Keep one sample before ``keep_from_ns`` (the interpolation's left neighbour).
        drop = max(int(np.searchsorted(t, keep_from_ns, side='left')) - 1, 0)
        self.t_ns.drop_front(drop)
        self.values.drop_front(drop)


@dataclass
class _Episode:
    kind: str
    dof: str | None
    t_s: float
    t_end_s: float
    finding: dict[str, Any]
    detected_t_s: float
    seen: int = 1


@dataclass
class MonitorHealth:
    """The monitor's own figures (the periodic summary)."""

    messages: dict[str, int] = field(default_factory=dict)
    rejected: dict[str, int] = field(default_factory=dict)
    updates: int = 0
    cpu_s_last: float = 0.0
    cpu_s_max: float = 0.0
    cpu_s_total: float = 0.0
    window_samples: int = 0
    window_span_s: float = 0.0
    evaluated_t_s: float = math.nan
    unconfirmed: int = 0


class FindingMonitor:
    """Incremental evaluation of the report's criteria over a sliding window.

    ``signals``: the optional signals that will be fed (subscribed topics); a
    criterion needing a signal not among them, or not yet received, is listed by
    :meth:`not_evaluated` and skipped, as in the report. ``pose_source``:
    ``'pose'`` (:meth:`add_pose`) or ``'extensions'`` (:meth:`add_extensions`,
    poses by the report's inverse transformation). ``perception``: with ``imu`` among
    the signals, also the report's perception criteria (module docstring).
    """

    def __init__(self, params: MotionCueingParams, *, thresholds: Thresholds | None = None,
                 settings: MonitorSettings | None = None, stroke_m: float | None = None,
                 criteria: tuple[Criterion, ...] = CRITERIA,
                 signals: Iterable[str] = CONTEXT_SIGNALS, perception: bool = True) -> None:
        from workspace_limits.compute import limits_of_poses, make_settings

        self.params = params
        self.thresholds = thresholds or Thresholds()
        self.settings = settings or MonitorSettings()
        self.criteria = criteria
        self._limit_settings = make_settings(params, stroke_m=stroke_m)
        self._limits_of_poses = limits_of_poses
        n_lo, n_up, n_ok = limits_of_poses(np.zeros((1, 6)), params, self._limit_settings)
        if not n_ok[0]:
            raise ValueError(f'the neutral pose is outside the stroke '
                             f'{self._limit_settings.stroke_m} m')
        self._neutral = (n_lo[0], n_up[0])
        self._tau = tilt_time_constants(params)
        self.signal_names = tuple(dict.fromkeys(signals))
        self._series = {name: _Series(SIGNAL_WIDTHS.get(name, 0) or 1)
                        for name in self.signal_names}
        self._widths = {name: SIGNAL_WIDTHS.get(name) for name in self.signal_names}
        self._perception: Any = None
        self._pulled: dict[str, int] = {}  # newest stamp handed to the perception rows
        self._unused_inputs: set[str] = set()
        if perception and 'imu' in self.signal_names and 'perception' not in self._series:
            from motion_cueing.perception.incremental import IncrementalPerception
            from workspace_limits.criteria.perception import perception_criterion

            self._perception = IncrementalPerception(
                params.perception, gravity_mps2=params.gravity_mps2,
                lever_arm_m=params.input.lever_arm_m)
            self._series['perception'] = _Series(SIGNAL_WIDTHS['perception'])
            self.criteria = tuple(criteria) + (perception_criterion(params.perception,
                                                                    params.gravity_mps2),)
        # Pose samples: stamps, pose, and (filled per update) lower, upper, feasible.
        self._t_ns = Ring(1, np.int64)
        self._rows = Ring(19)  # pose (6), lower (6), upper (6), feasible (1)
        self._pending = 0  # newest rows without limits yet
        self._pending_ext: list[Any] = []  # extensions source: rows awaiting the FK
        self._last_pose_ns: int | None = None
        self.t0_ns: int | None = None
        self._next_step = 0
        self._active: list[_Episode] = []  # confirmed (started) episodes
        self._candidates: list[_Episode] = []  # seen, not yet confirmed
        self._closed: list[_Episode] = []
        self.counts: dict[str, int] = {}
        self.health = MonitorHealth()
        self._not_evaluated: list[dict[str, Any]] = []

    # ------------------------------------------------------------------ input

    def _count(self, key: str, ok: bool) -> bool:
        table = self.health.messages if ok else self.health.rejected
        table[key] = table.get(key, 0) + 1
        return ok

    def add_pose(self, t_ns: int, pose: Any) -> bool:
        """Append a platform pose [x, y, z, roll, pitch, yaw] (m, rad) stamped ``t_ns``.

        Returns False (and counts it) for a non-finite pose or a stamp that does not
        move forward, dropped as the report drops them.
        """
        p = np.asarray(pose, dtype=np.float64).reshape(-1)
        if p.size != 6 or not np.all(np.isfinite(p)):
            return self._count('pose', False)
        if self._last_pose_ns is not None and t_ns <= self._last_pose_ns:
            return self._count('pose', False)
        if self.t0_ns is None:
            self.t0_ns = int(t_ns)
        self._last_pose_ns = int(t_ns)
        self._t_ns.append(t_ns)
        row = np.full(19, np.nan)
        row[:6] = p
        self._rows.append(row)
        self._pending += 1
        return self._count('pose', True)

    def add_extensions(self, t_ns: int, extensions_m: Any) -> bool:
        """Append actuator feedback (6 extensions, m); its pose is solved per update."""
        e = np.asarray(extensions_m, dtype=np.float64).reshape(-1)
        if e.size != 6 or not np.all(np.isfinite(e)):
            return self._count('extensions', False)
        if self._last_pose_ns is not None and t_ns <= self._last_pose_ns:
            return self._count('extensions', False)
        if self.t0_ns is None:
            self.t0_ns = int(t_ns)
        self._last_pose_ns = int(t_ns)
        self._pending_ext.append((int(t_ns), e))
        return self._count('extensions', True)

    def add_signal(self, name: str, t_ns: int, values: Any) -> bool:
        """Append a sample of a subscribed signal; False for an unknown or bad one."""
        series = self._series.get(name)
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        if series is None:
            return self._count(name, False)
        width = self._widths.get(name)
        if width is None:  # a signal of new criteria: its width is its first sample's
            width = v.size
            self._widths[name] = width
            self._series[name] = series = _Series(width)
        if v.size != width or not np.all(np.isfinite(v)):
            return self._count(name, False)
        if series.last_ns is not None and t_ns <= series.last_ns:
            return self._count(name, False)
        series.add(int(t_ns), v)
        return self._count(name, True)

    # ------------------------------------------------------------- evaluation

    def _seconds(self, t_ns: Any) -> Any:
        assert self.t0_ns is not None
        if isinstance(t_ns, (int, np.integer)):  # one stamp: the same number, cheaper
            return float(int(t_ns) - self.t0_ns) * 1e-9
        return (np.asarray(t_ns, dtype=np.int64) - self.t0_ns).astype(np.float64) * 1e-9

    def horizon_s(self, exclude: tuple[str, ...] = ()) -> float:
        """Return the latest time every subscribed signal has reached (or waited out).

        ``exclude``: signals not to wait for (the perception rows wait for the others).
        """
        if self._last_pose_ns is None:
            return -math.inf
        pose_t = float(self._seconds(self._last_pose_ns))
        horizon = pose_t
        skip = set(exclude)
        if self._perception is not None:
            if self._series['imu'].last_ns is None:  # no airplane signal: no perception
                skip |= set(PERCEPTION_INPUTS) | {'perception'}
            else:  # optional inputs the perception rows do not use are not waited for
                skip |= self._unused_inputs
        for name, series in self._series.items():
            if name in skip:
                continue
            sig_t = -math.inf if series.last_ns is None else float(
                self._seconds(series.last_ns))
            horizon = min(horizon, max(sig_t, pose_t - self.settings.signal_wait_s))
        return horizon

    def _solve_pending(self) -> None:
        self._solve_poses()
        self._solve_limits()

    def _solve_poses(self) -> None:
        """Turn pending actuator feedback into pose rows (the report's inverse transform)."""
        if self._pending_ext:
            from workspace_limits.io.load import poses_from_extensions

            stamps = [t for t, _ in self._pending_ext]
            ext = np.array([e for _, e in self._pending_ext])
            self._pending_ext = []
            poses, ok = poses_from_extensions(ext, self.params.platform)
            for t_ns, pose, good in zip(stamps, poses, ok):
                if good:
                    self._t_ns.append(t_ns)
                    row = np.full(19, np.nan)
                    row[:6] = pose
                    self._rows.append(row)
                    self._pending += 1
                else:
                    self._count('extensions_fk_not_converged', False)

    def _solve_limits(self) -> None:
        """Compute the limits of the newest pose rows in one batch (once per evaluation)."""
        if self._pending:
            rows = self._rows.view()[-self._pending:].copy()
            lower, upper, feasible = self._limits_of_poses(rows[:, :6], self.params,
                                                           self._limit_settings)
            rows[:, 6:12] = lower
            rows[:, 12:18] = upper
            rows[:, 18] = feasible
            self._rows.set_tail(rows)
            self._pending = 0

    def _advance_perception(self, final: bool) -> None:
        """Hand the new samples to the perception rows and store the rows now ready."""
        feed = self._perception
        if feed is None or self.t0_ns is None:
            return
        self._solve_poses()  # poses only: their limits wait for the evaluation's batch
        last = self._pulled.get('pose', -1)
        stamps = self._t_ns.view()[:, 0]
        start = int(np.searchsorted(stamps, last, side='right'))
        if start < stamps.size:
            rows = self._rows.view()
            for i in range(start, stamps.size):
                feed.add_pose(int(stamps[i]), float(self._seconds(stamps[i])), rows[i, :6])
            self._pulled['pose'] = int(stamps[-1])
        adders = {'imu': feed.add_imu, 'pilot_specific_force': feed.add_pilot_force,
                  'angular_acceleration': feed.add_angular_acceleration,
                  'tilt_rate': feed.add_tilt_rate}
        for name, add in adders.items():
            series = self._series.get(name)
            if series is None or not series.t_ns.n:
                continue
            t_ns = series.t_ns.view()[:, 0]
            start = int(np.searchsorted(t_ns, self._pulled.get(name, -1 << 62), side='right'))
            values = series.values.view()
            for i in range(start, t_ns.size):
                add(float(self._seconds(t_ns[i])), values[i])
            if start < t_ns.size:
                self._pulled[name] = int(t_ns[-1])
        ready = math.inf if final else self.horizon_s(exclude=('perception',))
        out_ns, _, out_rows = feed.rows(ready, final)
        used = feed.sources
        if used is not None and not self._unused_inputs:
            required = {s for c in self.criteria for s in c.requires}
            self._unused_inputs = {name for name, key in (
                ('pilot_specific_force', 'pilot'), ('tilt_rate', 'tilt'),
                ('angular_acceleration', 'angular_acceleration')) if not used[key]
                or (key == 'angular_acceleration' and used['pilot'])} - required
            self._unused_inputs.add('')  # decided (an empty set would be decided again)
        series = self._series['perception']
        for t_ns_row, row in zip(out_ns, out_rows):
            series.add(int(t_ns_row), row)

    def update(self) -> list[dict[str, Any]]:
        """Evaluate the latest step boundary the input has reached; return its events."""
        self._advance_perception(final=False)
        horizon = self.horizon_s()
        if not math.isfinite(horizon):
            return []
        step = self.settings.step_s
        k = int(math.floor(horizon / step + 1e-9))
        if k < self._next_step:
            return []
        self._next_step = k + 1
        return self._evaluate(k * step)

    def flush(self) -> list[dict[str, Any]]:
        """Evaluate up to the newest sample (end of input); return the events.

        The last perception rows are computed now, with the end-of-record fit (input
        that resumes afterwards continues from them).
        """
        self._advance_perception(final=True)
        horizon = self.horizon_s()
        if not math.isfinite(horizon):
            return []
        self._next_step = int(math.floor(horizon / self.settings.step_s + 1e-9)) + 1
        return self._evaluate(horizon)

    def window_context(self, t_end_s: float) -> EvaluationContext | None:
        """Return the context of the window ending at ``t_end_s`` (None: no samples)."""
        self._solve_pending()
        if self._t_ns.n == 0:
            return None
        t_all = self._seconds(self._t_ns.view()[:, 0])
        t_start_s = t_end_s - self.settings.window_s
        a = int(np.searchsorted(t_all, t_start_s, side='left'))
        b = int(np.searchsorted(t_all, t_end_s, side='right'))
        rows = self._rows.view()[a:b]
        t = t_all[a:b]
        sig: dict[str, tuple[FloatArray, FloatArray]] = {}
        for name, series in self._series.items():
            if series.t_ns.n:
                sig[name] = (self._seconds(series.t_ns.view()[:, 0]), series.values.view())
        cmd = sig.get('pose_command')
        ext = sig.get('extensions_command')
        tilt = sig.get('tilt_target')
        extra = {name: interp_on(t, *s) for name, s in sig.items()
                 if name not in CONTEXT_SIGNALS}
        return EvaluationContext(
            time_s=t, pose=rows[:, :6], lower=rows[:, 6:12], upper=rows[:, 12:18],
            feasible=rows[:, 18] > 0.5, neutral_lower=self._neutral[0],
            neutral_upper=self._neutral[1], thresholds=self.thresholds,
            stroke_m=float(self._limit_settings.stroke_m),
            command=interp_on(t, *cmd) if cmd is not None else None,
            tilt_target=interp_on(t, *tilt) if tilt is not None else None,
            clamped=(clamped_on(t, cmd, ext, self.params)
                     if cmd is not None and ext is not None else None),
            tilt_time_constant_s=self._tau, extra=extra)

    def _prune(self, t_start_s: float) -> None:
        assert self.t0_ns is not None
        t = self._seconds(self._t_ns.view()[:, 0])
        drop = int(np.searchsorted(t, t_start_s, side='left'))
        self._t_ns.drop_front(drop)
        self._rows.drop_front(drop)
        keep_ns = self.t0_ns + int((t_start_s - SIGNAL_MARGIN_S) * 1e9)
        for series in self._series.values():
            series.prune(keep_ns)

    def _evaluate(self, t_end_s: float) -> list[dict[str, Any]]:
        cpu0 = time.thread_time()
        events: list[dict[str, Any]] = []
        try:
            ctx = self.window_context(t_end_s)
            if ctx is not None:
                findings, self._not_evaluated = run_criteria(ctx, self.criteria)
                events = self._track(findings, ctx, t_end_s)
                self.health.window_samples = ctx.n
                self.health.window_span_s = (float(ctx.time_s[-1] - ctx.time_s[0])
                                             if ctx.n else 0.0)
        finally:  # a failing criterion must not make the buffers grow
            if self.t0_ns is not None:
                self._prune(t_end_s - self.settings.window_s)
        cpu = time.thread_time() - cpu0
        h = self.health
        h.updates += 1
        h.cpu_s_last = cpu
        h.cpu_s_max = max(h.cpu_s_max, cpu)
        h.cpu_s_total += cpu
        h.evaluated_t_s = t_end_s
        return events

    # ----------------------------------------------------------------- events

    def _track(self, findings: list[dict[str, Any]], ctx: EvaluationContext,
               t_end_s: float) -> list[dict[str, Any]]:
        """Turn a window's findings into start / end events (one per episode)."""
        step = self.settings.step_s
        w_start = t_end_s - self.settings.window_s
        events: list[dict[str, Any]] = []
        seen_active: set[int] = set()
        seen_cand: set[int] = set()

        def overlaps(ep: _Episode, f: dict[str, Any]) -> bool:
            return (ep.kind == f['kind'] and ep.dof == f.get('dof')
                    and f['t_s'] <= ep.t_end_s and f['t_end_s'] >= ep.t_s)

        def find(pool: list[_Episode], taken: set[int], f: dict[str, Any]) -> int | None:
            return next((i for i, ep in enumerate(pool) if i not in taken and overlaps(ep, f)),
                        None)

        for f in findings:
            i = find(self._active, seen_active, f)
            if i is not None:
                ep = self._active[i]
                ep.t_end_s = max(ep.t_end_s, float(f['t_end_s']))
                ep.finding = f
                seen_active.add(i)
                continue
            if any(overlaps(ep, f) for ep in self._closed):
                continue  # an episode that was published and ended already
            i = find(self._candidates, seen_cand, f)
            if i is None:
                self._candidates.append(_Episode(f['kind'], f.get('dof'), float(f['t_s']),
                                                 float(f['t_end_s']), f, t_end_s, 0))
                i = len(self._candidates) - 1
            ep = self._candidates[i]
            ep.t_s = min(ep.t_s, float(f['t_s']))
            ep.t_end_s = max(ep.t_end_s, float(f['t_end_s']))
            ep.finding = f
            ep.seen += 1
            seen_cand.add(i)
        waiting: list[_Episode] = []
        for i, ep in enumerate(self._candidates):
            if i not in seen_cand:
                self.health.unconfirmed += 1  # reported, then cleared: a transient
            elif ep.seen >= self.settings.confirm_steps:
                ep.detected_t_s = t_end_s
                self._active.append(ep)
                seen_active.add(len(self._active) - 1)
                self.counts[ep.kind] = self.counts.get(ep.kind, 0) + 1
                events.append(self._event('start', ep, t_end_s))
            else:
                waiting.append(ep)
        self._candidates = waiting
        still: list[_Episode] = []
        newest = float(ctx.time_s[-1]) if ctx.n else t_end_s
        for i, ep in enumerate(self._active):
            if i not in seen_active or ep.t_end_s < newest - step - 1e-9:
                events.append(self._event('end', ep, t_end_s))
                self._closed.append(ep)
            else:
                still.append(ep)
        self._active = still
        self._closed = [ep for ep in self._closed if ep.t_end_s >= w_start]
        return events

    def _event(self, kind: str, ep: _Episode, t_eval_s: float) -> dict[str, Any]:
        figures = {k: v for k, v in ep.finding.items()
                   if k not in ('kind', 'dof', 't_s', 't_end_s', 'message')
                   and (v is None or isinstance(v, (bool, int, float, str)))}
        return {'event': kind, 'kind': ep.kind, 'dof': ep.dof, 't_s': ep.t_s,
                't_end_s': ep.t_end_s, 'detected_t_s': ep.detected_t_s,
                'evaluated_t_s': t_eval_s,
                'level': 'error' if ep.kind in ERROR_KINDS else 'warn',
                'message': ep.finding.get('message', ''), 'figures': figures}

    def finish(self) -> list[dict[str, Any]]:
        """Flush and end every active finding (the input is over); return the events."""
        events = self.flush()
        t = self.health.evaluated_t_s
        for ep in self._active:
            events.append(self._event('end', ep, t))
            self._closed.append(ep)
        self._active = []
        return events

    # ----------------------------------------------------------------- status

    @property
    def active(self) -> list[dict[str, Any]]:
        """Return the findings active now (kind, dof, t_s, t_end_s, message)."""
        return [{'kind': ep.kind, 'dof': ep.dof, 't_s': ep.t_s, 't_end_s': ep.t_end_s,
                 'message': ep.finding.get('message', '')} for ep in self._active]

    def not_evaluated(self) -> list[dict[str, Any]]:
        """Return the criteria the last window could not run, and why (report's format)."""
        return list(self._not_evaluated)

    def summary(self) -> dict[str, Any]:
        """Return counts per kind, active findings and the monitor's health."""
        h = self.health
        kinds = list(dict.fromkeys(k for c in self.criteria for k in c.kinds))
        return {
            'counts': {k: self.counts.get(k, 0) for k in kinds},
            'active': len(self._active),
            'messages': dict(h.messages), 'rejected': dict(h.rejected),
            'updates': h.updates, 'window_s': self.settings.window_s,
            'step_s': self.settings.step_s, 'window_samples': h.window_samples,
            'window_span_s': h.window_span_s, 'evaluated_t_s': h.evaluated_t_s,
            'cpu_s_last': h.cpu_s_last, 'cpu_s_max': h.cpu_s_max,
            'cpu_s_mean': h.cpu_s_total / h.updates if h.updates else 0.0,
            'not_evaluated': [n['criterion'] for n in self._not_evaluated],
        }


# ---------------------------------------------------------------- offline feed

def replay(monitor: FindingMonitor, recording: Recording, *, finish: bool = True
           ) -> list[dict[str, Any]]:
    """Feed a loaded recording to ``monitor`` message by message, in stamp order.

    Every subscribed signal the recording has is interleaved with the poses by
    stamp (a signal before a pose of the same stamp, as the cueing node publishes
    the command before the platform answers); ``update`` runs after every pose.
    Returns every event. For tests and the benchmark: the live node does the same
    from its subscriptions.
    """
    t0 = recording.t0_ns
    stream: list[tuple[int, int, str, Any]] = []
    for name in monitor.signal_names:
        sig = recording.signal(name)
        if sig is None:
            continue
        for t_s, v in zip(sig[0], sig[1]):
            stream.append((t0 + int(round(t_s * 1e9)), 0, name, v))
    for t_s, p in zip(recording.time_s, recording.pose):
        stream.append((t0 + int(round(t_s * 1e9)), 1, 'pose', p))
    stream.sort(key=lambda item: (item[0], item[1]))
    events: list[dict[str, Any]] = []
    for t_ns, is_pose, name, values in stream:
        if is_pose:
            monitor.add_pose(t_ns, values)
            events.extend(monitor.update())
        else:
            monitor.add_signal(name, t_ns, values)
    if finish:
        events.extend(monitor.finish())
    return events


def match_report(report_findings: list[dict[str, Any]], events: list[dict[str, Any]],
                 tolerance_s: float) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Return (report findings without a monitor start, monitor starts without a finding).

    A report finding and a start event match when kind and DOF are equal and the
    start times differ by at most ``tolerance_s`` (one window step); each is used once.
    """
    starts = [e for e in events if e['event'] == 'start']
    used: set[int] = set()
    missing = []
    for f in report_findings:
        hit = next((i for i, e in enumerate(starts) if i not in used
                    and e['kind'] == f['kind'] and e['dof'] == f['dof']
                    and abs(e['t_s'] - f['t_s']) <= tolerance_s + 1e-9), None)
        if hit is None:
            missing.append(f)
        else:
            used.add(hit)
    extra = [e for i, e in enumerate(starts) if i not in used]
    return missing, extra
