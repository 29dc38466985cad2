# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Perception criteria: airplane pilot against simulator pilot, per channel (seed 4.1).

Pure functions over a :class:`PerceptionComparison` (both pilots' perceived signals on
one uniform time grid, from :func:`motion_cueing.perception.vestibular.perceived_pair`):

- metrics per channel of the difference d = simulator - airplane: RMS, peak,
  correlation, the lag that maximises the correlation and the correlation at that
  lag, the fraction of time |d| is above the channel's perception threshold;
- the findings evaluators name, each a list of finding dicts shaped like the report's
  others (``kind``, ``dof`` = channel, ``t_s``, ``t_end_s``, figures, one-line
  ``message``):

  - ``false_cue``: both pilots feel a cue (above threshold), in opposite directions;
  - ``spurious_cue``: the simulator pilot feels a cue the airplane pilot does not
    feel at all (the airplane's below threshold, whatever its sign), and on p and q
    the tilt coordination does not explain it;
  - ``missing_cue``: the airplane's above threshold, the simulator's below;
  - ``tilt_perceived`` (p, q): the cab's rotation felt by the canals above threshold
    while the airplane's is below, *and* the tilt coordination's own rotation (the
    washout's tilt rate through the same canal model, ``simulator_tilt``) is felt in
    the same direction: the tilt coordination is noticed. Without the tilt rate such
    a rotation is a ``spurious_cue``;
  - ``cue_lag``: the simulator's cue lags the airplane's by more than ``cue_lag_max_s``
    and the two correlate (at that lag) at least ``cue_lag_min_correlation``.

"Cue" is the perceived signal minus the 1 g rest (f_z + g for the vertical channel).
"Felt" is strictly above the threshold (a cue at the threshold is not felt).
:func:`cue_states` classifies single samples the same way, for the live node, and
:func:`finding_mask` gives the samples the findings cover (the tuner's penalties).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from motion_cueing.perception.vestibular import CHANNEL_UNITS, CHANNELS

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

PERCEPTION_FINDING_KINDS = ('false_cue', 'spurious_cue', 'missing_cue', 'tilt_perceived',
                            'cue_lag')
#: The kinds of single samples (every kind but ``cue_lag``, which needs a whole record).
SAMPLE_KINDS = ('false_cue', 'spurious_cue', 'missing_cue', 'tilt_perceived')
TILT_CHANNELS = ('p', 'q')
MAX_FINDINGS_PER_CHANNEL = 10


@dataclass(frozen=True)
class PerceptionComparison:
    """Both pilots' perceived signals and the comparison settings.

    ``time_s`` (N,) uniform; ``airplane``, ``simulator`` (N, 6) perceived channels
    (:data:`~motion_cueing.perception.vestibular.CHANNELS`); ``rest`` (6,) the 1 g rest;
    ``threshold`` (6,) perception thresholds (m/s^2, rad/s); ``simulator_tilt`` (N, 3)
    or None: the simulator pilot's perceived rotation (p, q, r, rad/s) of the tilt
    coordination alone (the washout's tilt rate through the canal model), None when the
    recording does not say which rotation is tilt.
    """

    time_s: FloatArray
    airplane: FloatArray
    simulator: FloatArray
    rest: FloatArray
    threshold: FloatArray
    lag_search_s: float = 2.0
    cue_lag_max_s: float = 0.3
    cue_lag_min_correlation: float = 0.5
    min_duration_s: float = 0.2
    simulator_tilt: FloatArray | None = None

    @property
    def airplane_cue(self) -> FloatArray:
        """Return the airplane pilot's perceived change from the 1 g rest, (N, 6)."""
        return self.airplane - self.rest

    @property
    def simulator_cue(self) -> FloatArray:
        """Return the simulator pilot's perceived change from the 1 g rest, (N, 6)."""
        return self.simulator - self.rest

    @property
    def dt_s(self) -> float:
        """Return the grid step, s."""
        return float(self.time_s[1] - self.time_s[0]) if self.time_s.size > 1 else 0.0


def comparison_of(pair: Any, p: Any) -> PerceptionComparison:
    """Return the comparison of a :class:`~motion_cueing.perception.vestibular.PerceivedPair`.

    ``p``: the :class:`~motion_cueing.model.params.PerceptionParams` (thresholds, lag search,
    cue-lag bounds, shortest finding).
    """
    from motion_cueing.perception.vestibular import thresholds

    return PerceptionComparison(time_s=pair.time_s, airplane=pair.airplane,
                                simulator=pair.simulator, rest=pair.rest,
                                threshold=thresholds(p), lag_search_s=p.lag_search_s,
                                cue_lag_max_s=p.cue_lag_max_s,
                                cue_lag_min_correlation=p.cue_lag_min_correlation,
                                min_duration_s=p.min_duration_s,
                                simulator_tilt=getattr(pair, 'simulator_tilt', None))


# ----------------------------------------------------------------------- metrics

def rms_error(difference: ArrayLike) -> float:
    """Return the root mean square of ``difference`` (N,)."""
    d = np.asarray(difference, dtype=np.float64)
    return float(np.sqrt(np.mean(d * d))) if d.size else math.nan


def peak_error(difference: ArrayLike) -> tuple[float, int]:
    """Return (largest |difference|, its index)."""
    d = np.abs(np.asarray(difference, dtype=np.float64))
    if d.size == 0:
        return math.nan, -1
    i = int(np.argmax(d))
    return float(d[i]), i


def _flat(v: FloatArray) -> bool:
    """Return True if ``v`` is constant up to rounding (std <= 1e-9 of max(1, |v|))."""
    return float(np.std(v)) <= 1e-9 * max(1.0, float(np.max(np.abs(v), initial=0.0)))


def correlation(a: ArrayLike, b: ArrayLike) -> float:
    """Return Pearson's correlation of ``a`` and ``b`` (N,); NaN if either is constant."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.size < 2 or _flat(x) or _flat(y):
        return math.nan
    x = x - x.mean()
    y = y - y.mean()
    return float(np.dot(x, y) / math.sqrt(float(np.dot(x, x)) * float(np.dot(y, y))))


def _fractional_correlation(x: FloatArray, y: FloatArray, m: int, fractions: FloatArray
                            ) -> FloatArray:
    """Return corr(x[i], y at i + m + f) for each fraction f in [0, 1], (F,).

    ``y`` between its samples is the straight line (1 - f) y[i+m] + f y[i+m+1], so the
    correlation over the common samples is a closed form of six sums.
    """
    n = x.size
    lo, hi = max(0, -m), min(n, n - m - 1)
    if hi - lo < 3:
        return np.full(fractions.size, -np.inf)
    xs = x[lo:hi] - x[lo:hi].mean()
    u = y[lo + m:hi + m] - y[lo + m:hi + m].mean()
    v = y[lo + m + 1:hi + m + 1] - y[lo + m + 1:hi + m + 1].mean()
    return fractional_from_sums(float(xs @ xs), float(xs @ u), float(xs @ v), float(u @ u),
                                float(v @ v), float(u @ v), fractions)


def fractional_from_sums(sxx: float, sxu: float, sxv: float, suu: float, svv: float,
                         suv: float, fractions: FloatArray) -> FloatArray:
    """Return :func:`_fractional_correlation` from its six centred sums, (F,).

    ``x`` against ``u`` = y at the whole lag and ``v`` = y one sample later, each
    centred over the common samples: corr(x, (1 - f) u + f v) for each fraction f.
    """
    f = fractions
    den = sxx * ((1 - f) ** 2 * suu + 2 * f * (1 - f) * suv + f ** 2 * svv)
    with np.errstate(invalid='ignore', divide='ignore'):
        out = ((1 - f) * sxu + f * sxv) / np.sqrt(den)
    return np.where(den > 0.0, out, -np.inf)


def best_lag(a: ArrayLike, b: ArrayLike, dt_s: float, max_lag_s: float) -> float:
    """Return the delay of ``b`` behind ``a`` (s, positive = ``b`` later) in +-``max_lag_s``.

    The lag of :func:`lag_and_correlation`.
    """
    return lag_and_correlation(a, b, dt_s, max_lag_s)[0]


def lag_and_correlation(a: ArrayLike, b: ArrayLike, dt_s: float, max_lag_s: float
                        ) -> tuple[float, float]:
    """Return (delay of ``b`` behind ``a``, s; their correlation at that delay).

    The lag maximising the cross-correlation of the mean-removed signals (FFT, whole
    samples), refined between the neighbouring samples: ``b`` is shifted by a fraction
    of a sample (linear interpolation) and the correlation over the common samples,
    a closed form in the fraction, is maximised on a 1/1000-sample grid. NaN if either
    signal is constant or if the best match lies at the edge of the searched range (no
    correlation peak within +-``max_lag_s``); the correlation is that of ``a`` with ``b``
    shifted back by the lag, over their common samples (NaN with the lag).
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.size < 4 or y.size != x.size or not dt_s > 0.0 or math.isnan(correlation(x, y)):
        return math.nan, math.nan
    xc = signal.correlate(y - y.mean(), x - x.mean(), mode='full', method='fft')
    lags = signal.correlation_lags(y.size, x.size, mode='full')
    k_max = min(int(max_lag_s / dt_s), x.size - 3)
    keep = np.abs(lags) <= k_max
    xc, lags = xc[keep], lags[keep]
    k = int(lags[int(np.argmax(xc))])
    fractions = np.linspace(0.0, 1.0, 1001)
    best, shift = -np.inf, float(k)
    for m in (k - 1, k):
        if m < -k_max or m + 1 > k_max:
            continue
        c = _fractional_correlation(x, y, m, fractions)
        i = int(np.argmax(c))
        if c[i] > best:
            best, shift = float(c[i]), m + float(fractions[i])
    if k_max >= 1 and abs(shift) >= k_max - 1e-3:
        return math.nan, math.nan  # the best match is at the edge of the search: no peak
    return shift * dt_s, (best if math.isfinite(best) else math.nan)


def fraction_over(difference: ArrayLike, threshold: float) -> float:
    """Return the fraction of samples with |difference| > ``threshold``."""
    d = np.abs(np.asarray(difference, dtype=np.float64))
    return float(np.count_nonzero(d > threshold)) / d.size if d.size else math.nan


def channel_metrics(cmp: PerceptionComparison) -> dict[str, dict[str, Any]]:
    """Return the metrics of every channel, ``{channel: {key: value}}``.

    Keys: rms_error, peak_error, peak_error_t_s, correlation (at zero lag), lag_s,
    lag_correlation (the correlation at lag_s), fraction_over_threshold, threshold,
    unit, airplane_peak, simulator_peak.
    """
    out: dict[str, dict[str, Any]] = {}
    a_cue, s_cue = cmp.airplane_cue, cmp.simulator_cue
    for k, name in enumerate(CHANNELS):
        d = cmp.simulator[:, k] - cmp.airplane[:, k]
        peak, i = peak_error(d)
        lag, lag_corr = lag_and_correlation(cmp.airplane[:, k], cmp.simulator[:, k],
                                            cmp.dt_s, cmp.lag_search_s)
        out[name] = {
            'unit': CHANNEL_UNITS[k],
            'threshold': float(cmp.threshold[k]),
            'rms_error': rms_error(d),
            'peak_error': peak,
            'peak_error_t_s': float(cmp.time_s[i]) if i >= 0 else math.nan,
            'correlation': correlation(cmp.airplane[:, k], cmp.simulator[:, k]),
            'lag_s': lag,
            'lag_correlation': lag_corr,
            'fraction_over_threshold': fraction_over(d, float(cmp.threshold[k])),
            'airplane_peak': float(np.max(np.abs(a_cue[:, k]))),
            'simulator_peak': float(np.max(np.abs(s_cue[:, k]))),
        }
    return out


# ------------------------------------------------------------------------- states

def cue_masks(airplane_cue: ArrayLike, simulator_cue: ArrayLike, threshold: ArrayLike,
              simulator_tilt: ArrayLike | None = None) -> dict[str, BoolArray]:
    """Return {false_cue, spurious_cue, missing_cue, tilt_perceived: (..., 6) bool}.

    ``airplane_cue``, ``simulator_cue`` (..., 6): perceived change from the 1 g rest;
    ``simulator_tilt`` (..., 3) or None: the perceived rotation (p, q, r) of the tilt
    coordination alone. A cue is felt when strictly above its threshold. At most one
    kind per sample and channel; ``tilt_perceived`` only on p and q.
    """
    a = np.asarray(airplane_cue, dtype=np.float64)
    s = np.asarray(simulator_cue, dtype=np.float64)
    th = np.asarray(threshold, dtype=np.float64)
    s_felt = np.abs(s) > th
    a_felt = np.abs(a) > th
    false = s_felt & a_felt & (s * a < 0.0)
    missing = a_felt & ~s_felt
    unfelt = s_felt & ~a_felt  # the airplane pilot feels nothing on this channel
    tilt = np.zeros(np.broadcast(a, s).shape, dtype=bool)
    if simulator_tilt is not None:
        c = np.asarray(simulator_tilt, dtype=np.float64)
        for k, name in enumerate(CHANNELS):
            if name in TILT_CHANNELS:
                ct = c[..., k - 3]
                tilt[..., k] = (np.abs(ct) > th[k]) & (ct * s[..., k] > 0.0)
    tilt &= unfelt
    return {'false_cue': false, 'spurious_cue': unfelt & ~tilt, 'missing_cue': missing,
            'tilt_perceived': tilt}


def cue_states(airplane_cue: ArrayLike, simulator_cue: ArrayLike, threshold: ArrayLike,
               simulator_tilt: ArrayLike | None = None) -> list[str]:
    """Return the state of each channel of one sample: 'ok' or a finding kind."""
    masks = cue_masks(airplane_cue, simulator_cue, threshold, simulator_tilt)
    states = []
    for k in range(len(CHANNELS)):
        state = 'ok'
        for kind in SAMPLE_KINDS:
            if bool(masks[kind][k]):
                state = kind
                break
        states.append(state)
    return states


# ----------------------------------------------------------------------- findings

def _runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Return [start, stop) index pairs of the True runs of ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _fmt(value: float, k: int) -> str:
    if k >= 3:
        return f'{math.degrees(value):.2f} deg/s'
    return f'{value:.3f} m/s^2'


def _min_run(cmp: PerceptionComparison) -> int:
    """Return the fewest samples a reported run has (``min_duration_s`` on the grid)."""
    dt = cmp.dt_s
    return 1 if dt <= 0.0 else max(1, math.ceil((cmp.min_duration_s - 1e-9) / dt))


def _masks(cmp: PerceptionComparison) -> dict[str, BoolArray]:
    """Return :func:`cue_masks` with every felt-but-unexplained run given one kind.

    On p and q a rotation the airplane pilot does not feel is ``tilt_perceived`` where
    the tilt coordination explains it and ``spurious_cue`` where it does not (the
    rotational high-pass washing back); one felt run often holds both, each part shorter
    than ``min_duration_s`` (the 737 V1 cut's p: 0.17 s of tilt, then 0.10 s of wash
    back). One felt run is one finding: its kind is decided by its first
    ``min_duration_s``, the samples a live monitor has when it first reports the run,
    ``tilt_perceived`` when the tilt coordination explains at least half of them.
    """
    m = cue_masks(cmp.airplane_cue, cmp.simulator_cue, cmp.threshold, cmp.simulator_tilt)
    if cmp.simulator_tilt is None:
        return m
    n0 = _min_run(cmp)
    for k, name in enumerate(CHANNELS):
        if name not in TILT_CHANNELS:
            continue
        tilt, spurious = m['tilt_perceived'][:, k], m['spurious_cue'][:, k]
        for i, j in _runs(tilt | spurious):
            if j - i < n0:
                continue  # too short to be reported either way
            is_tilt = 2 * int(np.count_nonzero(tilt[i:i + n0])) >= n0
            tilt[i:j], spurious[i:j] = is_tilt, not is_tilt
    return m


def _long_runs(cmp: PerceptionComparison, mask: BoolArray) -> list[tuple[int, int]]:
    """Return the runs of ``mask`` (N,) at least ``min_duration_s`` long."""
    n0 = _min_run(cmp)
    return [(i, j) for i, j in _runs(mask) if j - i >= n0]


def finding_mask(cmp: PerceptionComparison, kinds: tuple[str, ...] = SAMPLE_KINDS
                 ) -> BoolArray:
    """Return (N, 6): the samples inside a reported run of one of ``kinds``.

    The report's rule: a run of a kind counts when it lasts at least ``min_duration_s``
    (a shorter flicker is no finding). ``tilt_perceived`` only exists on p and q.
    """
    masks = _masks(cmp)
    out = np.zeros((cmp.time_s.size, len(CHANNELS)), dtype=bool)
    for kind in kinds:
        for k, name in enumerate(CHANNELS):
            if kind == 'tilt_perceived' and name not in TILT_CHANNELS:
                continue
            for i, j in _long_runs(cmp, masks[kind][:, k]):
                out[i:j, k] = True
    return out


def _describe_false(e: dict[str, Any], k: int) -> str:
    return (f'{e["dof"]}: the simulator pilot feels {_fmt(e["simulator_peak"], k)} '
            f'(threshold {_fmt(e["threshold"], k)}) from t = {e["t_s"]:.2f} to '
            f'{e["t_end_s"]:.2f} s, opposite to the airplane pilot '
            f'({_fmt(e["airplane_peak"], k)}): a false cue')


def _describe_spurious(e: dict[str, Any], k: int) -> str:
    return (f'{e["dof"]}: the simulator pilot feels {_fmt(e["simulator_peak"], k)} '
            f'(threshold {_fmt(e["threshold"], k)}) from t = {e["t_s"]:.2f} to '
            f'{e["t_end_s"]:.2f} s where the airplane pilot feels nothing: a spurious '
            'cue')


def _describe_missing(e: dict[str, Any], k: int) -> str:
    return (f'{e["dof"]}: the airplane pilot feels {_fmt(e["airplane_peak"], k)} from '
            f't = {e["t_s"]:.2f} to {e["t_end_s"]:.2f} s, the simulator pilot stays '
            f'below the {_fmt(e["threshold"], k)} threshold: a missing cue')


def _describe_tilt(e: dict[str, Any], k: int) -> str:
    return (f'{e["dof"]}: the cab\'s tilt-coordination rotation is felt '
            f'({_fmt(e["simulator_peak"], k)}, threshold {_fmt(e["threshold"], k)}) '
            f'from t = {e["t_s"]:.2f} to {e["t_end_s"]:.2f} s while the airplane\'s '
            'is not: the tilt is noticed (slow the tilt rate)')


#: The one-line message of a run finding of each of :data:`SAMPLE_KINDS`.
DESCRIBE: dict[str, Callable[[dict[str, Any], int], str]] = {
    'false_cue': _describe_false, 'spurious_cue': _describe_spurious,
    'missing_cue': _describe_missing, 'tilt_perceived': _describe_tilt}


def run_entry(kind: str, k: int, t_s: float, t_end_s: float, samples: int, dt_s: float,
              threshold: float, simulator_peak: float, simulator_peak_t_s: float,
              airplane_peak: float, airplane_peak_t_s: float) -> dict[str, Any]:
    """Return the finding of one run of ``kind`` on channel ``k`` (``samples`` long)."""
    entry: dict[str, Any] = {
        'kind': kind, 'dof': CHANNELS[k], 'channel': CHANNELS[k], 't_s': float(t_s),
        't_end_s': float(t_end_s), 'duration_s': float(samples * dt_s),
        'unit': CHANNEL_UNITS[k], 'threshold': float(threshold),
        'simulator_peak': float(simulator_peak), 'simulator_peak_t_s': float(simulator_peak_t_s),
        'airplane_peak': float(airplane_peak), 'airplane_peak_t_s': float(airplane_peak_t_s),
    }
    entry['size'] = abs(float(airplane_peak) if kind == 'missing_cue'
                        else float(simulator_peak))
    entry['message'] = DESCRIBE[kind](entry, k)
    return entry


def more_runs_entry(kind: str, name: str, t_s: float, t_end_s: float, runs: int
                    ) -> dict[str, Any]:
    """Return the entry counting the ``runs`` of ``kind`` on ``name`` beyond the cap."""
    return {'kind': kind, 'dof': name, 'channel': name, 't_s': float(t_s),
            't_end_s': float(t_end_s), 'runs': runs,
            'message': f'{runs} more {kind} runs on {name}'}


def _run_findings(cmp: PerceptionComparison, kind: str,
                  channels: tuple[str, ...] = CHANNELS,
                  max_per_channel: int | None = MAX_FINDINGS_PER_CHANNEL
                  ) -> list[dict[str, Any]]:
    """Return one finding per run (at least min_duration_s long) of the ``kind`` mask.

    At most ``max_per_channel`` per channel plus one entry counting the rest (None: all).
    """
    a, s = cmp.airplane_cue, cmp.simulator_cue
    mask = _masks(cmp)[kind]
    t, dt = cmp.time_s, cmp.dt_s
    cap = len(t) if max_per_channel is None else max_per_channel
    out: list[dict[str, Any]] = []
    for k, name in enumerate(CHANNELS):
        if name not in channels:
            continue
        runs = _long_runs(cmp, mask[:, k])
        for i, j in runs[:cap]:
            seg = slice(i, j)
            m_s = i + int(np.argmax(np.abs(s[seg, k])))
            m_a = i + int(np.argmax(np.abs(a[seg, k])))
            out.append(run_entry(kind, k, t[i], t[j - 1], j - i, dt, cmp.threshold[k],
                                 s[m_s, k], t[m_s], a[m_a, k], t[m_a]))
        if len(runs) > cap:
            out.append(more_runs_entry(kind, name, t[runs[cap][0]], t[runs[-1][1] - 1],
                                       len(runs) - cap))
    return out


def false_cues(cmp: PerceptionComparison,
               max_per_channel: int | None = MAX_FINDINGS_PER_CHANNEL) -> list[dict[str, Any]]:
    """Return the ``false_cue`` findings: both pilots feel a cue, in opposite directions."""
    return _run_findings(cmp, 'false_cue', max_per_channel=max_per_channel)


def spurious_cues(cmp: PerceptionComparison,
                  max_per_channel: int | None = MAX_FINDINGS_PER_CHANNEL
                  ) -> list[dict[str, Any]]:
    """Return the ``spurious_cue`` findings: simulator felt, the airplane pilot feels nothing."""
    return _run_findings(cmp, 'spurious_cue', max_per_channel=max_per_channel)


def missing_cues(cmp: PerceptionComparison,
                 max_per_channel: int | None = MAX_FINDINGS_PER_CHANNEL
                 ) -> list[dict[str, Any]]:
    """Return the ``missing_cue`` findings: airplane felt, simulator below threshold."""
    return _run_findings(cmp, 'missing_cue', max_per_channel=max_per_channel)


def tilts_perceived(cmp: PerceptionComparison,
                    max_per_channel: int | None = MAX_FINDINGS_PER_CHANNEL
                    ) -> list[dict[str, Any]]:
    """Return the ``tilt_perceived`` findings: the tilt coordination's rotation is felt."""
    return _run_findings(cmp, 'tilt_perceived', TILT_CHANNELS, max_per_channel=max_per_channel)


def cue_lags(cmp: PerceptionComparison, metrics: dict[str, dict[str, Any]] | None = None
             ) -> list[dict[str, Any]]:
    """Return the ``cue_lag`` findings: a correlated cue that comes late."""
    metrics = metrics or channel_metrics(cmp)
    out: list[dict[str, Any]] = []
    a = cmp.airplane_cue
    for k, name in enumerate(CHANNELS):
        m = metrics[name]
        lag, corr = m['lag_s'], m['lag_correlation']  # the correlation at that lag
        felt = np.flatnonzero(np.abs(a[:, k]) > cmp.threshold[k])
        if felt.size == 0 or math.isnan(lag) or math.isnan(corr):
            continue
        if lag <= cmp.cue_lag_max_s or corr < cmp.cue_lag_min_correlation:
            continue
        out.append(cue_lag_entry(name, lag, corr, m['correlation'], float(cmp.time_s[felt[0]]),
                                 float(cmp.time_s[felt[-1]]), cmp.cue_lag_max_s))
    return out


def cue_lag_entry(name: str, lag: float, corr: float, zero_lag_corr: float, t0: float,
                  t1: float, limit_s: float) -> dict[str, Any]:
    """Return the ``cue_lag`` finding of channel ``name`` (felt from ``t0`` to ``t1``)."""
    # Just over the bound reads 0.30 s (bound 0.30 s) at two decimals: show three.
    d = 2 if f'{lag:.2f}' != f'{limit_s:.2f}' else 3
    return {
        'kind': 'cue_lag', 'dof': name, 'channel': name, 't_s': t0, 't_end_s': t1,
        'lag_s': lag, 'size': lag, 'correlation': corr,
        'zero_lag_correlation': zero_lag_corr, 'limit_s': limit_s,
        'message': (f'{name}: the simulator pilot\'s cue lags the airplane pilot\'s by '
                    f'{lag:.{d}f} s (bound {limit_s:.{d}f} s, correlation '
                    f'{corr:.2f}) over t = {t0:.2f} .. {t1:.2f} s: a late cue'),
    }


def sample_findings(cmp: PerceptionComparison,
                    max_per_channel: int | None = MAX_FINDINGS_PER_CHANNEL
                    ) -> list[dict[str, Any]]:
    """Return the findings of :data:`SAMPLE_KINDS` (all but ``cue_lag``), by kind then time.

    What a sliding window can judge: the live monitor runs this with no cap.
    """
    found = (false_cues(cmp, max_per_channel) + spurious_cues(cmp, max_per_channel)
             + missing_cues(cmp, max_per_channel) + tilts_perceived(cmp, max_per_channel))
    found.sort(key=lambda f: (PERCEPTION_FINDING_KINDS.index(f['kind']), f['t_s']))
    return found


def perception_criterion(p: Any, gravity_mps2: float) -> Any:
    """Return the live monitor's perception :class:`~workspace_limits.criteria.Criterion`.

    It reads ``ctx.extra['perception']`` ((N, 15) on the window's pose times: airplane
    (6), simulator (6) perceived channels and the tilt coordination's perceived p, q, r
    (3, NaN without the tilt rate), :mod:`motion_cueing.perception.incremental`) and
    returns :func:`sample_findings` of the rows there are, uncapped. ``p``: the
    :class:`~motion_cueing.model.params.PerceptionParams`.
    """
    from motion_cueing.perception.vestibular import rest_level, thresholds
    from workspace_limits.criteria import Criterion

    rest, th = rest_level(gravity_mps2), thresholds(p)

    def find(ctx: Any) -> list[dict[str, Any]]:
        v = ctx.extra['perception']
        ok = np.all(np.isfinite(v[:, :12]), axis=1)
        if np.count_nonzero(ok) < 2:
            return []
        rows, t = v[ok], ctx.time_s[ok]
        tilt = rows[:, 12:15] if np.all(np.isfinite(rows[:, 12:15])) else None
        cmp = PerceptionComparison(time_s=t, airplane=rows[:, 0:6], simulator=rows[:, 6:12],
                                   rest=rest, threshold=th, lag_search_s=p.lag_search_s,
                                   cue_lag_max_s=p.cue_lag_max_s,
                                   cue_lag_min_correlation=p.cue_lag_min_correlation,
                                   min_duration_s=p.min_duration_s, simulator_tilt=tilt)
        return sample_findings(cmp, max_per_channel=None)

    return Criterion('perception', SAMPLE_KINDS, find, requires=('perception',),
                     min_samples=2)


def perception_findings(cmp: PerceptionComparison,
                        metrics: dict[str, dict[str, Any]] | None = None
                        ) -> list[dict[str, Any]]:
    """Return every perception finding, by kind then time."""
    found = sample_findings(cmp) + cue_lags(cmp, metrics)
    found.sort(key=lambda f: (PERCEPTION_FINDING_KINDS.index(f['kind']), f['t_s']))
    return found
