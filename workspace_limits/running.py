# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Running statistics for a recording read in chunks, in memory bounded by the chunk (3.4.2).

The report reads a recording chunk by chunk (:mod:`workspace_limits.io.stream`); what it
computes over the whole recording is accumulated here in memory that does not grow
with the length:

- :class:`RunningMedian`: the median of every value fed, exact (values counted, as
  many entries as distinct values) up to ``max_distinct`` distinct values; beyond, the
  values are grouped by their leading mantissa bits, so the median is then within a
  relative ``2**-bits`` (``error_bound``); the time line's median step, the rate;
- :class:`Envelope`: a min/max envelope per bucket of consecutive samples for the
  figures: buckets double in size as the recording grows (between ``columns`` and
  ``2 columns`` of them), every extreme is kept; short inputs are kept as they are;
- :class:`HeadTail`: the first and last ``size`` rows of a stream;
- :class:`LaggedProducts`: sums of ``x[i] y[i + m]`` for every lag ``m`` in a bounded
  range, the cross-correlation at those lags accumulated exactly (up to the order of
  summation), with the rows' sums, sums of squares and ends for the overlaps of each
  lag.

No ROS, no plotting. Array code; a chunk is processed with a few numpy calls.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class RunningMedian:
    """The median of a stream of floats (``np.median`` of everything fed).

    Exact while at most ``max_distinct`` distinct values have been seen: a count per
    value. Beyond, values are grouped by keeping the leading ``bits`` bits of their
    mantissa (fewer each time the groups pass ``max_distinct`` again), and the median
    is the middle group's smallest member: within a relative ``error_bound`` of the
    exact one. NaN values are ignored.
    """

    def __init__(self, max_distinct: int = 1 << 18) -> None:
        """Start empty; at most ``max_distinct`` counts are held."""
        self.max_distinct = int(max_distinct)
        self.values = np.zeros(0)
        self.counts = np.zeros(0, dtype=np.int64)
        self.bits = 52  # mantissa bits kept: 52 = exact
        self.n = 0

    @property
    def exact(self) -> bool:
        """Return True while no value has been grouped (the median is np.median's)."""
        return self.bits == 52

    @property
    def error_bound(self) -> float:
        """Return the bound of the median's relative error (0 while exact)."""
        return 0.0 if self.exact else 2.0 ** -self.bits

    def _group(self, v: FloatArray) -> FloatArray:
        if self.exact:
            return v
        mant, exp = np.frexp(v)
        scale = 2.0 ** (self.bits + 1)
        return np.ldexp(np.floor(mant * scale) / scale, exp)

    def add(self, values: ArrayLike) -> None:
        """Count ``values`` (any shape; NaN ignored)."""
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        v = v[~np.isnan(v)]
        if v.size == 0:
            return
        self.n += int(v.size)
        u, c = np.unique(self._group(v), return_counts=True)
        self._merge(u, c)
        while self.values.size > self.max_distinct and self.bits > 8:
            self.bits = max(8, self.bits - 8)
            self._merge(self._group(self.values), self.counts, replace=True)

    def _merge(self, u: FloatArray, c: IntArray, replace: bool = False) -> None:
        if replace:
            both_v, both_c = u, c
        elif self.values.size == 0:
            self.values, self.counts = u, c.astype(np.int64)
            return
        else:
            both_v = np.concatenate([self.values, u])
            both_c = np.concatenate([self.counts, c])
        keys, inverse = np.unique(both_v, return_inverse=True)
        self.values = keys
        self.counts = np.bincount(inverse, weights=both_c, minlength=keys.size).astype(np.int64)

    def _at(self, rank: int) -> float:
        """Return the value of 0-based ``rank`` in sorted order."""
        cum = np.cumsum(self.counts)
        return float(self.values[int(np.searchsorted(cum, rank, side='right'))])

    def median(self) -> float:
        """Return the middle value (NaN when nothing was fed), as numpy does when exact."""
        if self.n == 0:
            return math.nan
        if self.n % 2:
            return self._at(self.n // 2)
        a, b = self._at(self.n // 2 - 1), self._at(self.n // 2)
        return float(np.mean(np.array([a, b])))

    def count_above(self, limit: float) -> tuple[int, float]:
        """Return (how many values are > ``limit``, their sum): exact while exact."""
        sel = self.values > limit
        return int(np.sum(self.counts[sel])), float(np.sum(self.values[sel] * self.counts[sel]))

    def minimum(self) -> float:
        """Return the smallest value (of its group once grouped), NaN when empty."""
        return float(self.values[0]) if self.values.size else math.nan

    def maximum(self) -> float:
        """Return the largest value (of its group once grouped), NaN when empty."""
        return float(self.values[-1]) if self.values.size else math.nan


class Envelope:
    """A min/max envelope of a stream of samples, for figures (every extreme kept).

    Samples (time, values (k,)) are fed in time order. Up to ``2 columns`` samples are
    kept as they are; beyond, consecutive samples are grouped into buckets of equal
    count (2, 4, 8, ... samples: the size doubles whenever there would be more than
    ``2 columns`` buckets), each keeping its NaN-ignoring minimum and maximum and the
    times of its first and last sample. :meth:`result` returns what
    :func:`workspace_limits.report.figures.envelope` returns for whole arrays: the
    samples themselves, or per bucket its minimum and maximum at its centre time.
    """

    def __init__(self, width: int, columns: int = 750) -> None:
        """Start empty for samples of ``width`` values, ``columns`` to ``2 columns`` buckets."""
        self.width = int(width)
        self.columns = int(columns)
        cap = 2 * self.columns
        self._raw_t = np.empty(cap)
        self._raw_v = np.empty((cap, self.width))
        self._n_raw = 0
        self.size = 1  # samples per bucket; 1: raw samples
        self._t0 = np.empty(cap + 1)
        self._t1 = np.empty(cap + 1)
        self._lo = np.empty((cap + 1, self.width))
        self._hi = np.empty((cap + 1, self.width))
        self._nb = 0  # complete buckets
        self._fill = 0  # samples in the partial bucket at index _nb
        self.n = 0

    def add(self, time_s: ArrayLike, values: ArrayLike) -> None:
        """Feed samples ``time_s`` (m,), ``values`` (m, width) or (m,)."""
        t = np.asarray(time_s, dtype=np.float64).reshape(-1)
        v = np.asarray(values, dtype=np.float64).reshape(t.size, self.width)
        if t.size == 0:
            return
        self.n += t.size
        if self.size == 1:
            room = 2 * self.columns - self._n_raw
            take = min(room, t.size)
            self._raw_t[self._n_raw:self._n_raw + take] = t[:take]
            self._raw_v[self._n_raw:self._n_raw + take] = v[:take]
            self._n_raw += take
            t, v = t[take:], v[take:]
            if t.size == 0:
                return
            self._to_buckets()
        self._add_buckets(t, v)

    def _to_buckets(self) -> None:
        """Turn the raw samples (2 columns of them) into buckets of 2."""
        self.size = 2
        t = self._raw_t[:self._n_raw]
        v = self._raw_v[:self._n_raw]
        self._nb = 0
        self._fill = 0
        self._add_buckets(t.copy(), v.copy())

    def _add_buckets(self, t: FloatArray, v: FloatArray) -> None:
        with np.errstate(invalid='ignore'):
            while t.size:
                if self._fill:  # complete the partial bucket first
                    take = min(self.size - self._fill, t.size)
                    b = self._nb
                    self._lo[b] = np.fmin(self._lo[b], np.fmin.reduce(v[:take], axis=0))
                    self._hi[b] = np.fmax(self._hi[b], np.fmax.reduce(v[:take], axis=0))
                    self._t1[b] = t[take - 1]
                    self._fill += take
                    t, v = t[take:], v[take:]
                    if self._fill == self.size:
                        self._nb += 1
                        self._fill = 0
                        self._maybe_merge()
                    continue
                room = 2 * self.columns - self._nb  # buckets before the next merge
                whole = min(t.size // self.size, room)
                if whole:
                    m = whole * self.size
                    b = self._nb
                    starts = np.arange(0, m, self.size)
                    self._lo[b:b + whole] = np.fmin.reduceat(v[:m], starts, axis=0)
                    self._hi[b:b + whole] = np.fmax.reduceat(v[:m], starts, axis=0)
                    self._t0[b:b + whole] = t[starts]
                    self._t1[b:b + whole] = t[starts + self.size - 1]
                    self._nb += whole
                    t, v = t[m:], v[m:]
                    self._maybe_merge()
                    continue
                # fewer than one bucket left: start the partial bucket
                b = self._nb
                self._lo[b] = np.fmin.reduce(v, axis=0)
                self._hi[b] = np.fmax.reduce(v, axis=0)
                self._t0[b] = t[0]
                self._t1[b] = t[-1]
                self._fill = t.size
                t, v = t[:0], v[:0]

    def _maybe_merge(self) -> None:
        if self._nb < 2 * self.columns:
            return
        half = self._nb // 2
        with np.errstate(invalid='ignore'):
            self._lo[:half] = np.fmin(self._lo[0:2 * half:2], self._lo[1:2 * half:2])
            self._hi[:half] = np.fmax(self._hi[0:2 * half:2], self._hi[1:2 * half:2])
        self._t0[:half] = self._t0[0:2 * half:2]
        self._t1[:half] = self._t1[1:2 * half:2]
        self._nb = half
        self.size *= 2

    def result(self) -> tuple[FloatArray, FloatArray]:
        """Return (t (M,), v (M, width)): raw samples, or min and max per bucket.

        A bucket contributes its minimum and its maximum, both at the centre of its
        first and last sample times.
        """
        if self.size == 1:
            return self._raw_t[:self._n_raw].copy(), self._raw_v[:self._n_raw].copy()
        nb = self._nb + (1 if self._fill else 0)
        centre = 0.5 * (self._t0[:nb] + self._t1[:nb])
        t_out = np.repeat(centre, 2)
        v_out = np.empty((2 * nb, self.width))
        v_out[0::2] = self._lo[:nb]
        v_out[1::2] = self._hi[:nb]
        return t_out, v_out

    def extremes(self) -> tuple[FloatArray, FloatArray]:
        """Return the NaN-ignoring (min (width,), max (width,)) of everything fed."""
        _, v = self.result()
        with np.errstate(invalid='ignore'):
            return (np.fmin.reduce(v, axis=0, initial=np.nan),
                    np.fmax.reduce(v, axis=0, initial=np.nan))


class HeadTail:
    """The first and the last ``size`` rows (width ``width``) of a stream of rows."""

    def __init__(self, size: int, width: int = 1) -> None:
        """Hold at most ``size`` first and ``size`` last rows."""
        self.size = int(size)
        self.head = np.zeros((0, width))
        self.tail = np.zeros((0, width))
        self.n = 0

    def add(self, rows: ArrayLike) -> None:
        """Feed rows (m, width)."""
        r = np.asarray(rows, dtype=np.float64).reshape(-1, self.head.shape[1])
        if self.head.shape[0] < self.size:
            self.head = np.concatenate([self.head, r[:self.size - self.head.shape[0]]])
        self.tail = np.concatenate([self.tail, r])[-self.size:] if self.size else self.tail
        self.n += r.shape[0]


class LaggedProducts:
    """Sums of ``x[i] * y[i + m]`` over every valid i, for lags ``-max_lag <= m <= max_lag``.

    ``x`` and ``y`` are two streams of the same length, fed together in chunks. Held:
    the last ``max_lag`` samples of each, so a chunk adds its products with the
    samples before it; :meth:`products` returns ``P[m + max_lag]`` (2 max_lag + 1,) =
    ``sum over i in [max(0, -m), min(n, n - m)) of x[i] y[i + m]``. Also the first and
    last ``max_lag + 2`` samples (:class:`HeadTail`), the totals and totals of squares,
    and ``sum y[j] y[j + 1]``, so sums over any overlap of a lag can be formed.
    """

    def __init__(self, max_lag: int) -> None:
        """Accumulate lags up to ``max_lag`` (>= 0) samples either way."""
        self.max_lag = int(max_lag)
        k = self.max_lag
        self._hx = np.zeros(k + 1)  # history, zero-padded at the start
        self._hy = np.zeros(k + 1)
        self._pos = np.zeros(k + 2)  # m = 0 .. k + 1
        self._neg = np.zeros(k + 2)  # m = -1 .. -(k + 1) at index 1 .. k + 1
        self.ends = HeadTail(k + 2, 2)
        self.n = 0
        self.sx = self.sy = self.sxx = self.syy = self.syy1 = 0.0

    def add(self, x: ArrayLike, y: ArrayLike) -> None:
        """Feed the next samples of both streams, (c,) each."""
        xc = np.asarray(x, dtype=np.float64).reshape(-1)
        yc = np.asarray(y, dtype=np.float64).reshape(-1)
        if xc.size == 0:
            return
        k = self.max_lag
        ext_x = np.concatenate([self._hx, xc])
        ext_y = np.concatenate([self._hy, yc])
        # valid correlation: r[s] = sum_l ext[s + l] chunk[l], s = 0 .. k + 1; lag = k + 1 - s
        rp = _correlate(ext_x, yc)  # pairs (x[j - m], y[j]), m = k + 1 - s
        rn = _correlate(ext_y, xc)  # pairs (x[j], y[j - q]), q = k + 1 - s
        self._pos += rp[::-1]
        self._neg += rn[::-1]
        self.syy1 += float(np.dot(ext_y[k:k + yc.size], yc))  # pairs (y[j - 1], y[j])
        self.sx += float(np.sum(xc))
        self.sy += float(np.sum(yc))
        self.sxx += float(np.dot(xc, xc))
        self.syy += float(np.dot(yc, yc))
        self.ends.add(np.stack([xc, yc], axis=1))
        self._hx = ext_x[-(k + 1):]
        self._hy = ext_y[-(k + 1):]
        self.n += xc.size

    def products(self) -> FloatArray:
        """Return ``P`` (2 max_lag + 3,) for m = -(max_lag + 1) .. max_lag + 1."""
        return np.concatenate([self._neg[1:][::-1], self._pos])


def _correlate(ext: FloatArray, chunk: FloatArray) -> FloatArray:
    """Return r[s] = sum_l ext[s + l] chunk[l] for s = 0 .. len(ext) - len(chunk).

    ``ext`` is the chunk preceded by ``h`` history samples: h + 1 sums. Direct sums for
    few lags, FFT products for many (the sums then carry the FFT's rounding, about
    1e-16 of the norms' product).
    """
    h = ext.size - chunk.size
    if h < 0:
        return np.zeros(0)
    if h <= 128 or chunk.size <= 64:
        return np.correlate(ext, chunk, mode='valid')
    # Circular correlation of this size has no wrap-around in the h + 1 sums kept.
    size = 1 << int(math.ceil(math.log2(ext.size)))
    spec = np.fft.rfft(ext, size) * np.conj(np.fft.rfft(chunk, size))
    return np.fft.irfft(spec, size)[:h + 1]
