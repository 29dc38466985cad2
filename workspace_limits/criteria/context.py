# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The evaluation context every finding criterion reads (seed 3.4.2, 4.1).

One :class:`EvaluationContext` holds a trajectory (time, pose), its dynamic limits
and the limits of the neutral pose, the optional signals that explain it (commanded
pose, coordinated-tilt target, which actuator commands were clamped) on the same
time axis, the thresholds, and what every criterion derives from them (headroom,
available range, the near-limit mask), computed once. It is built from a recording
and its limits (:func:`context_from_recording`) or from plain arrays (a live
monitor), and :meth:`EvaluationContext.window` cuts any time window out of it, so a
criterion run on a window sees exactly the samples of that window. Array code only:
no I/O, no plotting.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
import math
from typing import Any, Iterator, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover - typing only
    from motion_cueing.model.params import MotionCueingParams
    from workspace_limits.compute import TrajectoryLimits
    from workspace_limits.io.load import Recording

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Optional signals a criterion may need, with what provides them (for "not evaluated").
SIGNAL_SOURCES = {
    'pose_command': 'commanded pose (topic motion/platform_command, CSV pose_command_* '
                    'columns)',
    'tilt_target': 'coordinated-tilt target (topic motion/diagnostics/tilt_target, CSV '
                   'tilt_target_roll_rad,tilt_target_pitch_rad)',
    'clamped': 'commanded actuator extensions with the commanded pose (topics '
               'motion/actuator_command and motion/platform_command)',
    'perception': "both pilots' perceived motion (the monitor computes it from "
                  'aircraft/imu and the pose)',
}

#: Extension difference, m, above which an actuator command counts as clamped.
CLAMP_TOLERANCE_M = 1e-4
_BLOCK = 1 << 15  # samples per block of the clamp detection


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
      platform's peak tilt during the hold got to this fraction of the target.
    - ``tilt_sustain_fraction``: the target a tilt is checked against is the largest
      level the target held for at least this fraction of the tilt channel's time
      constant (1 / (gamma g)); shorter peaks are not sustained targets.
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
    tilt_sustain_fraction: float = 1.0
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


def interp_on(time_s: FloatArray, sig_t: FloatArray, sig_v: FloatArray) -> FloatArray:
    """Interpolate signal columns (M, k) onto ``time_s`` (N,); NaN outside their span."""
    out = np.full((time_s.size, sig_v.shape[1]), np.nan)
    if sig_t.size == 0:
        return out
    if sig_t.size == 1:  # one sample: valid at its own time only
        out[time_s == sig_t[0]] = sig_v[0]
        return out
    inside = (time_s >= sig_t[0]) & (time_s <= sig_t[-1])
    for k in range(sig_v.shape[1]):
        out[inside, k] = np.interp(time_s[inside], sig_t, sig_v[:, k])
    return out


class OnTimeAxis(Mapping[str, FloatArray]):
    """Recorded signals put on a time axis when first read (:func:`interp_on`), kept.

    ``extra`` of a context built from a recording: a criterion that reads a signal
    pays for it; the others (every registered one today) cost no memory.
    """

    def __init__(self, time_s: FloatArray, signals: dict[str, tuple[FloatArray, FloatArray]]
                 ) -> None:
        """Hold ``time_s`` (N,) and ``{name: (t (M,), values (M, k))}``."""
        self._time_s = time_s
        self._signals = signals
        self._done: dict[str, FloatArray] = {}

    def __getitem__(self, key: str) -> FloatArray:
        """Return signal ``key`` on the time axis, (N, k), NaN outside its span."""
        if key not in self._done:
            t, v = self._signals[key]
            self._done[key] = interp_on(self._time_s, t, np.asarray(v).reshape(t.size, -1))
        return self._done[key]

    def __iter__(self) -> Iterator[str]:
        """Iterate the signal names."""
        return iter(self._signals)

    def __len__(self) -> int:
        """Return the number of signals."""
        return len(self._signals)


