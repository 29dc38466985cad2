# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The perception criteria over rows fed block by block (the streaming report, seed 4.1).

:class:`RunningComparison` takes both pilots' perceived rows in time order (blocks of
any size, :class:`motion_cueing.perception.chunked.ChunkedPerception`) and returns what
:func:`~workspace_limits.criteria.perception.channel_metrics` and
:func:`~workspace_limits.criteria.perception.perception_findings` return for the whole
comparison. Held per channel, nothing that grows with the length:

- sums for the RMS and the time over threshold, the peaks and their times;
- means, sums of squared deviations and the co-moment, merged block by block (Chan's
  pairwise update), for the correlation and the "constant signal" test;
- :class:`~workspace_limits.running.LaggedProducts` of the two signals (less their first
  value) for the lag search over +-``lag_search_s`` and the fractional refinement's six
  sums at the best lag;
- per finding kind, the open run (start, length, peaks, the tilt count of its first
  ``min_duration_s``) and the first ``MAX_FINDINGS_PER_CHANNEL`` runs, a count of the
  rest and the span they cover; the first and last felt airplane sample (cue lag).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from motion_cueing.perception.vestibular import CHANNEL_UNITS, CHANNELS, rest_level, thresholds
from workspace_limits.criteria.perception import (cue_lag_entry, cue_masks, fractional_from_sums,
                                                  MAX_FINDINGS_PER_CHANNEL, more_runs_entry,
                                                  PERCEPTION_FINDING_KINDS, run_entry,
                                                  SAMPLE_KINDS, TILT_CHANNELS)
from workspace_limits.running import LaggedProducts

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_TILT_K = tuple(CHANNELS.index(c) for c in TILT_CHANNELS)
_FRACTIONS = np.linspace(0.0, 1.0, 1001)


class _Kept:
    """The runs of one kind on one channel: the first ``cap`` in full, then a count."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.runs: list[tuple[Any, ...]] = []
        self.more = 0
        self.more_t_s = math.nan
        self.last_end_s = math.nan

    def add(self, run: tuple[Any, ...]) -> None:
        if len(self.runs) < self.cap:
            self.runs.append(run)
        else:
            if self.more == 0:
                self.more_t_s = run[0]
            self.more += 1
        self.last_end_s = run[1]


class _Run:
    """A run of one mask on one channel that may continue into the next block."""

    __slots__ = ('t_s', 'end_s', 'length', 'tilt', 's_abs', 's_val', 's_t', 'a_abs', 'a_val',
                 'a_t')

    def __init__(self, t_s: float) -> None:
        self.t_s = t_s
        self.end_s = t_s
        self.length = 0
        self.tilt = 0  # tilt samples among the first min_duration_s (p, q with tilt)
        self.s_abs = self.a_abs = -math.inf
        self.s_val = self.s_t = self.a_val = self.a_t = math.nan


def _segments(mask: BoolArray) -> tuple[list[int], list[int]]:
    """Return the [start, stop) of the True runs of ``mask`` (a run may touch either end)."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()


class _Tracker:
    """The runs of one mask on one channel, fed block by block.

    ``split``: the mask is the felt-but-unexplained rotation of p or q (tilt or
    spurious), its kind decided by the tilt count of its first ``n0`` samples, as
    :func:`~workspace_limits.criteria.perception._masks` does.
    """

    def __init__(self, kind: str, k: int, n0: int, kept: dict[str, _Kept],
                 split: bool = False) -> None:
        self.kind, self.k, self.n0, self.kept, self.split = kind, k, n0, kept, split
        self.open: _Run | None = None

    def add(self, t: FloatArray, mask: BoolArray, s_cue: FloatArray, a_cue: FloatArray,
            tilt: BoolArray | None) -> None:
        starts, stops = _segments(mask)
        n = mask.size
        if self.open is not None and (not starts or starts[0] != 0):
            run, self.open = self.open, None  # the block starts outside it: it has ended
            self._close(run)
        for i, j in zip(starts, stops):
            run = self.open if (i == 0 and self.open is not None) else _Run(float(t[i]))
            before = run.length
            run.length += j - i
            run.end_s = float(t[j - 1])
            if self.split and tilt is not None and before < self.n0:
                run.tilt += int(np.count_nonzero(tilt[i:min(j, i + self.n0 - before)]))
            if run.length >= self.n0 or j == n:  # may be reported: its peaks count
                seg_s, seg_a = np.abs(s_cue[i:j]), np.abs(a_cue[i:j])
                m_s, m_a = int(np.argmax(seg_s)), int(np.argmax(seg_a))
                if seg_s[m_s] > run.s_abs:
                    run.s_abs, run.s_val, run.s_t = seg_s[m_s], s_cue[i + m_s], t[i + m_s]
                if seg_a[m_a] > run.a_abs:
                    run.a_abs, run.a_val, run.a_t = seg_a[m_a], a_cue[i + m_a], t[i + m_a]
            if j == n:
                self.open = run
            else:
                self.open = None
                self._close(run)

    def finish(self) -> None:
        if self.open is not None:
            run, self.open = self.open, None
            self._close(run)

    def _close(self, run: _Run) -> None:
        if run.length < self.n0:
            return
        kind = self.kind
        if self.split:
            kind = 'tilt_perceived' if 2 * run.tilt >= self.n0 else 'spurious_cue'
        self.kept[kind].add((run.t_s, run.end_s, run.length, float(run.s_val), float(run.s_t),
                             float(run.a_val), float(run.a_t)))


