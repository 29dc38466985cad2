# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Array helpers shared by the finding criteria: runs, sliding minimum, lag, units."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DOF_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')


def runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Return [start, stop) index pairs of the True runs of ``mask``."""
    if mask.size == 0:
        return []
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def run_around(mask: BoolArray, index: int) -> tuple[int, int]:
    """Return the [start, stop) run of ``mask`` that contains ``index`` (or just it)."""
    for start, stop in runs(mask):
        if start <= index < stop:
            return start, stop
    return index, index + 1


def fmt(value: float, dof: int) -> str:
    """Return a value of DOF ``dof`` with its unit (angles also in degrees)."""
    if dof >= 3:
        return f'{value:.4f} rad ({math.degrees(value):.2f} deg)'
    return f'{value:.4f} m'


def sliding_min(values: FloatArray, width: int) -> FloatArray:
    """Return ``min(values[i:i + width])`` for i in 0 .. N - width (van Herk, O(N)).

    Empty when ``width`` exceeds N. NaN counts as -inf (a gap breaks a hold).
    """
    v = np.where(np.isfinite(values), values, -np.inf).astype(np.float64)
    n = v.size
    if width < 1 or width > n:
        return np.zeros(0)
    if width == 1:
        return v.copy()
    blocks = -(-n // width)
    padded = np.full(blocks * width, np.inf)
    padded[:n] = v
    grid = padded.reshape(blocks, width)
    prefix = np.minimum.accumulate(grid, axis=1).reshape(-1)
    suffix = np.minimum.accumulate(grid[:, ::-1], axis=1)[:, ::-1].reshape(-1)
    i = np.arange(n - width + 1)
    return np.minimum(suffix[i], prefix[i + width - 1])


class RunTracker:
    """Runs of True in a boolean stream fed in chunks, with global indices and times.

    :meth:`feed` returns, for one chunk, every run that ends in it or is still open at
    its end: ``(start, stop, t_start, t_last)`` with ``start`` / ``stop`` global sample
    indices ([start, stop), ``stop`` None while the run is open), the time of its first
    sample and of its last sample so far. A run open at the end of one chunk continues
    into the next (same ``start``); if the next chunk starts with False it is returned
    closed (``stop`` = that chunk's first index). :meth:`finish` closes the open run.
    """

    def __init__(self) -> None:
        """Start before the first sample."""
        self.n = 0
        self._start: int | None = None
        self._t_start = math.nan
        self._last_t = math.nan

    def feed(self, mask: BoolArray, time_s: FloatArray
             ) -> list[tuple[int, int | None, float, float]]:
        """Return the runs of this chunk (``mask`` (m,), ``time_s`` (m,)), in order."""
        m = int(mask.size)
        if m == 0:
            return []
        offset = self.n
        local = runs(mask)
        out: list[tuple[int, int | None, float, float]] = []
        if self._start is not None:
            if local and local[0][0] == 0:
                _, e = local.pop(0)
                out.append((self._start, offset + e if e < m else None, self._t_start,
                            float(time_s[e - 1])))
                if e >= m:
                    local = []  # the whole chunk continued the run
            else:
                out.append((self._start, offset, self._t_start, self._last_t))
                self._start = None
        if out and out[0][1] is not None:
            self._start = None
        for s, e in local:
            out.append((offset + s, offset + e if e < m else None, float(time_s[s]),
                        float(time_s[e - 1])))
        if out and out[-1][1] is None:
            self._start, self._t_start = out[-1][0], out[-1][2]
        if m:
            self._last_t = float(time_s[-1])
        self.n += m
        return out

    def finish(self) -> tuple[int, int, float, float] | None:
        """Return the run still open at the end, closed, or None."""
        if self._start is None:
            return None
        run = (self._start, self.n, self._t_start, self._last_t)
        self._start = None
        return run


class RunAround:
    """The run of a :class:`RunTracker` stream that holds a chosen sample (the best so far).

    :meth:`choose` names a sample of the current chunk; :meth:`update` with each later
    chunk's runs follows its run to its end, as :func:`run_around` finds it on the whole
    mask: the run that contains the sample, or the sample alone where the mask is False.
    ``start``, ``stop`` (None while open), ``t_start``, ``t_end`` (time of its last
    sample so far).
    """

    def __init__(self) -> None:
        """No sample chosen."""
        self.start = -1
        self.stop: int | None = None
        self.t_start = self.t_end = math.nan

    def choose(self, index: int, t_s: float,
               chunk_runs: list[tuple[int, int | None, float, float]]) -> None:
        """Choose global ``index`` at ``t_s``, a sample of the chunk of ``chunk_runs``."""
        for start, stop, t0, t1 in chunk_runs:
            if start <= index and (stop is None or index < stop):
                self.start, self.stop, self.t_start, self.t_end = start, stop, t0, t1
                return
        self.start, self.stop, self.t_start, self.t_end = index, index + 1, t_s, t_s

    def update(self, chunk_runs: list[tuple[int, int | None, float, float]]) -> None:
        """Follow the chosen sample's run through a later chunk."""
        if self.stop is None:
            for start, stop, _, t1 in chunk_runs:
                if start == self.start:
                    self.stop, self.t_end = stop, t1
                    return

    def close(self, n: int) -> tuple[int, int, float, float]:
        """Return (start, stop, t_start, t_end) once the stream of ``n`` samples ended."""
        return self.start, (n if self.stop is None else self.stop), self.t_start, self.t_end


class SampleLag:
    """The delay (s, 0 .. ``max_lag_s``) that best aligns ``ach`` with ``cmd``, fed in chunks.

    The least mean squared difference of ``ach[i + k]`` and ``cmd[i]`` over their
    overlap, for whole-sample lags ``k = 0 .. K``, ``K = int(max_lag_s / dt)`` (at most
    half the samples), ``dt`` the median sample spacing; the lag is ``k dt``. Only
    samples where both are finite count (as a subsequence). Cross sums are accumulated
    for every lag (:class:`~workspace_limits.running.LaggedProducts`), so memory does not
    grow with the length. ``K`` is bounded when the first samples arrive: twice the lags
    of ``max_lag_s`` at their median spacing (``lag_cap``); a recording whose median
    spacing ends up less than half of that of its start is searched up to that bound.
    """

    START_SAMPLES = 256  # samples held before the lag bound is set

    def __init__(self, max_lag_s: float = 2.0) -> None:
        """Search lags up to ``max_lag_s``."""
        from workspace_limits.running import RunningMedian

        self.max_lag_s = float(max_lag_s)
        self._median = RunningMedian()
        self._held: list[tuple[FloatArray, FloatArray, FloatArray]] = []
        self._n_held = 0
        self._products: object = None
        self._last_t = math.nan
        self.first_t = math.nan
        self.n = 0
        self.lag_cap = 0

    def add(self, time_s: FloatArray, cmd: FloatArray, ach: FloatArray) -> None:
        """Feed the next samples (m,) each; non-finite pairs are left out."""
        ok = np.isfinite(cmd) & np.isfinite(ach)
        t, c, a = time_s[ok], cmd[ok], ach[ok]
        if t.size == 0:
            return
        if self.n == 0:
            self.first_t = float(t[0])
        self._median.add(np.diff(np.concatenate([[self._last_t], t])))
        self._last_t = float(t[-1])
        self.n += t.size
        if self._products is None:
            self._held.append((t, c, a))
            self._n_held += t.size
            if self._n_held >= self.START_SAMPLES:
                self._start()
        else:
            self._feed(c, a)

    def _start(self) -> None:
        from workspace_limits.running import LaggedProducts

        t = np.concatenate([h[0] for h in self._held])
        dt = float(np.median(np.diff(t))) if t.size >= 2 else 0.0
        self.lag_cap = int(2.0 * self.max_lag_s / dt) + 2 if dt > 0.0 else 2
        self.lag_cap = min(self.lag_cap, 1 << 16)
        self._products = LaggedProducts(self.lag_cap)
        held, self._held = self._held, []
        for _, c, a in held:
            self._feed(c, a)

    def _feed(self, c: FloatArray, a: FloatArray) -> None:
        self._products.add(c, a)  # type: ignore[attr-defined]

    def lag_s(self) -> float:
        """Return the best lag, s (0.0 for fewer than 4 samples or no spacing)."""
        if self._products is None:
            self._start()
        n = self.n
        if n < 4 or not self._last_t - self.first_t > 0.0:
            return 0.0
        dt = self._median.median()
        if not dt > 0.0:
            return 0.0
        lp = self._products
        k_max = min(int(self.max_lag_s / dt), n // 2, lp.max_lag)  # type: ignore[attr-defined]
        lags = np.arange(k_max + 1)
        cross = lp.products()[lp.max_lag + 1 + lags]  # type: ignore[attr-defined]
        ends = lp.ends  # type: ignore[attr-defined]
        head_c2 = np.concatenate([[0.0], np.cumsum(ends.head[:, 1] ** 2)])  # sum ach[:k]^2
        tail_c = ends.tail[:, 0]
        tail_c2 = np.concatenate([[0.0], np.cumsum(tail_c[::-1] ** 2)])  # sum cmd[n-k:]^2
        a2 = lp.syy - head_c2[lags]  # type: ignore[attr-defined]
        c2 = lp.sxx - tail_c2[lags]  # type: ignore[attr-defined]
        err = (a2 + c2 - 2.0 * cross) / (n - lags)
        return float(lags[int(np.argmin(err))] * dt)


def best_lag(time_s: FloatArray, cmd: FloatArray, ach: FloatArray,
             max_lag_s: float = 2.0) -> float:
    """Return the delay (s, 0 .. ``max_lag_s``) that best aligns ``ach`` with ``cmd``.

    :class:`SampleLag` over the whole arrays (N,).
    """
    lag = SampleLag(max_lag_s)
    lag.add(np.asarray(time_s, dtype=np.float64), np.asarray(cmd, dtype=np.float64),
            np.asarray(ach, dtype=np.float64))
    return lag.lag_s()
