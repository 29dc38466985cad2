# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Evaluation figures and findings of a trajectory against its limits (seed 3.4.2, 4.1).

The seed evaluates motion cueing by looking at the platform trajectory beside its
dynamic workspace limits: case 1A shows that a large surge excursion takes most of
the range of the other DOF (``range_restricted``), case 1B that the pitch tilt fell
short of its coordinated-tilt target although the limits show workspace was left
(``tilt_target_not_reached``: a stroke or calibration fault, not the cueing). This
module turns those readings into numbers (``summary.json``) and findings, with
every threshold a parameter (:class:`Thresholds`, CLI options). Array code only.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from motion_cueing.params import DOF_NAMES
from workspace_limits.compute import TrajectoryLimits
from workspace_limits.load import Recording

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

FINDING_KINDS = ('tilt_target_not_reached', 'near_limit', 'range_restricted',
                 'tracking_error', 'outside_stroke')
DOF_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')
MAX_STROKE_FINDINGS = 20


@dataclass(frozen=True)
class Thresholds:
    """Thresholds of the findings (CLI options of the same names, documented defaults).

    - ``near_limit_fraction``: a DOF is *near* a limit when its headroom is below this
      fraction of the DOF's range at the neutral pose (also the "within 10 %" figure).
    - ``range_restricted_fraction``: a DOF is restricted when its available range
      falls below ``1 -`` this fraction of its neutral range (most of it taken).
    - ``range_cause_min``: the DOF blamed for a restriction must be at least this
      fraction of its own neutral half-range away from neutral.
    - ``tilt_min_rad``: tilt targets smaller than this are not checked.
    - ``tilt_min_duration_s``: a tilt target must be held this long to be checked.
    - ``tilt_reached_fraction``: a held tilt target counts as reached when the
      platform's peak tilt during the hold got to this fraction of the target's peak.
    - ``tracking_min_excursion``: DOF whose command stays within this (m or rad) are
      not checked for tracking.
    - ``tracking_attenuation``: finding when the achieved peak is more than this
      fraction below the commanded peak.
    - ``tracking_lag_s``: finding when the achieved pose lags the command by more.
    - ``tracking_rms_fraction``: finding when the RMS difference between achieved and
      commanded exceeds this fraction of the commanded peak (a pose that goes
      elsewhere, not only less far).
    """

    near_limit_fraction: float = 0.1
    range_restricted_fraction: float = 0.75
    range_cause_min: float = 0.25
    tilt_min_rad: float = 0.01
    tilt_min_duration_s: float = 2.0
    tilt_reached_fraction: float = 0.9
    tracking_min_excursion: float = 0.01
    tracking_attenuation: float = 0.2
    tracking_lag_s: float = 0.3
    tracking_rms_fraction: float = 0.2

    def __post_init__(self) -> None:
        for key, value in asdict(self).items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'threshold {key} must be a finite number >= 0, got {value}')
        for key in ('near_limit_fraction', 'range_restricted_fraction',
                    'tilt_reached_fraction', 'tracking_attenuation', 'range_cause_min',
                    'tracking_rms_fraction'):
            if getattr(self, key) > 1.0:
                raise ValueError(f'threshold {key} must be <= 1, got {getattr(self, key)}')


# ----------------------------------------------------------------------- helpers

def _clean(value: Any) -> Any:
    """Return ``value`` with numpy scalars as Python numbers and NaN/inf as None."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(float(value)) else None
    return value


def _runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Return [start, stop) index pairs of the True runs of ``mask``."""
    if mask.size == 0:
        return []
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def _interp_on(time_s: FloatArray, sig_t: FloatArray, sig_v: FloatArray) -> FloatArray:
    """Interpolate signal columns onto ``time_s``; NaN outside the signal's span."""
    out = np.full((time_s.size, sig_v.shape[1]), np.nan)
    if sig_t.size < 2:
        return out
    inside = (time_s >= sig_t[0]) & (time_s <= sig_t[-1])
    for k in range(sig_v.shape[1]):
        out[inside, k] = np.interp(time_s[inside], sig_t, sig_v[:, k])
    return out


def _fmt(value: float, dof: int) -> str:
    if dof >= 3:
        return f'{value:.4f} rad ({math.degrees(value):.2f} deg)'
    return f'{value:.4f} m'