class RunningComparison:
    """The perception metrics and findings of rows fed in time order (module docstring).

    ``dt_s``: the grid step (the comparison's ``dt_s``); ``tilt``: the rows carry the
    tilt coordination's perceived rotation (``simulator_tilt``).
    """

    def __init__(self, p: Any, gravity_mps2: float, dt_s: float, tilt: bool) -> None:
        """Start before the first row; ``p``: the PerceptionParams."""
        self.rest = rest_level(gravity_mps2)
        self.threshold = thresholds(p)
        self.dt = float(dt_s)
        self.lag_search_s = float(p.lag_search_s)
        self.cue_lag_max_s = float(p.cue_lag_max_s)
        self.cue_lag_min_correlation = float(p.cue_lag_min_correlation)
        self.tilt = bool(tilt)
        dt = self.dt
        self.n0 = 1 if dt <= 0.0 else max(1, math.ceil((float(p.min_duration_s) - 1e-9) / dt))
        c = len(CHANNELS)
        self.n = 0
        self.mean = np.zeros((2, c))  # airplane, simulator
        self.m2 = np.zeros((2, c))
        self.co = np.zeros(c)
        self.max_abs = np.zeros((2, c))
        self.sq = np.zeros(c)
        self.peak = np.full(c, -np.inf)
        self.peak_t = np.full(c, math.nan)
        self.over = np.zeros(c, dtype=np.int64)
        self.cue_peak = np.full((2, c), -np.inf)
        self.felt = np.full((2, c), math.nan)  # first, last felt airplane time
        self.lag_max = int(self.lag_search_s / dt) if dt > 0.0 else 0
        self.lags = [LaggedProducts(self.lag_max) for _ in CHANNELS]
        self.ref: FloatArray | None = None
        self.kept = {kind: [_Kept(MAX_FINDINGS_PER_CHANNEL) for _ in CHANNELS]
                     for kind in SAMPLE_KINDS}
        self.trackers: list[_Tracker] = []
        for k, name in enumerate(CHANNELS):
            per = {kind: self.kept[kind][k] for kind in SAMPLE_KINDS}
            self.trackers.append(_Tracker('false_cue', k, self.n0, per))
            self.trackers.append(_Tracker('missing_cue', k, self.n0, per))
            split = self.tilt and name in TILT_CHANNELS
            self.trackers.append(_Tracker('spurious_cue', k, self.n0, per, split=split))

    def add(self, t: FloatArray, airplane: FloatArray, simulator: FloatArray,
            simulator_tilt: FloatArray | None = None) -> None:
        """Feed rows: times (m,), perceived channels (m, 6) each, tilt rotation (m, 3)."""
        m = t.size
        if m == 0:
            return
        a, s = airplane, simulator
        if self.ref is None:
            self.ref = np.stack([a[0], s[0]])
        # Chan's update of the means, squared deviations and co-moment.
        both = np.stack([a, s])  # (2, m, 6)
        mean_b = both.mean(axis=1)
        dev = both - mean_b[:, None, :]
        m2_b = np.einsum('imk,imk->ik', dev, dev)
        co_b = np.einsum('mk,mk->k', dev[0], dev[1])
        n1, n = self.n, self.n + m
        delta = mean_b - self.mean
        self.mean = self.mean + delta * (m / n)
        self.m2 = self.m2 + m2_b + delta * delta * (n1 * m / n)
        self.co = self.co + co_b + delta[0] * delta[1] * (n1 * m / n)
        self.n = n
        self.max_abs = np.maximum(self.max_abs, np.max(np.abs(both), axis=1))
        d = s - a
        self.sq += np.einsum('mk,mk->k', d, d)
        ad = np.abs(d)
        j = np.argmax(ad, axis=0)
        best = ad[j, np.arange(6)]
        better = best > self.peak
        self.peak = np.where(better, best, self.peak)
        self.peak_t = np.where(better, t[j], self.peak_t)
        th = self.threshold
        self.over += np.count_nonzero(ad > th, axis=0)
        a_cue, s_cue = a - self.rest, s - self.rest
        self.cue_peak = np.maximum(self.cue_peak, np.stack([np.max(np.abs(a_cue), axis=0),
                                                            np.max(np.abs(s_cue), axis=0)]))
        felt = np.abs(a_cue) > th
        for k in range(6):
            idx = np.flatnonzero(felt[:, k])
            if idx.size:
                if math.isnan(self.felt[0, k]):
                    self.felt[0, k] = t[idx[0]]
                self.felt[1, k] = t[idx[-1]]
            self.lags[k].add(a[:, k] - self.ref[0, k], s[:, k] - self.ref[1, k])
        tilt = simulator_tilt if self.tilt else None
        masks = cue_masks(a_cue, s_cue, th, tilt)
        unfelt = masks['spurious_cue'] | masks['tilt_perceived']
        for tr in self.trackers:
            k = tr.k
            if tr.kind == 'spurious_cue':
                mask = unfelt[:, k] if tr.split else masks['spurious_cue'][:, k]
            else:
                mask = masks[tr.kind][:, k]
            tr.add(t, mask, s_cue[:, k], a_cue[:, k],
                   masks['tilt_perceived'][:, k] if tr.split else None)

    # --------------------------------------------------------------- results

    def _flat(self, side: int, k: int) -> bool:
        std = math.sqrt(max(float(self.m2[side, k]), 0.0) / self.n)
        return std <= 1e-9 * max(1.0, float(self.max_abs[side, k]))

    def _correlation(self, k: int) -> float:
        if self.n < 2 or self._flat(0, k) or self._flat(1, k):
            return math.nan
        return float(self.co[k] / math.sqrt(float(self.m2[0, k]) * float(self.m2[1, k])))

    def metrics(self) -> dict[str, dict[str, Any]]:
        """Return what :func:`channel_metrics` returns for the rows fed."""
        out: dict[str, dict[str, Any]] = {}
        n = self.n
        for k, name in enumerate(CHANNELS):
            corr = self._correlation(k)
            lag, lag_corr = lag_from_products(self.lags[k], self.dt, self.lag_search_s,
                                              math.isnan(corr))
            out[name] = {
                'unit': CHANNEL_UNITS[k],
                'threshold': float(self.threshold[k]),
                'rms_error': float(np.sqrt(self.sq[k] / n)) if n else math.nan,
                'peak_error': float(self.peak[k]) if n else math.nan,
                'peak_error_t_s': float(self.peak_t[k]) if n else math.nan,
                'correlation': corr,
                'lag_s': lag,
                'lag_correlation': lag_corr,
                'fraction_over_threshold': float(self.over[k]) / n if n else math.nan,
                'airplane_peak': float(self.cue_peak[0, k]),
                'simulator_peak': float(self.cue_peak[1, k]),
            }
        return out

    def findings(self, metrics: dict[str, dict[str, Any]] | None = None
                 ) -> list[dict[str, Any]]:
        """Return what :func:`perception_findings` returns for the rows fed."""
        for tr in self.trackers:
            tr.finish()
        metrics = metrics or self.metrics()
        found: list[dict[str, Any]] = []
        for kind in SAMPLE_KINDS:
            for k, name in enumerate(CHANNELS):
                if kind == 'tilt_perceived' and name not in TILT_CHANNELS:
                    continue
                kept = self.kept[kind][k]
                for t0, t1, length, s_val, s_t, a_val, a_t in kept.runs:
                    found.append(run_entry(kind, k, t0, t1, length, self.dt,
                                           self.threshold[k], s_val, s_t, a_val, a_t))
                if kept.more:
                    found.append(more_runs_entry(kind, name, kept.more_t_s, kept.last_end_s,
                                                 kept.more))
        found.sort(key=lambda f: (PERCEPTION_FINDING_KINDS.index(f['kind']), f['t_s']))
        for k, name in enumerate(CHANNELS):
            m = metrics[name]
            lag, corr = m['lag_s'], m['lag_correlation']
            if math.isnan(self.felt[0, k]) or math.isnan(lag) or math.isnan(corr):
                continue
            if lag <= self.cue_lag_max_s or corr < self.cue_lag_min_correlation:
                continue
            found.append(cue_lag_entry(name, lag, corr, m['correlation'],
                                       float(self.felt[0, k]), float(self.felt[1, k]),
                                       self.cue_lag_max_s))
        found.sort(key=lambda f: (PERCEPTION_FINDING_KINDS.index(f['kind']), f['t_s']))
        return found


