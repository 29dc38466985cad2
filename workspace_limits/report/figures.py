# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Figures of the limit report (seed 3.3.3 Figs. 3.6 .. 3.8, 3.4.2 Figs. 3.12 .. 3.18).

The figures are drawn from a recording read chunk by chunk
(:mod:`workspace_limits.io.chunks`): :class:`FigureSet` takes each chunk with the
limits of its rows and keeps per plotted series a min/max envelope
(:class:`workspace_limits.running.Envelope`: buckets of consecutive samples, each
with its minimum and maximum, so every peak is drawn), the display low-pass of the
limits with its state carried from chunk to chunk, and running accumulators for
what a figure says about the whole. What it holds does not grow with the
recording; each raw signal sample is fed once (``own_rows``). :func:`all_figures`
does the same over a whole recording. The CSV keeps every sample. matplotlib is
imported inside the functions (Agg backend), so importing this module costs nothing.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.compute import LimitSettings, TrajectoryLimits
from workspace_limits.filtering import LowPass
from workspace_limits.io.chunks import own_rows, RecordingInfo, WholeSource
from workspace_limits.io.load import Recording
from workspace_limits.running import Envelope

FloatArray = NDArray[np.float64]

DOF_LABELS = ('surge x [m]', 'sway y [m]', 'heave z [m] (down +)', 'roll [deg]',
              'pitch [deg] (nose up +)', 'yaw [deg]')
ENVELOPE_COLUMNS = 1500
"""Pixel columns of a time axis: above twice this many samples, plot the envelope
(:func:`envelope`: this many bins; :class:`Envelope`: this to twice this many buckets)."""


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use('Agg', force=False)
    import matplotlib.pyplot as plt

    return plt


def envelope(time_s: FloatArray, values: FloatArray, columns: int = ENVELOPE_COLUMNS
             ) -> tuple[FloatArray, FloatArray]:
    """Return a min/max envelope of ``values`` (N,) or (N, k) over ``columns`` bins.

    Returns ``(t (2 columns,), v (2 columns, ...))``: each bin contributes its
    minimum and maximum (NaN-ignoring) at its centre time; short inputs are returned
    unchanged. Peaks survive, sample count drops to what a figure can show.
    """
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    n = t.size
    if n <= 2 * columns:
        return t, v
    edges = np.linspace(0, n, columns + 1).astype(np.int64)
    starts = edges[:-1]
    with np.errstate(invalid='ignore'):
        vmin = np.fmin.reduceat(v, starts, axis=0)
        vmax = np.fmax.reduceat(v, starts, axis=0)
    centre = 0.5 * (t[starts] + t[edges[1:] - 1])
    t_out = np.repeat(centre, 2)
    v_out = np.empty((2 * columns,) + v.shape[1:])
    v_out[0::2] = vmin
    v_out[1::2] = vmax
    return t_out, v_out


def _scale(k: int) -> float:
    return math.degrees(1.0) if k >= 3 else 1.0


def _min_span(ax: Any, k: int) -> None:
    """Keep a DOF that did not move from showing its rounding noise at 1e-15 scale."""
    span = 1.0 if k >= 3 else 0.02  # deg or m
    lo, hi = ax.get_ylim()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - span / 2, mid + span / 2)


def _finish(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=100)
    _pyplot().close(fig)
    return path


def _title(info: RecordingInfo, what: str) -> str:
    return f'{what}: {info.name} ({info.source})'


def _figure_legend(fig: Any, axes: Any, ncol: int) -> Any:
    """Put one legend for the whole figure below the panels (never over a curve).

    Entries are collected from every panel, each label once, in drawing order.
    """
    handles: dict[str, Any] = {}
    for ax in np.ravel(axes):
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    return fig.legend(list(handles.values()), list(handles), loc='outside lower center',
                      ncol=ncol, fontsize=8, frameon=False)


#: The plotted signals, with how many of their leading columns the figures draw.
SIGNAL_COLUMNS = {'pose_command': 6, 'tilt_target': 2, 'extensions': 6,
                  'extensions_command': 6, 'imu': 3, 'centroid_specific_force': 3,
                  'scaled_input': 3, 'platform_acceleration': 3}
#: The series on the pose times, six columns each, side by side in one envelope (one
#: set of buckets): their names in :meth:`FigureSet.series`.
POSE_SERIES = ('pose', 'lower', 'upper', 'filtered_lower', 'filtered_upper',
               'available_pct', 'headroom_pct')