def _best_lag(time_s: FloatArray, cmd: FloatArray, ach: FloatArray,
              max_lag_s: float = 2.0, max_points: int = 1 << 21) -> float:
    """Return the delay (s, 0 .. ``max_lag_s``) that best aligns ``ach`` with ``cmd``.

    Both are resampled on a uniform grid at the median sample spacing; the lag
    with the least mean squared difference over the overlap is taken (computed
    for all lags at once with an FFT correlation).
    """
    ok = np.isfinite(cmd) & np.isfinite(ach)
    t, c, a = time_s[ok], cmd[ok], ach[ok]
    if t.size < 4 or t[-1] - t[0] <= 0.0:
        return 0.0
    dt = max(float(np.median(np.diff(t))), (t[-1] - t[0]) / max_points)
    if dt <= 0.0:
        return 0.0
    grid = np.arange(t[0], t[-1], dt)
    cg = np.interp(grid, t, c)
    ag = np.interp(grid, t, a)
    n = grid.size
    max_lag = min(int(max_lag_s / dt), n // 2)
    lags = np.arange(max_lag + 1)
    # Mean squared error of a[k:] - c[:n-k] for every lag k: the squared sums from
    # cumulative sums, the cross term from one FFT correlation.
    size = 1 << int(np.ceil(np.log2(2 * n)))
    cross = np.fft.irfft(np.fft.rfft(ag, size) * np.conj(np.fft.rfft(cg, size)), size)
    a2 = np.concatenate([[0.0], np.cumsum(ag[::-1] ** 2)])[::-1]  # a2[k] = sum a[k:]^2
    c2 = np.concatenate([[0.0], np.cumsum(cg ** 2)])  # c2[m] = sum c[:m]^2
    err = (a2[lags] + c2[n - lags] - 2.0 * cross[lags]) / (n - lags)
    return float(lags[int(np.argmin(err))] * dt)


# ------------------------------------------------------------------- evaluation

def evaluate(recording: Recording, limits: TrajectoryLimits,
             thresholds: Thresholds | None = None) -> dict[str, Any]:
    """Return the summary (``summary.json`` content) with its ``findings``.

    Keys are documented in docs/report.md. NaN values become ``None`` (JSON null).
    """
    th = thresholds or Thresholds()
    t = recording.time_s
    pose = recording.pose
    lo, up, ok = limits.lower, limits.upper, limits.feasible
    n = t.size
    neutral_range = limits.neutral_upper - limits.neutral_lower
    findings: list[dict[str, Any]] = []

    head_lo = pose - lo  # (N, 6), NaN where infeasible
    head_up = up - pose
    avail = up - lo
    rel_avail = avail / neutral_range
    near_scale = th.near_limit_fraction * neutral_range
    near = (np.fmin(head_lo, head_up) < near_scale) & ok[:, None]
    n_ok = int(np.count_nonzero(ok))

    dofs: dict[str, Any] = {}
    at: dict[tuple[str, int], int] = {}  # sample index of each minimum
    for k, name in enumerate(DOF_NAMES):
        entry: dict[str, Any] = {
            'unit': DOF_UNITS[k],
            'range_used': [float(np.min(pose[:, k])), float(np.max(pose[:, k]))]
            if n else [None, None],
            'neutral_lower': float(limits.neutral_lower[k]),
            'neutral_upper': float(limits.neutral_upper[k]),
            'neutral_range': float(neutral_range[k]),
        }
        entry['excursion'] = (entry['range_used'][1] - entry['range_used'][0]) if n else None
        for side, head in (('lower', head_lo[:, k]), ('upper', head_up[:, k])):
            if n_ok:
                i = int(np.nanargmin(np.where(ok, head, np.nan)))
                at[(side, k)] = i
                entry[f'min_headroom_{side}'] = float(head[i])
                entry[f'min_headroom_{side}_t_s'] = float(t[i])
                entry[f'min_headroom_{side}_relative'] = float(head[i] / neutral_range[k])
            else:
                entry[f'min_headroom_{side}'] = None
                entry[f'min_headroom_{side}_t_s'] = None
                entry[f'min_headroom_{side}_relative'] = None
        entry['fraction_of_time_near_limit'] = (float(np.count_nonzero(near[:, k])) / n_ok
                                                if n_ok else None)
        if n_ok:
            i = int(np.nanargmin(np.where(ok, rel_avail[:, k], np.nan)))
            at[('range', k)] = i
            entry['min_available_range'] = float(avail[i, k])
            entry['min_available_range_relative'] = float(rel_avail[i, k])
            entry['min_available_range_t_s'] = float(t[i])
        else:
            entry['min_available_range'] = None
            entry['min_available_range_relative'] = None
            entry['min_available_range_t_s'] = None
        dofs[name] = entry

    # -- outside_stroke: one finding per contiguous run of infeasible samples
    runs = _runs(~ok)
    for start, stop in runs[:MAX_STROKE_FINDINGS]:
        findings.append({
            'kind': 'outside_stroke', 'dof': None, 't_s': float(t[start]),
            'duration_s': float(t[stop - 1] - t[start]), 'samples': stop - start,
            'message': (f'pose outside the {limits.settings.stroke_m} m stroke for '
                        f'{stop - start} sample(s) from t = {t[start]:.2f} s: no limits there'),
        })
    if len(runs) > MAX_STROKE_FINDINGS:
        findings.append({
            'kind': 'outside_stroke', 'dof': None, 't_s': float(t[runs[MAX_STROKE_FINDINGS][0]]),
            'samples': int(sum(b - a for a, b in runs[MAX_STROKE_FINDINGS:])),
            'message': f'{len(runs) - MAX_STROKE_FINDINGS} more runs outside the stroke',
        })

    # -- near_limit: per DOF, the closest approach if within the threshold
    for k, name in enumerate(DOF_NAMES):
        e = dofs[name]
        if not n_ok:
            break
        side = 'lower' if e['min_headroom_lower'] <= e['min_headroom_upper'] else 'upper'
        head = e[f'min_headroom_{side}']
        if head < near_scale[k]:
            ts = e[f'min_headroom_{side}_t_s']
            i = at[(side, k)]
            limit = float(lo[i, k] if side == 'lower' else up[i, k])
            findings.append({
                'kind': 'near_limit', 'dof': name, 't_s': ts, 'side': side,
                'headroom': head, 'limit': limit, 'value': float(pose[i, k]),
                'time_near_limit_s': float(e['fraction_of_time_near_limit'] * (t[-1] - t[0])),
                'message': (f'{name} came within {_fmt(head, k)} of its {side} limit '
                            f'{_fmt(limit, k)} at t = {ts:.2f} s '
                            f'(threshold {th.near_limit_fraction:.0%} of its neutral range); '
                            f'{e["fraction_of_time_near_limit"]:.1%} of the time near a limit'),
            })

    # -- range_restricted: most of one DOF's range taken by another DOF's excursion
    if n_ok:
        half = np.where(pose >= 0.0, limits.neutral_upper, -limits.neutral_lower)
        norm_exc = np.abs(pose) / half  # (N, 6) fraction of the neutral half-range used
        for k, name in enumerate(DOF_NAMES):
            e = dofs[name]
            if e['min_available_range_relative'] >= 1.0 - th.range_restricted_fraction:
                continue
            i = at[('range', k)]
            others = norm_exc[i].copy()
            others[k] = -np.inf
            cause = int(np.argmax(others))
            if others[cause] < th.range_cause_min:
                continue
            findings.append({
                'kind': 'range_restricted', 'dof': name, 't_s': float(t[i]),
                'cause_dof': DOF_NAMES[cause],
                'available_range': float(avail[i, k]),
                'available_range_relative': float(rel_avail[i, k]),
                'cause_value': float(pose[i, cause]),
                'cause_excursion_relative': float(others[cause]),
                'message': (f'{name} range down to {rel_avail[i, k]:.0%} of its neutral range '
                            f'({_fmt(avail[i, k], k)} of {_fmt(neutral_range[k], k)}) at '
                            f't = {t[i]:.2f} s, while {DOF_NAMES[cause]} was at '
                            f'{_fmt(pose[i, cause], cause)} ({others[cause]:.0%} of its '
                            'neutral half-range): a cue in that DOF now would be cut short'),
            })

    # -- tilt_target_not_reached: coordinated tilt short although workspace was left
    tilt_summary: dict[str, Any] = {}
    tilt = recording.signal('tilt_target')
    if tilt is not None and n >= 2:
        target = _interp_on(t, tilt[0], tilt[1])  # (N, 2) roll, pitch
        for col, k in ((0, 3), (1, 4)):
            name = DOF_NAMES[k]
            held = np.isfinite(target[:, col]) & (np.abs(target[:, col]) >= th.tilt_min_rad)
            checked = []
            for start, stop in _runs(held):
                if t[stop - 1] - t[start] < th.tilt_min_duration_s:
                    continue
                seg = slice(start, stop)
                tg = target[seg, col]
                m = int(np.argmax(np.abs(tg)))
                i = start + m  # where the target is largest
                tgt_i = float(tg[m])
                sign = math.copysign(1.0, tgt_i)
                j = start + int(np.argmax(pose[seg, k] * sign))  # best achieved
                best = float(pose[j, k] * sign / abs(tgt_i))
                # Workspace left: the target lies within the limits where it is largest.
                limit = float(up[i, k] if tgt_i > 0 else lo[i, k])
                room = bool(ok[i] and lo[i, k] <= tgt_i <= up[i, k])
                checked.append({'t_s': float(t[start]),
                                'duration_s': float(t[stop - 1] - t[start]),
                                'target_peak': tgt_i, 'achieved_peak': float(pose[j, k]),
                                'reached_fraction': best, 'workspace_left': room})
                if best >= th.tilt_reached_fraction:
                    continue
                base = {'dof': name, 't_s': float(t[i]), 'target': tgt_i,
                        'achieved': float(pose[j, k]), 'achieved_t_s': float(t[j]),
                        'limit': limit,
                        'reached_fraction': best, 'segment_start_s': float(t[start]),
                        'segment_duration_s': float(t[stop - 1] - t[start])}
                if room:
                    findings.append({
                        'kind': 'tilt_target_not_reached', **base,
                        'message': (f'{name} reached only {best:.0%} of its tilt target '
                                    f'{_fmt(tgt_i, k)} (at t = {t[i]:.2f} s; best '
                                    f'{_fmt(float(pose[j, k]), k)}) although the workspace '
                                    'limit there was '
                                    f'{_fmt(limit, k)}: the sustained cue is lost without a '
                                    'workspace reason; check the actuator stroke limiting and '
                                    'calibration (seed case 1B)'),
                    })
                else:
                    findings.append({
                        'kind': 'near_limit', 'reason': 'tilt_target_beyond_limit', **base,
                        'message': (f'{name} tilt target {_fmt(tgt_i, k)} lies beyond the '
                                    f'workspace limit {_fmt(limit, k)} at t = {t[i]:.2f} s: '
                                    'the workspace, not a fault, kept the tilt short'),
                    })
            tilt_summary[name] = checked

    # -- tracking_error: achieved pose against the commanded pose
    tracking: dict[str, Any] = {}
    command = recording.signal('pose_command')
    if command is not None and n >= 4:
        cmd = _interp_on(t, command[0], command[1])
        for k, name in enumerate(DOF_NAMES):
            c, a = cmd[:, k], pose[:, k]
            valid = np.isfinite(c)
            if not np.any(valid):
                continue
            j = int(np.nanargmax(np.abs(c)))
            peak_cmd = float(c[j])
            moved = float(np.nanmax(np.abs(a[valid])))
            if max(abs(peak_cmd), moved) < th.tracking_min_excursion:
                continue
            s = math.copysign(1.0, peak_cmd)
            peak_ach = float(np.nanmax(a[valid] * s)) * s
            ratio = peak_ach / peak_cmd
            lag = _best_lag(t, c, a)
            rms = float(np.sqrt(np.nanmean((a[valid] - c[valid]) ** 2)))
            tracking[name] = {'command_peak': peak_cmd, 'achieved_peak': peak_ach,
                              'peak_ratio': ratio, 'lag_s': lag, 'rms_error': rms,
                              'command_peak_t_s': float(t[j])}
            problems = []
            if ratio < 1.0 - th.tracking_attenuation:
                problems.append(f'achieved peak {_fmt(peak_ach, k)} is {ratio:.0%} of the '
                                f'commanded {_fmt(peak_cmd, k)}')
            if lag > th.tracking_lag_s:
                problems.append(f'achieved lags the command by {lag:.2f} s')
            scale = max(abs(peak_cmd), th.tracking_min_excursion)
            if rms > th.tracking_rms_fraction * scale:
                problems.append(f'RMS difference {_fmt(rms, k)} is {rms / scale:.0%} of the '
                                'commanded peak')
            if problems:
                findings.append({
                    'kind': 'tracking_error', 'dof': name, 't_s': float(t[j]),
                    'peak_ratio': ratio, 'lag_s': lag, 'rms_error': rms,
                    'message': f'{name} does not follow its command: ' + '; '.join(problems),
                })
    for name, entry in tracking.items():
        dofs[name]['tracking'] = entry
    for name, entry in tilt_summary.items():
        dofs[name]['tilt_targets'] = entry

    findings.sort(key=lambda f: (FINDING_KINDS.index(f['kind']), f['t_s']))
    skipped = dict(recording.skipped)
    duration = float(t[-1] - t[0]) if n else 0.0
    summary = {
        'input': {'name': recording.name, 'kind': recording.kind, 'source': recording.source,
                  'topics': recording.topics, 'signals': sorted(recording.signals)},
        'samples_total': recording.total_samples,
        'samples_used': n,
        'samples_skipped': int(sum(skipped.values())),
        'skipped_by_reason': skipped,
        'samples_outside_stroke': int(n - n_ok),
        'duration_s': duration,
        'rate_hz': float(1.0 / np.median(np.diff(t))) if n >= 2 and np.median(np.diff(t)) > 0
        else None,
        'start_stamp_ns': recording.t0_ns,
        'settings': {**asdict(limits.settings), 'thresholds': asdict(th)},
        'dofs': dofs,
        'findings': findings,
        'finding_counts': {kind: sum(1 for f in findings if f['kind'] == kind)
                           for kind in FINDING_KINDS},
    }
    return _clean(summary)