def lag_from_products(lp: LaggedProducts, dt_s: float, max_lag_s: float, constant: bool
                      ) -> tuple[float, float]:
    """Return :func:`~workspace_limits.criteria.perception.lag_and_correlation` from sums.

    ``lp``: the lagged products of x (airplane) and y (simulator), each less a constant
    (the correlation does not see it); ``constant``: either signal is constant (NaN).
    """
    n = lp.n
    if n < 4 or not dt_s > 0.0 or constant:
        return math.nan, math.nan
    k_max = min(int(max_lag_s / dt_s), n - 3, lp.max_lag)
    head, tail = lp.ends.head, lp.ends.tail
    z1 = np.zeros(1)
    first = [np.concatenate([z1, np.cumsum(head[:, c])]) for c in (0, 1)]
    last = [np.concatenate([z1, np.cumsum(tail[::-1, c])]) for c in (0, 1)]
    first2 = [np.concatenate([z1, np.cumsum(head[:, c] ** 2)]) for c in (0, 1)]
    last2 = [np.concatenate([z1, np.cumsum(tail[::-1, c] ** 2)]) for c in (0, 1)]
    hy, ty = head[:, 1], tail[::-1, 1]
    first_pairs = np.concatenate([z1, np.cumsum(hy[:-1] * hy[1:])])
    last_pairs = np.concatenate([z1, np.cumsum(ty[:-1] * ty[1:])])
    products = lp.products()
    off = lp.max_lag + 1

    def part(c: int, lo: int, hi: int, squares: bool = False) -> float:
        """Sum over [lo, hi) of column c (0 x, 1 y), or of its squares."""
        tot = (lp.sxx if c == 0 else lp.syy) if squares else (lp.sx if c == 0 else lp.sy)
        f, la = (first2, last2) if squares else (first, last)
        return float(tot - f[c][lo] - la[c][n - hi])

    sx, sy = lp.sx, lp.sy
    mx, my = sx / n, sy / n
    lags = np.arange(-k_max, k_max + 1)
    xc = np.empty(lags.size)
    for idx, m in enumerate(lags.tolist()):
        if m >= 0:
            s_x, s_y = part(0, 0, n - m), part(1, m, n)
        else:
            s_x, s_y = part(0, -m, n), part(1, 0, n + m)
        xc[idx] = products[m + off] - my * s_x - mx * s_y + (n - abs(m)) * mx * my
    k = int(lags[int(np.argmax(xc))])
    best, shift = -np.inf, float(k)
    for m in (k - 1, k):
        if m < -k_max or m + 1 > k_max:
            continue
        lo, hi = max(0, -m), min(n, n - m - 1)
        length = hi - lo
        if length < 3:
            c = np.full(_FRACTIONS.size, -np.inf)
        else:
            s_x, s_xx = part(0, lo, hi), part(0, lo, hi, True)
            s_u, s_uu = part(1, lo + m, hi + m), part(1, lo + m, hi + m, True)
            s_v, s_vv = part(1, lo + m + 1, hi + m + 1), part(1, lo + m + 1, hi + m + 1, True)
            xu = float(products[m + off])
            if m >= 0:  # [lo, hi) ends one before the lag's overlap
                xu -= float(tail[-(m + 1), 0] * tail[-1, 1])
            xv = float(products[m + 1 + off])
            if m < 0:  # [lo, hi) starts one after the next lag's overlap
                xv -= float(head[-m - 1, 0] * head[0, 1])
            uv = float(lp.syy1 - first_pairs[lo + m] - last_pairs[n - 1 - hi - m])
            c = fractional_from_sums(s_xx - s_x * s_x / length, xu - s_x * s_u / length,
                                     xv - s_x * s_v / length, s_uu - s_u * s_u / length,
                                     s_vv - s_v * s_v / length, uv - s_u * s_v / length,
                                     _FRACTIONS)
        i = int(np.argmax(c))
        if c[i] > best:
            best, shift = float(c[i]), m + float(_FRACTIONS[i])
    if k_max >= 1 and abs(shift) >= k_max - 1e-3:
        return math.nan, math.nan
    return shift * dt_s, (best if math.isfinite(best) else math.nan)