class SignalEnvelopes:
    """Min/max envelopes of a recording's plotted signals, every raw sample fed once.

    ``keys``: the signals the recording has (:attr:`RecordingInfo.signal_keys`); those
    of :data:`SIGNAL_COLUMNS` are kept, their leading columns only.
    """

    def __init__(self, keys: tuple[str, ...], columns: int = ENVELOPE_COLUMNS) -> None:
        """Start empty; ``columns`` to ``2 columns`` buckets per signal."""
        self.envelopes = {key: Envelope(SIGNAL_COLUMNS[key], columns)
                          for key in keys if key in SIGNAL_COLUMNS}

    def add(self, chunk: Recording) -> None:
        """Feed the samples that are the chunk's own (``own_rows``)."""
        for key, env in self.envelopes.items():
            signal = chunk.signal(key)
            if signal is None:
                continue
            times, values = signal
            rows = own_rows(chunk, times)
            env.add(times[rows], np.asarray(values)[rows, :env.width])

    def series(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Return {key: (t (M,), v (M, columns))}: the samples, or min and max per bucket."""
        return {key: env.result() for key, env in self.envelopes.items()}


class FigureSet:
    """The report's figures of a recording fed chunk by chunk; memory bounded by the chunk.

    ``info``: the whole recording (:class:`RecordingInfo`); ``neutral_lower`` /
    ``neutral_upper`` (6,): the neutral pose's limits; ``settings``: those of the
    limits. :meth:`add` each chunk (consecutive pose rows) with the limits of its
    rows, then :meth:`finish`. Held: one envelope of the pose-time series
    (:data:`POSE_SERIES`), one per plotted signal, the display low-pass's state and
    the running maximum of the available range; of a static pose (``kind`` 'pose')
    its first row.
    """

    def __init__(self, info: RecordingInfo, neutral_lower: FloatArray,
                 neutral_upper: FloatArray, settings: LimitSettings, *, filter_tau_s: float,
                 stroke_m: float, usable_stroke_m: float, near_limit_fraction: float,
                 gravity_mps2: float = 9.80665, columns: int = ENVELOPE_COLUMNS) -> None:
        """Start empty (the arguments of :func:`all_figures`)."""
        self.info = info
        self.neutral_lower = np.array(neutral_lower, dtype=np.float64).reshape(6)
        self.neutral_upper = np.array(neutral_upper, dtype=np.float64).reshape(6)
        self.settings = settings
        self.filter_tau_s = float(filter_tau_s)
        self.stroke_m = float(stroke_m)
        self.usable_stroke_m = float(usable_stroke_m)
        self.near_limit_fraction = float(near_limit_fraction)
        self.gravity_mps2 = float(gravity_mps2)
        self.static = info.kind == 'pose'
        self.pose_envelope = Envelope(6 * len(POSE_SERIES), columns)
        self.signals = SignalEnvelopes(info.signal_keys, columns)
        self._low_pass = LowPass(self.filter_tau_s, 12)  # tau 0: the limits as they are
        #: ``np.nanmax(available range %, initial=0)`` of every row fed.
        self.max_available_pct = 0.0
        self.rows = 0
        #: Of a static pose: (pose, lower, upper (6,), feasible) of its first row.
        self.static_row: tuple[FloatArray, FloatArray, FloatArray, bool] | None = None

    def add(self, chunk: Recording, chunk_limits: TrajectoryLimits) -> None:
        """Feed the next chunk and the limits of its rows (``lower``/``upper`` (n, 6))."""
        n = chunk.samples_used
        if chunk_limits.lower.shape != (n, 6) or chunk_limits.upper.shape != (n, 6):
            raise ValueError(f'the chunk has {n} pose rows but its limits '
                             f'{chunk_limits.lower.shape} / {chunk_limits.upper.shape}')
        self.rows += n
        if self.static:
            if self.static_row is None and n:
                self.static_row = (chunk.pose[0].copy(), chunk_limits.lower[0].copy(),
                                   chunk_limits.upper[0].copy(),
                                   bool(chunk_limits.feasible[0]))
            return
        if n:
            lower, upper = chunk_limits.lower, chunk_limits.upper
            lim = np.concatenate([lower, upper], axis=1)  # (n, 12)
            filtered = self._low_pass.run(chunk.time_s, lim)
            neutral = self.neutral_upper - self.neutral_lower
            avail = (upper - lower) / neutral * 100.0
            head = np.fmin(chunk.pose - lower, upper - chunk.pose) / neutral
            self.max_available_pct = max(self.max_available_pct,
                                         float(np.nanmax(avail, initial=0.0)))
            self.pose_envelope.add(chunk.time_s, np.concatenate(
                [chunk.pose, lim, filtered, avail, head * 100.0], axis=1))
        self.signals.add(chunk)

    def series(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Return the decimated series the figures draw: {name: (t (M,), v (M, k))}.

        :data:`POSE_SERIES` (six columns each, on one time axis) and each plotted
        signal by its key: the samples themselves up to ``2 columns`` of them, beyond
        the minimum and the maximum of each bucket at its centre time.
        """
        t, v = self.pose_envelope.result()
        out = {name: (t, v[:, 6 * i:6 * i + 6]) for i, name in enumerate(POSE_SERIES)}
        out.update(self.signals.series())
        return out

    def finish(self, out_dir: Path) -> dict[str, str]:
        """Write every figure the recording supports into ``out_dir``; return {key: file}."""
        if self.static:
            return {'trajectory_limits': _finish(self.static_limits_figure(),
                                                 out_dir / 'trajectory_limits.png').name}
        out: dict[str, str] = {}
        for key, make in (('trajectory_limits', self.trajectory_limits_figure),
                          ('workspace_use', self.workspace_use_figure),
                          ('command_vs_achieved', self.command_vs_achieved_figure),
                          ('actuator_extensions', self.actuator_extensions_figure),
                          ('inputs', self.inputs_figure)):
            fig = make()
            if fig is not None:
                out[key] = _finish(fig, out_dir / f'{key}.png').name
        return out

    # ------------------------------------------------------------------ the figures

    def trajectory_limits_figure(self) -> Any:
        """Return the Fig. 3.13 form: per DOF, trajectory with lower/upper limits vs time.

        Limits low-pass filtered for display with ``filter_tau_s`` (seed 3.4.2, Figs.
        3.14/3.15; 0 = unfiltered), the unfiltered ones faint behind; the tilt target
        dashed on the roll and pitch panels when the recording has it. One legend for
        the figure, below the panels.
        """
        plt = _pyplot()
        series = self.series()
        te, pe = series['pose']
        tau = self.filter_tau_s
        fig, axes = plt.subplots(3, 2, figsize=(13, 9.5), sharex=True, layout='constrained')
        tilt = series.get('tilt_target')
        for k, ax in enumerate(axes.T.reshape(-1)):
            s = _scale(k)
            if tau > 0:
                ax.plot(te, series['lower'][1][:, k] * s, color='tab:red', alpha=0.25,
                        lw=0.8, label='limits, unfiltered')
                ax.plot(te, series['upper'][1][:, k] * s, color='tab:red', alpha=0.25, lw=0.8)
            suffix = f' (low-pass {tau:g} s)' if tau > 0 else ''
            ax.plot(te, series['filtered_upper'][1][:, k] * s, color='tab:red', lw=1.4,
                    label='upper limit' + suffix)
            ax.plot(te, series['filtered_lower'][1][:, k] * s, color='tab:blue', lw=1.4,
                    label='lower limit' + suffix)
            ax.plot(te, pe[:, k] * s, color='black', lw=1.2, label='platform')
            if tilt is not None and k in (3, 4):
                ax.plot(tilt[0], tilt[1][:, k - 3] * s, color='tab:green', ls='--', lw=1.2,
                        label='tilt target')
            ax.set_ylabel(DOF_LABELS[k])
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel('time [s]')
        _figure_legend(fig, axes, ncol=5)
        fig.suptitle(_title(self.info, 'Platform trajectory and dynamic workspace limits')
                     + f'\nstroke +-{self.settings.stroke_m:g} m, method {self.settings.method}',
                     fontsize=10)
        return fig

    def static_limits_figure(self) -> Any:
        """Return the Figs. 3.6 .. 3.8 form for one pose: each DOF's range around the pose.

        Bars from the lower to the upper limit with the pose marked, the neutral pose's
        range faint behind for comparison; translations in m, rotations in deg. The
        axes hold every bar and label with a margin.
        """
        if self.static_row is None:
            raise ValueError('no pose sample was fed: nothing to draw')
        pose, lower, upper, feasible = self.static_row
        plt = _pyplot()
        fig, axes = plt.subplots(1, 2, figsize=(12, 5), layout='constrained')
        for ax, ks, unit in ((axes[0], (0, 1, 2), 'm'), (axes[1], (3, 4, 5), 'deg')):
            extent = []
            for row, k in enumerate(ks):
                s = _scale(k)
                n_lo, n_up = self.neutral_lower[k] * s, self.neutral_upper[k] * s
                ax.barh(row, n_up - n_lo, left=n_lo, color='lightgrey', height=0.6,
                        label='range at the neutral pose')
                extent += [n_lo, n_up, pose[k] * s]
                lo, up = lower[k] * s, upper[k] * s
                if np.isfinite(lo) and np.isfinite(up):
                    ax.barh(row, up - lo, left=lo, color='tab:blue', height=0.3,
                            label='range at this pose')
                    ax.annotate(f'{lo:.3f}', (lo, row + 0.2), xytext=(-3, 0),
                                textcoords='offset points', ha='right', va='top', fontsize=8)
                    ax.annotate(f'{up:.3f}', (up, row + 0.2), xytext=(3, 0),
                                textcoords='offset points', ha='left', va='top', fontsize=8)
                    extent += [lo, up]
                ax.plot([pose[k] * s], [row], 'kD', label='pose')
            # Sticky bar edges defeat margins: set the limits, with room for the labels.
            left, right = min(extent), max(extent)
            pad = 0.15 * (right - left)
            ax.set_xlim(left - pad, right + pad)
            ax.set_yticks(range(3))
            ax.set_yticklabels([DOF_NAMES[k] for k in ks])
            ax.set_ylim(2.6, -0.6)  # first DOF on top
            ax.set_xlabel(f'{"translation" if unit == "m" else "rotation"} [{unit}] '
                          '(other five DOF held at the pose)')
            ax.grid(True, axis='x', alpha=0.3)
        _figure_legend(fig, axes, ncol=3)
        text = (', '.join(f'{d} = {v:.4g} m' for d, v in zip(DOF_NAMES[:3], pose[:3])) + '; '
                + ', '.join(f'{d} = {math.degrees(v):.4g} deg'
                            for d, v in zip(DOF_NAMES[3:], pose[3:])))
        fig.suptitle('Workspace limits of one pose: ' + text
                     + ('' if feasible else '\nTHE POSE IS OUTSIDE THE STROKE: no limits')
                     + f'\nstroke +-{self.settings.stroke_m:g} m, method {self.settings.method}',
                     fontsize=10)
        return fig

    def command_vs_achieved_figure(self) -> Any:
        """Return commanded (dashed) against achieved pose per DOF; None without a command."""
        series = self.series()
        command = series.get('pose_command')
        if command is None:
            return None
        plt = _pyplot()
        fig, axes = plt.subplots(3, 2, figsize=(13, 8), sharex=True, layout='constrained')
        te, pe = series['pose']
        tc, ce = command
        for k, ax in enumerate(axes.T.reshape(-1)):
            s = _scale(k)
            ax.plot(tc, ce[:, k] * s, color='tab:orange', ls='--', lw=1.2, label='commanded')
            ax.plot(te, pe[:, k] * s, color='black', lw=1.0, label='achieved')
            _min_span(ax, k)
            ax.set_ylabel(DOF_LABELS[k])
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel('time [s]')
        _figure_legend(fig, axes, ncol=2)
        fig.suptitle(_title(self.info, 'Commanded and achieved platform pose'), fontsize=10)
        return fig

    def actuator_extensions_figure(self) -> Any:
        """Return the six actuator extensions against the stroke; None without extensions.

        Feedback solid, command dashed when recorded; lines at +-``stroke_m`` (physical),
        +-``usable_stroke_m`` and the stroke the limits used.
        """
        series = self.series()
        fb = series.get('extensions')
        cm = series.get('extensions_command')
        if fb is None and cm is None:
            return None
        plt = _pyplot()
        stroke_m, usable_stroke_m = self.stroke_m, self.usable_stroke_m
        limit_stroke_m = self.settings.stroke_m
        fig, axes = plt.subplots(3, 2, figsize=(13, 8), sharex=True, sharey=True,
                                 constrained_layout=True)
        for i, ax in enumerate(axes.reshape(-1)):
            if cm is not None:
                ax.plot(cm[0], cm[1][:, i], color='tab:orange', ls='--', lw=1.0,
                        label='command')
            if fb is not None:
                ax.plot(fb[0], fb[1][:, i], color='black', lw=1.0, label='feedback')
            lines = [(stroke_m, ':', f'stroke +-{stroke_m:g} m')]
            if abs(limit_stroke_m - usable_stroke_m) > 1e-12:
                lines += [(usable_stroke_m, '-.', f'usable +-{usable_stroke_m:g} m'),
                          (limit_stroke_m, '-', f'limits +-{limit_stroke_m:g} m')]
            else:
                lines.append((usable_stroke_m, '-', f'usable = limits +-{usable_stroke_m:g} m'))
            for value, style, label in lines:
                ax.axhline(value, color='tab:red', ls=style, lw=0.8, label=label)
                ax.axhline(-value, color='tab:red', ls=style, lw=0.8)
            ax.set_ylabel(f'actuator {i + 1} extension [m]')
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.legend(loc='upper right', fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel('time [s]')
        fig.suptitle(_title(self.info, 'Actuator extensions against the stroke'), fontsize=10)
        return fig

    def workspace_use_figure(self) -> Any:
        """Return per-DOF workspace use over time.

        Top: available range (upper - lower) in % of the DOF's range at the neutral
        pose (how much the other DOF restrict it). Above 100 % the other DOF have moved
        the platform to where this DOF has more room than at the neutral pose (case 1A:
        sway 103 % with the surge 0.25 m aft); the figure says so when it happens.
        Bottom: headroom to the nearer limit in % of the neutral range, with the
        near-limit threshold.
        """
        plt = _pyplot()
        series = self.series()
        te, ae = series['available_pct']
        _, he = series['headroom_pct']
        fig, axes = plt.subplots(2, 1, figsize=(12, 8), sharex=True, layout='constrained')
        for k, name in enumerate(DOF_NAMES):
            axes[0].plot(te, ae[:, k], lw=1.0, label=name)
            axes[1].plot(te, he[:, k], lw=1.0, label=name)
        axes[0].set_ylabel('available range\n[% of the neutral range]')
        axes[0].axhline(100.0, color='0.35', ls=':', lw=1.0, label='range at the neutral pose')
        if self.max_available_pct > 100.5:
            axes[0].text(0.005, 0.98, 'above 100 %: the other DOF have moved the platform to '
                         'where this DOF has more room than at the neutral pose', fontsize=8,
                         transform=axes[0].transAxes, va='top', ha='left', color='0.25')
        axes[1].set_ylabel('headroom to the nearer limit\n[% of the neutral range]')
        fraction = self.near_limit_fraction
        axes[1].axhline(fraction * 100.0, color='tab:red', ls='--', lw=1.0,
                        label=f'near-limit threshold {fraction:.0%}')
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.set_ylim(bottom=0.0)
        _figure_legend(fig, axes, ncol=7)
        axes[1].set_xlabel('time [s]')
        fig.suptitle(_title(self.info, 'Workspace use'), fontsize=10)
        return fig

    def inputs_figure(self) -> Any:
        """Return the Fig. 3.12 form (:func:`inputs_figure_of`), or None without the signals."""
        return inputs_figure_of(self.info, self.signals.series(), gravity_mps2=self.gravity_mps2)


def inputs_figure_of(info: RecordingInfo, signals: dict[str, tuple[FloatArray, FloatArray]],
                     *, gravity_mps2: float = 9.80665) -> Any:
    """Return the Fig. 3.12 form: specific force, scaled specific force, platform accel.

    ``signals``: :meth:`SignalEnvelopes.series`. One panel per axis (x, y, z); the z
    panel shows the specific force's deviation from level flight, f_z + g, so its
    scale is that of the washout's heave acceleration. One legend for the figure.
    None unless the recording has ``aircraft/imu`` and at least one of the
    scaled-input / platform-acceleration diagnostics.
    """
    imu = signals.get('imu')
    scaled = signals.get('scaled_input')
    accel = signals.get('platform_acceleration')
    centroid = signals.get('centroid_specific_force')
    if imu is None or (scaled is None and accel is None):
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(12, 9), sharex=True, layout='constrained')
    level = np.array([0.0, 0.0, -gravity_mps2])  # f of level flight (body FRD)
    # The cg trace wide and pale under the others: where f_c = f both stay visible.
    series = [(imu, 'specific force at the cg, f (aircraft/imu)', '-', 'tab:blue', True)]
    if centroid is not None:
        series.append((centroid, 'specific force at the centroid, f_c', '-', 'tab:green',
                       True))
    if scaled is not None:
        series.append((scaled, "scaled specific force, f_c'", '--', 'tab:orange', True))
    if accel is not None:
        series.append((accel, 'platform acceleration (washout filter)', '-', 'black', False))
    for k, (ax, axis) in enumerate(zip(axes, 'xyz')):
        for (te, ve), label, style, color, is_force in series:
            # Envelope of v, then - level: the same points (subtraction keeps the order).
            v = ve[:, k] - level[k] if is_force else ve[:, k]
            wide = color == 'tab:blue'
            ax.plot(te, v, ls=style, color=color, lw=3.0 if wide else 1.0,
                    alpha=0.45 if wide else 1.0, label=label)
        ax.set_ylabel(f'{axis} [m/s^2]' if k < 2 else
                      'z [m/s^2]\n(specific force: f_z + g)')
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time [s]')
    _figure_legend(fig, axes, ncol=2)
    fig.suptitle(_title(info, 'Inputs: specific force (body FRD; z as the deviation '
                        'from 1 g) and platform acceleration (motion_base_ned)'), fontsize=10)
    return fig


# ------------------------------------------------------------------ whole recordings

def limits_rows(limits: TrajectoryLimits, rows: slice) -> TrajectoryLimits:
    """Return the limits of ``rows`` of a whole recording's limits (views)."""
    return TrajectoryLimits(limits.lower[rows], limits.upper[rows], limits.feasible[rows],
                            limits.neutral_lower, limits.neutral_upper, limits.settings)


def figure_set(recording: Recording, limits: TrajectoryLimits, *, filter_tau_s: float,
               stroke_m: float = 0.0, usable_stroke_m: float = 0.0,
               near_limit_fraction: float = 0.0, gravity_mps2: float = 9.80665,
               chunk_samples: int | None = None) -> FigureSet:
    """Return a :class:`FigureSet` fed with a whole recording in chunks (:class:`WholeSource`)."""
    source = WholeSource(recording)
    figs = FigureSet(source.info, limits.neutral_lower, limits.neutral_upper, limits.settings,
                     filter_tau_s=filter_tau_s, stroke_m=stroke_m,
                     usable_stroke_m=usable_stroke_m, near_limit_fraction=near_limit_fraction,
                     gravity_mps2=gravity_mps2)
    row = 0
    chunks = source.chunks() if chunk_samples is None else source.chunks(chunk_samples)
    for chunk in chunks:
        rows = slice(row, row + chunk.samples_used)
        figs.add(chunk, limits_rows(limits, rows))
        row = rows.stop
    return figs


def trajectory_limits_figure(recording: Recording, limits: TrajectoryLimits, *,
                             filter_tau_s: float) -> Any:
    """Return :meth:`FigureSet.trajectory_limits_figure` of a whole recording (not saved)."""
    return figure_set(recording, limits, filter_tau_s=filter_tau_s).trajectory_limits_figure()


def static_limits_figure(recording: Recording, limits: TrajectoryLimits) -> Any:
    """Return :meth:`FigureSet.static_limits_figure` of a one-pose recording (not saved)."""
    return figure_set(recording, limits, filter_tau_s=0.0).static_limits_figure()


def inputs_figure(recording: Recording, *, gravity_mps2: float = 9.80665) -> Any:
    """Return :func:`inputs_figure_of` a whole recording (not saved), or None."""
    source = WholeSource(recording)
    signals = SignalEnvelopes(source.info.signal_keys)
    for chunk in source.chunks():
        signals.add(chunk)
    return inputs_figure_of(source.info, signals.series(), gravity_mps2=gravity_mps2)


def all_figures(recording: Recording, limits: TrajectoryLimits, out_dir: Path, *,
                filter_tau_s: float, stroke_m: float, usable_stroke_m: float,
                near_limit_fraction: float, gravity_mps2: float = 9.80665
                ) -> dict[str, str]:
    """Write every figure that the recording supports; return {key: file name}.

    :meth:`FigureSet.finish` of the recording fed in chunks (:func:`figure_set`).
    """
    return figure_set(recording, limits, filter_tau_s=filter_tau_s, stroke_m=stroke_m,
                      usable_stroke_m=usable_stroke_m, near_limit_fraction=near_limit_fraction,
                      gravity_mps2=gravity_mps2).finish(out_dir)
