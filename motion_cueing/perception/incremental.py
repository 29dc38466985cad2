# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The report's perception, computed as the samples arrive (the live monitor's core).

:func:`motion_cueing.perception.vestibular.perceived_pair` needs the whole recording;
:class:`IncrementalPerception` gives the same numbers one row at a time, so a monitor
that sees the recording message by message finds what the report finds:

- the grid is the poses' own stamps (the report's grid when the poses are uniformly
  sampled, which the simulator's are; an unevenly sampled pose is resampled offline
  but not here), the step ``dt`` that of the first two poses;
- the derivatives are the report's centred Savitzky-Golay filter (same window and
  order), so a row is ready half a window after its pose (0.13 s at 15 and 30 Hz);
  the first rows are the polynomial fit over the first window, as ``mode='interp'``,
  and so are the last ones once :meth:`rows` is called with ``final=True``;
- the vestibular models run as ``scipy.signal.lfilter`` on the first-order-hold
  discretisation, started in the steady state of the first row, with the filter
  state carried from call to call: the recursion the report runs over the whole
  record;
- the airplane pilot: the recorded pilot specific force where there is one, else
  eq. 2-9 with the recorded angular acceleration, else the centred derivative of the
  rates; which one is decided at the first row (a source that starts later is not
  taken up), as the report decides for the whole record;
- the tilt coordination's rotation (``motion/diagnostics/tilt_rate``) through the
  canals, when that signal is there at the first row.

No ROS; times in seconds of the report's time axis, stamps in integer ns carried along.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from motion_cueing.model.input_transform import centroid_specific_force
from motion_cueing.model.params import PerceptionParams
from motion_cueing.perception.cab_motion import body_rates_from_euler_rates, cab_specific_force
from motion_cueing.perception.vestibular import (channel_tfs, discretise, N_CHANNELS,
                                                 rest_level, tilt_body_rates, window_samples)

FloatArray = NDArray[np.float64]

#: Width of a row of :meth:`IncrementalPerception.rows`: airplane (6), simulator (6),
#: the tilt coordination's perceived rotation p, q, r (3; NaN without the tilt rate).
ROW_WIDTH = 15


class _Buffer:
    """Samples of one signal (time s, values), oldest first, pruned from the front."""

    def __init__(self, width: int) -> None:
        self.t: list[float] = []
        self.v: list[FloatArray] = []
        self.width = width

    def add(self, t_s: float, values: ArrayLike) -> None:
        row = np.asarray(values, dtype=np.float64).reshape(-1)[:self.width]
        if self.t and t_s <= self.t[-1]:
            return  # the callers drop stamps that do not move forward
        self.t.append(float(t_s))
        self.v.append(row)

    @property
    def last_t(self) -> float:
        return self.t[-1] if self.t else -math.inf

    def at(self, t_s: float) -> FloatArray:
        """Return the values linearly interpolated at ``t_s`` (held beyond the ends)."""
        if len(self.t) == 1:
            return self.v[0].copy()
        i = int(np.searchsorted(self.t, t_s))
        lo, hi = max(i - 1, 0), min(max(i, 1), len(self.t) - 1)
        tt = np.array(self.t[lo:hi + 1])
        vv = np.array(self.v[lo:hi + 1])
        return np.array([np.interp(t_s, tt, vv[:, k]) for k in range(self.width)])

    def prune(self, before_s: float) -> None:
        """Forget samples older than ``before_s`` but one (the interpolation neighbour)."""
        drop = max(int(np.searchsorted(self.t, before_s)) - 1, 0)
        if drop:
            del self.t[:drop]
            del self.v[:drop]