@dataclass(frozen=True)
class EvaluationContext:
    """A trajectory, its limits and signals, and what the criteria derive from them.

    Given: ``time_s`` (N,) s, increasing; ``pose`` (N, 6) [x, y, z, roll, pitch, yaw]
    m, rad; ``lower`` / ``upper`` (N, 6) dynamic limits, NaN where not ``feasible``
    (N,); ``neutral_lower`` / ``neutral_upper`` (6,) limits of the null pose;
    ``thresholds``; ``stroke_m`` the half stroke the limits respect; optional,
    on ``time_s`` (NaN where the signal does not cover a sample): ``command``
    (N, 6) commanded pose, ``tilt_target`` (N, 2) [roll, pitch] rad, ``clamped``
    (N,) bool (an actuator command of the sample was clamped);
    ``tilt_time_constant_s`` (2,) [roll, pitch] time constant of the tilt
    channels, s; ``extra`` {name: (N, k)} any other recorded signal on ``time_s``
    (``imu``, ``scaled_input``, ... : what a new criterion may need).

    Derived once (``init=False``): ``neutral_range`` (6,), ``headroom_lower`` /
    ``headroom_upper`` (N, 6) pose - lower and upper - pose, ``available`` (N, 6)
    upper - lower, ``available_relative`` (N, 6) of the neutral range, ``near``
    (N, 6) headroom to the nearer limit below ``near_limit_fraction`` of the
    neutral range (feasible samples only), ``n_feasible``.
    """

    time_s: FloatArray
    pose: FloatArray
    lower: FloatArray
    upper: FloatArray
    feasible: BoolArray
    neutral_lower: FloatArray
    neutral_upper: FloatArray
    thresholds: Thresholds = field(default_factory=Thresholds)
    stroke_m: float = math.nan
    command: FloatArray | None = None
    tilt_target: FloatArray | None = None
    clamped: BoolArray | None = None
    tilt_time_constant_s: FloatArray = field(
        default_factory=lambda: np.array([0.6216, 0.6216]))
    extra: Mapping[str, FloatArray] = field(default_factory=dict)
    neutral_range: FloatArray = field(init=False, repr=False)
    headroom_lower: FloatArray = field(init=False, repr=False)
    headroom_upper: FloatArray = field(init=False, repr=False)
    available: FloatArray = field(init=False, repr=False)
    available_relative: FloatArray = field(init=False, repr=False)
    near: BoolArray = field(init=False, repr=False)
    n_feasible: int = field(init=False, repr=False)
    cache: dict[str, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = np.asarray(self.time_s).size
        put = object.__setattr__
        put(self, 'time_s', np.asarray(self.time_s, dtype=np.float64).reshape(n))
        put(self, 'pose', np.asarray(self.pose, dtype=np.float64).reshape(n, 6))
        put(self, 'lower', np.asarray(self.lower, dtype=np.float64).reshape(n, 6))
        put(self, 'upper', np.asarray(self.upper, dtype=np.float64).reshape(n, 6))
        put(self, 'feasible', np.asarray(self.feasible, dtype=bool).reshape(n))
        put(self, 'tilt_time_constant_s',
            np.asarray(self.tilt_time_constant_s, dtype=np.float64).reshape(2))
        for name, width in (('command', 6), ('tilt_target', 2)):
            value = getattr(self, name)
            if value is not None:
                put(self, name, np.asarray(value, dtype=np.float64).reshape(n, width))
        if self.clamped is not None:
            put(self, 'clamped', np.asarray(self.clamped, dtype=bool).reshape(n))
        if not isinstance(self.extra, OnTimeAxis):
            put(self, 'extra', {k: np.asarray(v, dtype=np.float64).reshape(
                n, np.shape(v)[-1] if np.ndim(v) == 2 else 1) for k, v in self.extra.items()})
        neutral_range = np.asarray(self.neutral_upper) - np.asarray(self.neutral_lower)
        head_lo = self.pose - self.lower
        head_up = self.upper - self.pose
        avail = self.upper - self.lower
        near = ((np.fmin(head_lo, head_up) < self.thresholds.near_limit_fraction
                 * neutral_range) & self.feasible[:, None])
        put(self, 'neutral_range', neutral_range)
        put(self, 'headroom_lower', head_lo)
        put(self, 'headroom_upper', head_up)
        put(self, 'available', avail)
        put(self, 'available_relative', avail / neutral_range)
        put(self, 'near', near)
        put(self, 'n_feasible', int(np.count_nonzero(self.feasible)))
        put(self, 'cache', {})

    @property
    def n(self) -> int:
        """Return the number of samples."""
        return int(self.time_s.size)

    @property
    def signals(self) -> frozenset[str]:
        """Return the names of the optional signals present (``SIGNAL_SOURCES``, ``extra``)."""
        have = {'pose_command': self.command, 'tilt_target': self.tilt_target,
                'clamped': self.clamped}
        return frozenset(k for k, v in have.items() if v is not None) | set(self.extra)

    def memo(self, key: str, compute: Any) -> Any:
        """Return ``compute()`` once per context (shared by criteria and figures)."""
        if key not in self.cache:
            self.cache[key] = compute()
        return self.cache[key]

    def window(self, t_start_s: float, t_end_s: float) -> EvaluationContext:
        """Return the context of the samples with ``t_start_s <= time_s <= t_end_s``."""
        sel = (self.time_s >= t_start_s) & (self.time_s <= t_end_s)

        def cut(value: Any) -> Any:
            return None if value is None else value[sel]

        return replace(self, time_s=self.time_s[sel], pose=self.pose[sel],
                       lower=self.lower[sel], upper=self.upper[sel],
                       feasible=self.feasible[sel], command=cut(self.command),
                       tilt_target=cut(self.tilt_target), clamped=cut(self.clamped),
                       extra={k: v[sel] for k, v in self.extra.items()})


def tilt_time_constants(params: MotionCueingParams) -> FloatArray:
    """Return [roll, pitch] time constants 1 / (gamma g) of the tilt channels, s.

    Tilt coordination (eq. 2-28, 2-42) drives the tilt rate with gamma a_i; near the
    target a_i,x ~ f_x - g theta, so the tilt follows a held target as a first-order
    lag of this time constant (0.62 s with Table 2.1's gamma).
    """
    w = params.washout
    g = params.gravity_mps2
    return np.array([1.0 / (w.lateral.gamma * g), 1.0 / (w.longitudinal.gamma * g)])


def clamped_on(time_s: FloatArray, command: tuple[FloatArray, FloatArray],
               extensions_command: tuple[FloatArray, FloatArray],
               params: MotionCueingParams) -> BoolArray:
    """Return (N,) whether the latest actuator command at each time was clamped.

    An actuator command counts as clamped when it differs by more than
    ``CLAMP_TOLERANCE_M`` from the extension of the commanded pose at its stamp
    (eq. 2-70): the cueing asked for a pose the extension transformation cut.
    """
    from motion_cueing.model.kinematics import actuator_extensions

    ext_t, ext_v = extensions_command
    hit = np.zeros(ext_t.size, dtype=bool)
    # In blocks: the extension transformation's temporaries are (n, 6, 3) arrays.
    for start in range(0, ext_t.size, _BLOCK):
        part = slice(start, start + _BLOCK)
        pose_at = interp_on(ext_t[part], command[0], command[1])
        covered = np.all(np.isfinite(pose_at), axis=1)
        ideal = np.full_like(ext_v[part], np.nan)
        if np.any(covered):
            ideal[covered] = actuator_extensions(pose_at[covered], params.platform)
        hit[part] = np.any(np.abs(ext_v[part] - ideal) > CLAMP_TOLERANCE_M, axis=1) & covered
    idx = np.searchsorted(ext_t, time_s, side='right') - 1
    out = np.zeros(time_s.size, dtype=bool)
    ok = idx >= 0
    out[ok] = hit[idx[ok]]
    return out


def context_from_recording(recording: Recording, limits: TrajectoryLimits,
                           thresholds: Thresholds | None = None,
                           params: MotionCueingParams | None = None) -> EvaluationContext:
    """Return the context of a loaded recording and its limits.

    ``params``: the parameters file of the report (tilt time constants, geometry for
    the clamp detection); None: the packaged defaults.
    """
    if params is None:
        from motion_cueing.model.params import load_params

        params = load_params(None)
    t = recording.time_s
    cmd_sig = recording.signal('pose_command')
    tilt_sig = recording.signal('tilt_target')
    ext_cmd = recording.signal('extensions_command')
    command = interp_on(t, *cmd_sig) if cmd_sig is not None else None
    tilt = interp_on(t, *tilt_sig) if tilt_sig is not None else None
    clamped = (clamped_on(t, cmd_sig, ext_cmd, params)
               if cmd_sig is not None and ext_cmd is not None else None)
    used = ('pose_command', 'tilt_target', 'extensions_command')
    extra = OnTimeAxis(t, {k: v for k, v in recording.signals.items() if k not in used})
    return EvaluationContext(
        time_s=t, pose=recording.pose, lower=limits.lower, upper=limits.upper,
        feasible=limits.feasible, neutral_lower=limits.neutral_lower,
        neutral_upper=limits.neutral_upper, thresholds=thresholds or Thresholds(),
        stroke_m=float(limits.settings.stroke_m), command=command, tilt_target=tilt,
        clamped=clamped, tilt_time_constant_s=tilt_time_constants(params), extra=extra)
