# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Both pilots' perceived signals of a recording read chunk by chunk (the streaming report, 4.1).

:func:`motion_cueing.perception.vestibular.perceived_pair` turns a whole recording into
both pilots' perceived signals; :class:`ChunkedPerception` gives the same rows block by
block from consecutive chunks of pose rows (each with the optional signals cut to a
window around it), holding only what the stages need:

- the grid (:class:`GridBasis`): which poses count (those inside the span of the finite
  aircraft samples), whether they are resampled and at which step. It is a property
  of the time stamps alone: :func:`grid_basis` computes it from the pose and aircraft
  times (exactly as ``perceived_pair``), :func:`grid_basis_of_steps` from the pose
  steps' median, smallest and largest (known before the first chunk) when the aircraft
  signals cover every pose;
- resampling: the last pose of the previous chunk (a grid point between two chunks
  interpolates between them);
- the Euler angles' unwrapping: the previous raw angles and the correction so far
  (``np.unwrap``'s recursion);
- the centred Savitzky-Golay derivatives (:class:`CentredSavgol`): the last window of
  grid rows; a row is ready half a window after it, the last half window at the end
  (``mode='interp'``'s end fit);
- the vestibular filters: ``lfilter`` with its state carried (the whole-array
  recursion).

No ROS, no plotting. Times in seconds of the report's time axis.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from motion_cueing.model.input_transform import centroid_specific_force
from motion_cueing.model.params import PerceptionParams
from motion_cueing.perception.cab_motion import body_rates_from_euler_rates, cab_specific_force
from motion_cueing.perception.incremental import ChannelFilters
from motion_cueing.perception.vestibular import (channel_tfs, differentiate, PerceptionError,
                                                 rest_level, tilt_body_rates, window_samples)

FloatArray = NDArray[np.float64]

#: Relative spread of the pose steps below which they are uniform (``uniform_grid``).
TOLERANCE = 0.01
#: The message when the grid cannot be known from the steps' statistics.
PARTIAL_SPAN = ('the aircraft signals cover only part of the poses on an uneven time base: '
                'the streaming perception needs the grid of the covered poses '
                '(grid_basis of the pose and aircraft times)')
TOO_FEW = 'too few aircraft or pose samples for perception'
NO_OVERLAP = 'the pose and the aircraft signals do not overlap in time'
NOT_INCREASING = 'sample times must increase'

Block = tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]


@dataclass(frozen=True)
class GridBasis:
    """The perception grid of a recording, known before its poses are read.

    The poses kept are those with ``lo_s <= t <= hi_s`` (the finite aircraft samples'
    span widened by 1 ns); ``resampled``: their steps are not within 1 % of their
    median, so they are interpolated onto ``first_s + dt_s * i`` up to ``last_s``
    (``dt_s`` the median step); otherwise the grid is the kept poses' own times.
    ``span_known`` False: ``lo_s``/``hi_s`` are not known (infinite) and the section
    finds the span from the chunks; ``uniform_certain``: the steps are so even that
    any subset of them is uniform too.
    """

    lo_s: float
    hi_s: float
    resampled: bool
    dt_s: float
    first_s: float
    last_s: float
    span_known: bool = True
    uniform_certain: bool = False


def grid_basis(pose_t_s: ArrayLike, imu_t_s: ArrayLike, imu: ArrayLike) -> GridBasis:
    """Return the grid :func:`perceived_pair` uses for these pose and aircraft samples.

    Raises :class:`PerceptionError` with the messages ``perceived_pair`` raises.
    """
    pt = np.asarray(pose_t_s, dtype=np.float64)
    it = np.asarray(imu_t_s, dtype=np.float64)
    iv = np.asarray(imu, dtype=np.float64).reshape(it.size, -1)
    it = it[np.all(np.isfinite(iv), axis=1) & np.isfinite(it)]
    if it.size < 2 or pt.size < 3:
        raise PerceptionError(TOO_FEW)
    lo, hi = float(it[0]) - 1e-9, float(it[-1]) + 1e-9
    t = pt[(pt >= lo) & (pt <= hi)]
    if t.size < 3:
        raise PerceptionError(NO_OVERLAP)
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0.0:
        raise PerceptionError(NOT_INCREASING)
    resampled = not bool(np.all(np.abs(steps - dt) <= TOLERANCE * dt))
    return GridBasis(lo_s=lo, hi_s=hi, resampled=resampled, dt_s=dt,
                     first_s=float(t[0]), last_s=float(t[-1]))


def grid_basis_of_steps(first_s: float, last_s: float, median_dt_s: float, min_dt_s: float,
                        max_dt_s: float) -> GridBasis:
    """Return the grid of poses the aircraft signals cover entirely, from their steps.

    What :func:`grid_basis` returns when every pose is kept, from the statistics of the
    steps (``RecordingInfo``). The span is left to the chunks (``span_known`` False):
    if they show that some poses are not covered, the grid stands only when the steps
    are ``uniform_certain`` (a spread below 0.9 % of the smallest step; any subset's
    median then passes the 1 % test); else :class:`ChunkedPerception` reports
    :data:`PARTIAL_SPAN`.
    """
    dt = float(median_dt_s)
    ok = dt > 0.0
    resampled = ok and not (max_dt_s - dt <= TOLERANCE * dt and dt - min_dt_s <= TOLERANCE * dt)
    certain = bool(min_dt_s > 0.0 and max_dt_s - min_dt_s <= 0.9 * TOLERANCE * min_dt_s)
    return GridBasis(lo_s=-math.inf, hi_s=math.inf, resampled=bool(resampled), dt_s=dt,
                     first_s=float(first_s), last_s=float(last_s), span_known=False,
                     uniform_certain=certain)


class CentredSavgol:
    """First and second derivatives of rows fed in blocks: ``savgol_filter`` of the whole.

    The centred filter of ``window`` samples (odd) and ``polyorder`` at step ``dt_s``,
    ``mode='interp'``: the first and last half window by the polynomial fit over the
    first and last window. Held: the last ``window`` rows. :meth:`push` returns the
    rows whose window is complete, :meth:`finish` the rest. Fewer rows than a window in
    all: :func:`~motion_cueing.perception.vestibular.differentiate` of them at the end
    (its shorter window or ``np.gradient``).
    """

    def __init__(self, window: int, polyorder: int, dt_s: float, window_s: float,
                 columns: ArrayLike) -> None:
        """Differentiate ``columns`` of the rows (every column is carried along)."""
        self.w = int(window)
        self.h = self.w // 2
        self.order = int(polyorder)
        self.dt = float(dt_s)
        self.window_s = float(window_s)
        self.cols = np.asarray(columns, dtype=np.int64)
        self._t = np.zeros(0)
        self._rows: FloatArray | None = None
        self._start = 0  # buffer index of the first row not yet returned
        self._begun = False

    def _derivatives(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        d1 = signal.savgol_filter(x, self.w, self.order, deriv=1, delta=self.dt, axis=0,
                                  mode='interp')
        d2 = signal.savgol_filter(x, self.w, self.order, deriv=2, delta=self.dt, axis=0,
                                  mode='interp')
        return np.asarray(d1, dtype=np.float64), np.asarray(d2, dtype=np.float64)

    def push(self, t: FloatArray, rows: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Feed rows at times ``t``; return (t, rows, d1, d2) of the rows now complete."""
        if self._rows is None:
            self._rows = rows.copy()
            self._t = t.copy()
        elif t.size:
            self._rows = np.concatenate([self._rows, rows])
            self._t = np.concatenate([self._t, t])
        n = self._t.size
        if n < self.w or n - self.h <= self._start:
            return self._empty()
        d1, d2 = self._derivatives(self._rows[:, self.cols])
        a, b = self._start, n - self.h
        out = (self._t[a:b], self._rows[a:b], d1[a:b], d2[a:b])
        self._begun = True
        keep = n - self.w
        self._t, self._rows = self._t[keep:], self._rows[keep:]
        self._start = b - keep
        return out

    def finish(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Return (t, rows, d1, d2) of the rows not returned yet (the end fit)."""
        if self._rows is None or self._t.size == 0:
            return self._empty()
        if not self._begun and self._t.size < self.w:
            d1, d2 = differentiate(self._rows[:, self.cols], self.dt, self.window_s, self.order)
        else:
            d1, d2 = self._derivatives(self._rows[:, self.cols])
        a = self._start
        out = (self._t[a:], self._rows[a:], d1[a:], d2[a:])
        self._t, self._rows, self._start = self._t[:0], self._rows[:0], 0
        return out

    def _empty(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        width = 0 if self._rows is None else self._rows.shape[1]
        return (np.zeros(0), np.zeros((0, width)), np.zeros((0, self.cols.size)),
                np.zeros((0, self.cols.size)))


def _interp(grid: FloatArray, t: FloatArray, v: FloatArray) -> FloatArray:
    """Return ``v`` (M, k) at times ``t`` linearly interpolated onto ``grid``, (G, k)."""
    return np.stack([np.interp(grid, t, v[:, k]) for k in range(v.shape[1])], axis=1)


class ChunkedPerception:
    """Both pilots' perceived signals, block by block, equal to ``perceived_pair``'s rows.

    Feed :meth:`add` with consecutive chunks (pose rows and the signals cut to a window
    around them, as :mod:`workspace_limits.io.chunks` gives them); each call returns the
    rows now complete, :meth:`finish` the last ones. A block is ``(t (m,), airplane (m, 6),
    simulator (m, 6), simulator_tilt (m, 3) or None)``. ``pilot_force``,
    ``angular_acceleration``, ``tilt``: which optional signals the whole recording has
    (at least 2 samples), as ``perceived_pair`` is called. Errors are kept and raised by
    :meth:`finish` in the order ``perceived_pair`` raises them.
    """

    def __init__(self, p: PerceptionParams, *, gravity_mps2: float, lever_arm_m: ArrayLike,
                 basis: GridBasis, pilot_force: bool = False,
                 angular_acceleration: bool = False, tilt: bool = False) -> None:
        """Start before the first chunk."""
        self.p = p
        self.g = float(gravity_mps2)
        self.arm = np.asarray(lever_arm_m, dtype=np.float64) + p.head_position_m
        self.basis = basis
        self.rest = rest_level(self.g)
        self.use_force, self.use_acc, self.use_tilt = pilot_force, angular_acceleration, tilt
        self._tfs = channel_tfs(p)
        self.pose_rows = 0  # every pose row seen
        self.kept_rows = 0  # those inside the aircraft's span
        self.imu_finite = 0  # finite aircraft samples (each counted once)
        self.grid_rows = 0
        self.partial = False
        self.nonfinite_signals = False
        self.nonfinite_tilt = False
        self._lo = basis.lo_s if basis.span_known else None
        self._ended = False
        self._raw = None  # previous raw Euler angles (np.unwrap)
        self._corr = np.zeros(3)  # the unwrap's correction so far
        self._held: tuple[FloatArray, FloatArray] | None = None  # last kept pose (t, row)
        self._next_i = 0  # next grid index (resampled)
        self._first_t: list[float] = []  # the first kept times (the step, not resampled)
        self._t0 = basis.first_s
        self.dt: float | None = None
        if basis.resampled:
            self.dt = (basis.first_s + basis.dt_s) - basis.first_s  # grid[1] - grid[0]
        self._pending_t: list[FloatArray] = []  # grid rows before the step is known
        self._pending: list[FloatArray] = []
        self._sg: CentredSavgol | None = None
        self._air: ChannelFilters | None = None
        self._sim: ChannelFilters | None = None
        self._tilt: ChannelFilters | None = None
        self._signals: Mapping[str, tuple[FloatArray, FloatArray]] = {}
        self._previous: Mapping[str, tuple[FloatArray, FloatArray]] = {}
        width = 12 + (3 if pilot_force or angular_acceleration else 0) + (2 if tilt else 0)
        self.width = width

    # ------------------------------------------------------------------ input

    def add(self, time_s: ArrayLike, pose: ArrayLike,
            signals: Mapping[str, tuple[FloatArray, FloatArray]],
            span_s: tuple[float, float]) -> list[Block]:
        """Feed a chunk; return the blocks of rows now complete (possibly none).

        ``span_s``: the chunk's own time span (its aircraft samples in
        ``span_s[0] <= t < span_s[1]`` are counted once).
        """
        t = np.asarray(time_s, dtype=np.float64)
        pv = np.asarray(pose, dtype=np.float64).reshape(t.size, 6)
        self.pose_rows += t.size
        it, iv = signals['imu']
        own = slice(int(np.searchsorted(it, span_s[0], side='left')),
                    int(np.searchsorted(it, span_s[1], side='left')))
        self.imu_finite += int(np.count_nonzero(np.all(np.isfinite(iv[own]), axis=1)
                                                & np.isfinite(it[own])))
        if self._ended or t.size == 0:
            return []
        ok = np.all(np.isfinite(iv), axis=1) & np.isfinite(it)
        it, iv = it[ok], iv[ok]
        if self.basis.span_known:
            lo, hi = self.basis.lo_s, self.basis.hi_s
        else:
            if self._lo is None and it.size:
                self._lo = float(it[0]) - 1e-9
            lo = math.inf if self._lo is None else self._lo
            hi = float(it[-1]) + 1e-9 if it.size else -math.inf
        keep = (t >= lo) & (t <= hi)
        if np.any(t > hi):
            self._ended = True
        if not self.basis.span_known and not np.all(keep):
            self.partial = not self.basis.uniform_certain  # the steps' statistics were all
        self.kept_rows += int(np.count_nonzero(keep))
        if self.partial or not np.any(keep):
            return []
        t, pv = t[keep], pv[keep]
        pv = self._unwrap(pv)
        self._previous = self._signals  # grid points up to its end interpolate in it
        self._signals = {k: v for k, v in signals.items()}
        self._signals['imu'] = (it, iv)
        grid, rows = self._grid_rows(t, pv)
        return self._feed(grid, rows)

    def _unwrap(self, pv: FloatArray) -> FloatArray:
        """Return the rows with their Euler angles unwrapped (``np.unwrap`` of the whole)."""
        out = pv.copy()
        e = pv[:, 3:6]
        prev = e[:1] if self._raw is None else self._raw[None, :]
        dd = np.diff(np.concatenate([prev, e]), axis=0)
        mod = np.mod(dd + math.pi, 2.0 * math.pi) - math.pi
        mod[(mod == -math.pi) & (dd > 0)] = math.pi
        corr = mod - dd
        corr[np.abs(dd) < math.pi] = 0.0
        acc = np.cumsum(np.concatenate([self._corr[None, :], corr]), axis=0)[1:]
        out[:, 3:6] = e + acc
        self._raw = e[-1].copy()
        self._corr = acc[-1].copy()
        return out

    def _grid_rows(self, t: FloatArray, pv: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return the grid times and poses these kept rows complete."""
        if not self.basis.resampled:
            if self.dt is None:
                self._first_t += t[:2].tolist()
                if len(self._first_t) >= 2:
                    self.dt = self._first_t[1] - self._first_t[0]
            self._held = (t[-1:], pv[-1:])
            return t, pv
        if self._held is not None:
            ext_t, ext_p = np.concatenate([self._held[0], t]), np.concatenate([self._held[1], pv])
        else:
            ext_t, ext_p = t, pv
        self._held = (t[-1:], pv[-1:])
        return self._grid_points(ext_t, ext_p, upto=float(ext_t[-1]))

    def _grid_points(self, ext_t: FloatArray, ext_p: FloatArray, upto: float
                     ) -> tuple[FloatArray, FloatArray]:
        """Return the grid points from the next index with time <= ``upto`` (and < n)."""
        b = self.basis
        n = int(np.floor((b.last_s - b.first_s) / b.dt_s + 1e-9)) + 1
        stop = n if not math.isfinite(upto) else min(
            n, int(math.floor((upto - b.first_s) / b.dt_s)) + 2)
        idx = np.arange(self._next_i, max(stop, self._next_i))
        grid = b.first_s + b.dt_s * idx.astype(np.float64)
        if math.isfinite(upto):
            grid = grid[grid <= upto]
        self._next_i += grid.size
        return grid, _interp(grid, ext_t, ext_p)

    def _feed(self, grid: FloatArray, pose_grid: FloatArray) -> list[Block]:
        """Add the signals to grid rows, differentiate, filter; return complete blocks."""
        if grid.size == 0:
            return []
        self.grid_rows += grid.size
        keys = ['imu'] + (['pilot_specific_force'] if self.use_force else
                          ['angular_acceleration'] if self.use_acc else []) + (
            ['tilt_rate'] if self.use_tilt else [])
        cols = [pose_grid] + [self._signal_at(grid, key) for key in keys]
        rows = np.concatenate(cols, axis=1)
        if self._sg is None:
            self._pending_t.append(grid)
            self._pending.append(rows)
            if self.dt is None:
                return []
            p = self.p
            w = window_samples(p.differentiation_window_s, self.dt,
                               int(p.differentiation_polyorder), 1 << 30)
            diff_cols = list(range(6)) + ([] if self.use_force or self.use_acc
                                          else [9, 10, 11])
            self._sg = CentredSavgol(w, int(p.differentiation_polyorder), self.dt,
                                     p.differentiation_window_s, diff_cols)
            grid, rows = np.concatenate(self._pending_t), np.concatenate(self._pending)
            self._pending_t, self._pending = [], []
        return self._perceive(*self._sg.push(grid, rows))

    def _signal_at(self, grid: FloatArray, key: str) -> FloatArray:
        """Return signal ``key`` at the grid times, from this chunk's and the previous cut.

        A grid point after the previous chunk's last pose (resampled) may lie before
        this chunk's window when the poses have a gap: up to the end of the previous
        chunk's cut its samples are the neighbours (exact for gaps up to twice the
        chunks' margin).
        """
        t, v = self._signals[key]
        prev = self._previous.get(key)
        if prev is None or prev[0].size == 0 or grid.size == 0 or grid[0] > prev[0][-1]:
            return _interp(grid, t, v)
        early = grid <= prev[0][-1]
        out = np.empty((grid.size, v.shape[1]))
        out[early] = _interp(grid[early], *prev)
        out[~early] = _interp(grid[~early], t, v)
        return out

    def _perceive(self, t: FloatArray, rows: FloatArray, d1: FloatArray, d2: FloatArray
                  ) -> list[Block]:
        """Return the perceived block of differentiated grid rows (none if empty)."""
        if t.size == 0 or self.nonfinite_signals or self.nonfinite_tilt:
            return []
        pose, rate, acc = rows[:, 0:6], d1[:, 0:6], d2[:, 0:6]
        imu = rows[:, 6:12]
        omega = imu[:, 3:6]
        if self.use_force:
            f_pilot = rows[:, 12:15]
        else:
            omega_dot = rows[:, 12:15] if self.use_acc else d1[:, 6:9]
            f_pilot = centroid_specific_force(imu[:, 0:3], omega, omega_dot, self.arm)
        a_in = np.concatenate([f_pilot, omega], axis=1)
        f_cab = cab_specific_force(pose, rate, acc, self.p.head_position_m, self.g)
        s_in = np.concatenate([f_cab, body_rates_from_euler_rates(pose[:, 3:6], rate[:, 3:6])],
                              axis=1)
        tilt_in = None
        if self.use_tilt:
            tilt_in = tilt_body_rates(pose, rows[:, self.width - 2:self.width])
            if not np.all(np.isfinite(tilt_in)):
                self.nonfinite_tilt = True
        if not (np.all(np.isfinite(a_in)) and np.all(np.isfinite(s_in))):
            self.nonfinite_signals = True
        if self.nonfinite_signals or self.nonfinite_tilt:
            return []
        assert self.dt is not None
        if self._air is None:
            self._air = ChannelFilters(self._tfs, self.dt, self.rest)
            self._sim = ChannelFilters(self._tfs, self.dt, self.rest)
            if self.use_tilt:
                self._tilt = ChannelFilters(self._tfs[3:], self.dt, np.zeros(3))
        assert self._sim is not None
        tilt_out = None
        if self._tilt is not None and tilt_in is not None:
            tilt_out = self._tilt.run(tilt_in)
        return [(t, self._air.run(a_in), self._sim.run(s_in), tilt_out)]

    # ------------------------------------------------------------------ end

    def finish(self) -> list[Block]:
        """Return the last blocks; raise :class:`PerceptionError` as ``perceived_pair`` would."""
        if self.imu_finite < 2 or self.pose_rows < 3:
            raise PerceptionError(TOO_FEW)
        if self.kept_rows < 3:
            raise PerceptionError(NO_OVERLAP)
        if not self.basis.span_known and not self.basis.dt_s > 0.0 and not self.partial:
            raise PerceptionError(NOT_INCREASING)
        if self.partial:
            raise PerceptionError(PARTIAL_SPAN)
        out: list[Block] = []
        if self.basis.resampled and self._held is not None:
            grid, rows = self._grid_points(self._held[0], self._held[1], upto=math.inf)
            out += self._feed(grid, rows)
        if self._sg is not None:
            out += self._perceive(*self._sg.finish())
        if self.nonfinite_tilt:
            raise PerceptionError(f'angular velocities must be finite (N, 3), got '
                                  f'({self.grid_rows}, 3)')
        if self.nonfinite_signals:
            raise PerceptionError('signals must be finite')
        return out