class ChannelFilters:
    """The channel filters (lfilter form) of the models, state carried between calls."""

    def __init__(self, tfs: list[tuple[FloatArray, FloatArray]], dt_s: float,
                 rest: FloatArray) -> None:
        self._ba = [discretise(num, den, dt_s) for num, den in tfs]
        self._rest = rest
        self._zi: list[FloatArray] | None = None

    def run(self, u: FloatArray) -> FloatArray:
        """Return the outputs (K, n) of inputs ``u`` (K, n), continuing the state."""
        x = u - self._rest
        if self._zi is None:
            self._zi = [signal.lfilter_zi(b, a) * x[0, k] for k, (b, a) in enumerate(self._ba)]
        out = np.empty_like(x)
        for k, (b, a) in enumerate(self._ba):
            out[:, k], self._zi[k] = signal.lfilter(b, a, x[:, k], zi=self._zi[k])
        return self._rest + out


class IncrementalPerception:
    """Both pilots' perceived signals, row by row, equal to the report's (module docstring).

    Feed :meth:`add_pose`, :meth:`add_imu` and the optional :meth:`add_pilot_force`,
    :meth:`add_angular_acceleration`, :meth:`add_tilt_rate` (times increasing per
    signal); :meth:`rows` returns the rows that can be computed.
    """

    def __init__(self, p: PerceptionParams, *, gravity_mps2: float,
                 lever_arm_m: ArrayLike) -> None:
        self._p = p
        self._g = float(gravity_mps2)
        self._arm = np.asarray(lever_arm_m, dtype=np.float64) + p.head_position_m
        self.rest = rest_level(self._g)
        self._tfs = channel_tfs(p)
        self._order = int(p.differentiation_polyorder)
        self.imu = _Buffer(6)
        self.pilot = _Buffer(3)
        self.angular_acceleration = _Buffer(3)
        self.tilt_rate = _Buffer(2)
        # The grid: pose stamps (ns), times (s), unwrapped poses, airplane inputs.
        self._ns: list[int] = []
        self._t: list[float] = []
        self._pose: list[FloatArray] = []
        self._raw_euler: FloatArray | None = None
        self._unwrap = np.zeros(3)
        self._corrections: list[FloatArray] = []  # the unwrap correction of each pose
        self._base = 0  # grid index of self._t[0]
        self._done = 0  # grid index of the next row to compute
        self._dt: float | None = None
        self._w = 0
        self._sources: dict[str, bool] | None = None
        self._air: ChannelFilters | None = None
        self._sim: ChannelFilters | None = None
        self._tilt: ChannelFilters | None = None
        self._omega: list[FloatArray] = []  # interpolated rates on the grid (derivatives)
        self._omega_from = 0  # grid index of self._omega[0]

    # ------------------------------------------------------------------ input

    def add_pose(self, t_ns: int, t_s: float, pose: ArrayLike) -> None:
        """Append a pose [x, y, z, roll, pitch, yaw] at ``t_s`` (stamp ``t_ns``)."""
        if self._t and t_s <= self._t[-1]:
            return
        s = np.asarray(pose, dtype=np.float64).reshape(6).copy()
        if not self._ns and self.imu.t and t_s < self.imu.t[0] - 1e-9:
            return  # before the airplane's signals: the report's span starts later
        e = s[3:6].copy()
        if self._raw_euler is not None:  # np.unwrap, one step at a time
            dd = e - self._raw_euler
            mod = np.mod(dd + math.pi, 2.0 * math.pi) - math.pi
            mod[(mod == -math.pi) & (dd > 0)] = math.pi
            corr = np.where(np.abs(dd) < math.pi, 0.0, mod - dd)
            self._unwrap = self._unwrap + corr
        self._raw_euler = e
        s[3:6] = e + self._unwrap
        self._corrections.append(self._unwrap.copy())
        self._ns.append(int(t_ns))
        self._t.append(float(t_s))
        self._pose.append(s)

    def add_imu(self, t_s: float, values: ArrayLike) -> None:
        """Append a cg specific force and body rates sample (6,)."""
        self.imu.add(t_s, values)

    def add_pilot_force(self, t_s: float, values: ArrayLike) -> None:
        """Append the airplane's specific force at the pilot's station (3,)."""
        self.pilot.add(t_s, values)

    def add_angular_acceleration(self, t_s: float, values: ArrayLike) -> None:
        """Append the airplane's body angular acceleration (3,)."""
        self.angular_acceleration.add(t_s, values)

    def add_tilt_rate(self, t_s: float, values: ArrayLike) -> None:
        """Append the washout's [roll, pitch] tilt-coordination rate (2,)."""
        self.tilt_rate.add(t_s, values)

    # ------------------------------------------------------------- the rows

    def _setup(self) -> bool:
        if self._dt is not None:
            return True
        if len(self._t) < 2:
            return False
        self._dt = self._t[1] - self._t[0]
        p = self._p
        self._w = window_samples(p.differentiation_window_s, self._dt, self._order, 1 << 30)
        self._coef = [signal.savgol_coeffs(self._w, self._order, deriv=d, delta=self._dt,
                                           use='dot') for d in (1, 2)]
        self._air = ChannelFilters(self._tfs, self._dt, self.rest)
        self._sim = ChannelFilters(self._tfs, self._dt, self.rest)
        return True

    def _derivatives(self, x: FloatArray, j: int, offset: int, final: bool
                     ) -> tuple[FloatArray, FloatArray]:
        """Return (d/dt, d2/dt2) at row ``j`` of ``x`` (its row 0 is grid row ``offset``).

        The report's centred Savitzky-Golay filter with ``mode='interp'`` edges.
        """
        w, h, dt = self._w, self._w // 2, self._dt
        n = len(x)
        assert dt is not None and n >= w
        if offset + j < h:  # the first rows: the fit over the first window (offset 0)
            seg, at = x[0:w], j
        elif final and j >= n - h:  # the last rows: the fit over the last window
            seg, at = x[n - w:n], j - (n - w)
        else:
            seg = x[j - h:j + h + 1]
            return self._coef[0] @ seg, self._coef[1] @ seg
        d1 = signal.savgol_filter(seg, w, self._order, deriv=1, delta=dt, axis=0, mode='interp')
        d2 = signal.savgol_filter(seg, w, self._order, deriv=2, delta=dt, axis=0, mode='interp')
        return d1[at], d2[at]

    def rows(self, ready_s: float, final: bool = False
             ) -> tuple[list[int], FloatArray, FloatArray]:
        """Return the stamps, times and new rows that can be computed now: (K,), (K, 15).

        ``ready_s``: every optional signal has reached this time (or will not come): a
        row at ``t`` is computed once ``t <= ready_s``, the imu covers the row and the
        differentiation window around it. ``final``: the input is over: the last rows
        too (end-of-record fit), poses beyond the imu are dropped, as in the report.
        """
        empty: tuple[list[int], FloatArray, FloatArray] = ([], np.zeros(0),
                                                           np.zeros((0, ROW_WIDTH)))
        if not self.imu.t:
            return empty
        if self._done == 0 and self._base == 0:
            self._drop_before_imu()
        if not self._setup():
            return empty
        w, h = self._w, self._w // 2
        imu_last = self.imu.last_t
        if final:  # the report's span ends with the airplane's signals
            while len(self._t) > self._done - self._base and self._t[-1] > imu_last + 1e-9:
                self._ns.pop()
                self._t.pop()
                self._pose.pop()
                self._corrections.pop()
        n_grid = self._base + len(self._t)
        if n_grid < w:
            return empty
        j = self._done
        stop = j
        while stop < n_grid:
            t_j = self._t[stop - self._base]
            if t_j > ready_s + 1e-12 or t_j > imu_last + 1e-9:
                break
            need = max(stop + h, w - 1)
            if need >= n_grid:
                if not final:
                    break
            elif self._t[need - self._base] > imu_last + 1e-9 and not final:
                break  # the rates' derivative needs the imu up to the window's end
            stop += 1
        if stop == j:
            return empty
        if self._sources is None:
            self._sources = {'pilot': bool(self.pilot.t),
                             'angular_acceleration': bool(self.angular_acceleration.t),
                             'tilt': bool(self.tilt_rate.t)}
            if self._sources['tilt']:
                assert self._dt is not None
                self._tilt = ChannelFilters(self._tfs[3:], self._dt, np.zeros(3))
        src = self._sources
        # Rates on the grid up to the last row the derivatives need.
        last_needed = min(max(stop - 1 + h, w - 1), n_grid - 1)
        while self._omega_from + len(self._omega) <= last_needed:
            k = self._omega_from + len(self._omega)
            self._omega.append(self.imu.at(self._t[k - self._base]))
        poses = np.array(self._pose)
        a_in = np.empty((stop - j, N_CHANNELS))
        s_in = np.empty((stop - j, N_CHANNELS))
        tilt_in = np.empty((stop - j, 3))
        omega_rows = np.array(self._omega)
        for r, k in enumerate(range(j, stop)):
            loc = k - self._base
            t_k = self._t[loc]
            imu = omega_rows[k - self._omega_from]
            omega = imu[3:6]
            if src['pilot']:
                f = self.pilot.at(t_k)
            else:
                if src['angular_acceleration']:
                    omega_dot = self.angular_acceleration.at(t_k)
                else:
                    omega_dot, _ = self._derivatives(omega_rows[:, 3:6], k - self._omega_from,
                                                     self._omega_from, final)
                f = centroid_specific_force(imu[0:3], omega, omega_dot, self._arm)  # eq. 2-9
            a_in[r] = np.concatenate([f, omega])
            rate, acc = self._derivatives(poses, loc, self._base, final)
            s = poses[loc]
            f_cab = cab_specific_force(s, rate, acc, self._p.head_position_m, self._g)
            s_in[r] = np.concatenate([f_cab, body_rates_from_euler_rates(s[3:6], rate[3:6])])
            if self._tilt is not None:
                tilt_in[r] = tilt_body_rates(s[None, :], self.tilt_rate.at(t_k)[None, :])[0]
        assert self._air is not None and self._sim is not None
        out = np.full((stop - j, ROW_WIDTH), np.nan)
        out[:, 0:6] = self._air.run(a_in)
        out[:, 6:12] = self._sim.run(s_in)
        if self._tilt is not None:
            out[:, 12:15] = self._tilt.run(tilt_in)
        stamps = self._ns[j - self._base:stop - self._base]
        times = np.array(self._t[j - self._base:stop - self._base])
        self._done = stop
        self._prune()
        return stamps, times, out

    def _drop_before_imu(self) -> None:
        """Drop leading poses before the imu starts; unwrap from the first one kept."""
        first = self.imu.t[0] - 1e-9
        drop = 0
        while drop < len(self._t) and self._t[drop] < first:
            drop += 1
        if drop:
            del self._ns[:drop]
            del self._t[:drop]
            del self._pose[:drop]
            self._dt = None  # the step is that of the first two poses kept
            shift = self._corrections[drop] if drop < len(self._corrections) else None
            del self._corrections[:drop]
            if shift is not None and np.any(shift != 0.0):  # unwrap from the first kept
                for s, c in zip(self._pose, self._corrections):
                    s[3:6] -= shift
                self._corrections = [c - shift for c in self._corrections]
                self._unwrap = self._unwrap - shift

    def _prune(self) -> None:
        """Keep a differentiation window of rows behind the next one, and their signals."""
        keep_from = max(self._done - self._w, 0)
        drop = keep_from - self._base
        if drop > 0 and len(self._t) > drop:
            del self._ns[:drop]
            del self._t[:drop]
            del self._pose[:drop]
            del self._corrections[:drop]
            self._base += drop
        o_drop = keep_from - self._omega_from
        if o_drop > 0 and len(self._omega) > o_drop:
            del self._omega[:o_drop]
            self._omega_from += o_drop
        if self._t:
            for buf in (self.imu, self.pilot, self.angular_acceleration, self.tilt_rate):
                buf.prune(self._t[0])

    @property
    def sources(self) -> dict[str, Any] | None:
        """Return which airplane and tilt signals the rows use (None before the first)."""
        return None if self._sources is None else dict(self._sources)


__all__ = ['ChannelFilters', 'IncrementalPerception', 'ROW_WIDTH']
