# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Figures of the limit report (seed 3.3.3 Figs. 3.6 .. 3.8, 3.4.2 Figs. 3.12 .. 3.18).

matplotlib is imported inside the functions (Agg backend), so importing this module
costs nothing. Long recordings are decimated for drawing only: each pixel column
keeps the minimum and the maximum of its samples (a min/max envelope), so peaks
survive; the CSV keeps every sample. Each function takes ``ax``/``path`` style
arguments and returns the path it wrote.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.params import DOF_NAMES
from workspace_limits.compute import low_pass, TrajectoryLimits
from workspace_limits.io.load import Recording

FloatArray = NDArray[np.float64]

DOF_LABELS = ('surge x [m]', 'sway y [m]', 'heave z [m] (down +)', 'roll [deg]',
              'pitch [deg] (nose up +)', 'yaw [deg]')
ENVELOPE_COLUMNS = 1500
"""Pixel columns of a time axis: above twice this many samples, plot the envelope."""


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


def _title(recording: Recording, what: str) -> str:
    return f'{what}: {recording.name} ({recording.source})'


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


def trajectory_limits(recording: Recording, limits: TrajectoryLimits, path: Path, *,
                      filter_tau_s: float) -> Path:
    """Write the Fig. 3.13 form: per DOF, trajectory with lower/upper limits vs time.

    Limits low-pass filtered for display with ``filter_tau_s`` (seed 3.4.2, Figs.
    3.14/3.15; 0 = unfiltered), the unfiltered ones faint behind; the tilt target
    dashed on the roll and pitch panels when the recording has it. One legend for
    the figure, below the panels.
    """
    return _finish(trajectory_limits_figure(recording, limits, filter_tau_s=filter_tau_s),
                   path)


def trajectory_limits_figure(recording: Recording, limits: TrajectoryLimits, *,
                             filter_tau_s: float) -> Any:
    """Return the figure of :func:`trajectory_limits` (not saved)."""
    plt = _pyplot()
    t = recording.time_s
    lim = np.concatenate([limits.lower, limits.upper], axis=1)  # (N, 12)
    filtered = low_pass(t, lim, filter_tau_s) if filter_tau_s > 0 else lim
    fig, axes = plt.subplots(3, 2, figsize=(13, 9.5), sharex=True, layout='constrained')
    tilt = recording.signal('tilt_target')
    te, pe = envelope(t, recording.pose)
    _, le = envelope(t, lim)
    _, fe = envelope(t, filtered)
    for k, ax in enumerate(axes.T.reshape(-1)):
        s = _scale(k)
        if filter_tau_s > 0:
            ax.plot(te, le[:, k] * s, color='tab:red', alpha=0.25, lw=0.8,
                    label='limits, unfiltered')
            ax.plot(te, le[:, 6 + k] * s, color='tab:red', alpha=0.25, lw=0.8)
        ax.plot(te, fe[:, 6 + k] * s, color='tab:red', lw=1.4,
                label='upper limit' + (f' (low-pass {filter_tau_s:g} s)' if filter_tau_s > 0
                                       else ''))
        ax.plot(te, fe[:, k] * s, color='tab:blue', lw=1.4,
                label='lower limit' + (f' (low-pass {filter_tau_s:g} s)' if filter_tau_s > 0
                                       else ''))
        ax.plot(te, pe[:, k] * s, color='black', lw=1.2, label='platform')
        if tilt is not None and k in (3, 4):
            tt, tv = envelope(tilt[0], tilt[1][:, k - 3])
            ax.plot(tt, tv * s, color='tab:green', ls='--', lw=1.2, label='tilt target')
        ax.set_ylabel(DOF_LABELS[k])
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel('time [s]')
    _figure_legend(fig, axes, ncol=5)
    fig.suptitle(_title(recording, 'Platform trajectory and dynamic workspace limits')
                 + f'\nstroke +-{limits.settings.stroke_m:g} m, method {limits.settings.method}',
                 fontsize=10)
    return fig


def static_limits(recording: Recording, limits: TrajectoryLimits, path: Path) -> Path:
    """Write the Figs. 3.6 .. 3.8 form for one pose: each DOF's range around the pose.

    Bars from the lower to the upper limit with the pose marked, the neutral pose's
    range faint behind for comparison; translations in m, rotations in deg. The
    axes hold every bar and label with a margin.
    """
    return _finish(static_limits_figure(recording, limits), path)


def static_limits_figure(recording: Recording, limits: TrajectoryLimits) -> Any:
    """Return the figure of :func:`static_limits` (not saved)."""
    plt = _pyplot()
    pose = recording.pose[0]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), layout='constrained')
    for ax, ks, unit in ((axes[0], (0, 1, 2), 'm'), (axes[1], (3, 4, 5), 'deg')):
        extent = []
        for row, k in enumerate(ks):
            s = _scale(k)
            n_lo, n_up = limits.neutral_lower[k] * s, limits.neutral_upper[k] * s
            ax.barh(row, n_up - n_lo, left=n_lo, color='lightgrey', height=0.6,
                    label='range at the neutral pose')
            extent += [n_lo, n_up, pose[k] * s]
            lo, up = limits.lower[0, k] * s, limits.upper[0, k] * s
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
    feasible = bool(limits.feasible[0])
    text = (', '.join(f'{d} = {v:.4g} m' for d, v in zip(DOF_NAMES[:3], pose[:3])) + '; '
            + ', '.join(f'{d} = {math.degrees(v):.4g} deg' for d, v in zip(DOF_NAMES[3:],
                                                                           pose[3:])))
    fig.suptitle('Workspace limits of one pose: ' + text
                 + ('' if feasible else '\nTHE POSE IS OUTSIDE THE STROKE: no limits')
                 + f'\nstroke +-{limits.settings.stroke_m:g} m, method {limits.settings.method}',
                 fontsize=10)
    return fig


def command_vs_achieved(recording: Recording, path: Path) -> Path | None:
    """Write commanded (dashed) against achieved pose per DOF; None without a command."""
    command = recording.signal('pose_command')
    if command is None:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(13, 8), sharex=True, layout='constrained')
    te, pe = envelope(recording.time_s, recording.pose)
    tc, ce = envelope(command[0], command[1])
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
    fig.suptitle(_title(recording, 'Commanded and achieved platform pose'), fontsize=10)
    return _finish(fig, path)


def actuator_extensions(recording: Recording, path: Path, *, stroke_m: float,
                        usable_stroke_m: float, limit_stroke_m: float) -> Path | None:
    """Write the six actuator extensions against the stroke; None without extensions.

    Feedback solid, command dashed when recorded; lines at +-``stroke_m`` (physical),
    +-``usable_stroke_m`` and the stroke the limits used.
    """
    feedback = recording.signal('extensions')
    command = recording.signal('extensions_command')
    if feedback is None and command is None:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(13, 8), sharex=True, sharey=True,
                             constrained_layout=True)
    fb = envelope(*feedback) if feedback is not None else None
    cm = envelope(*command) if command is not None else None
    for i, ax in enumerate(axes.reshape(-1)):
        if cm is not None:
            ax.plot(cm[0], cm[1][:, i], color='tab:orange', ls='--', lw=1.0, label='command')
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
    fig.suptitle(_title(recording, 'Actuator extensions against the stroke'), fontsize=10)
    return _finish(fig, path)


def workspace_use(recording: Recording, limits: TrajectoryLimits, path: Path, *,
                  near_limit_fraction: float) -> Path:
    """Write per-DOF workspace use over time.

    Top: available range (upper - lower) in % of the DOF's range at the neutral
    pose (how much the other DOF restrict it). Above 100 % the other DOF have moved
    the platform to where this DOF has more room than at the neutral pose (case 1A:
    sway 103 % with the surge 0.25 m aft); the figure says so when it happens. Bottom:
    headroom to the nearer limit in % of the neutral range, with the near-limit
    threshold.
    """
    plt = _pyplot()
    t = recording.time_s
    neutral = limits.neutral_upper - limits.neutral_lower
    avail = (limits.upper - limits.lower) / neutral * 100.0
    head = np.fmin(recording.pose - limits.lower, limits.upper - recording.pose) / neutral
    te, ae = envelope(t, avail)
    _, he = envelope(t, head * 100.0)
    fig, axes = plt.subplots(2, 1, figsize=(12, 8), sharex=True, layout='constrained')
    for k, name in enumerate(DOF_NAMES):
        axes[0].plot(te, ae[:, k], lw=1.0, label=name)
        axes[1].plot(te, he[:, k], lw=1.0, label=name)
    axes[0].set_ylabel('available range\n[% of the neutral range]')
    axes[0].axhline(100.0, color='0.35', ls=':', lw=1.0, label='range at the neutral pose')
    if np.nanmax(avail, initial=0.0) > 100.5:
        axes[0].text(0.005, 0.98, 'above 100 %: the other DOF have moved the platform to where '
                     'this DOF has more room than at the neutral pose', fontsize=8,
                     transform=axes[0].transAxes, va='top', ha='left', color='0.25')
    axes[1].set_ylabel('headroom to the nearer limit\n[% of the neutral range]')
    axes[1].axhline(near_limit_fraction * 100.0, color='tab:red', ls='--', lw=1.0,
                    label=f'near-limit threshold {near_limit_fraction:.0%}')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0.0)
    _figure_legend(fig, axes, ncol=7)
    axes[1].set_xlabel('time [s]')
    fig.suptitle(_title(recording, 'Workspace use'), fontsize=10)
    return _finish(fig, path)


def inputs(recording: Recording, path: Path, *, gravity_mps2: float = 9.80665
           ) -> Path | None:
    """Write the Fig. 3.12 form: specific force, scaled specific force, platform accel.

    One panel per axis (x, y, z); the z panel shows the specific force's deviation
    from level flight, f_z + g, so its scale is that of the washout's heave
    acceleration. One legend for the figure. None unless the recording has
    ``aircraft/imu`` and at least one of the scaled-input / platform-acceleration
    diagnostics.
    """
    fig = inputs_figure(recording, gravity_mps2=gravity_mps2)
    return None if fig is None else _finish(fig, path)


def inputs_figure(recording: Recording, *, gravity_mps2: float = 9.80665) -> Any:
    """Return the figure of :func:`inputs` (not saved), or None without the signals."""
    imu = recording.signal('imu')
    scaled = recording.signal('scaled_input')
    accel = recording.signal('platform_acceleration')
    centroid = recording.signal('centroid_specific_force')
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
        for (ts, vs), label, style, color, is_force in series:
            v = vs[:, k] - level[k] if is_force else vs[:, k]
            te, ve = envelope(ts, v)
            wide = color == 'tab:blue'
            ax.plot(te, ve, ls=style, color=color, lw=3.0 if wide else 1.0,
                    alpha=0.45 if wide else 1.0, label=label)
        ax.set_ylabel(f'{axis} [m/s^2]' if k < 2 else
                      'z [m/s^2]\n(specific force: f_z + g)')
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time [s]')
    _figure_legend(fig, axes, ncol=2)
    fig.suptitle(_title(recording, 'Inputs: specific force (body FRD; z as the deviation '
                        'from 1 g) and platform acceleration (motion_base_ned)'), fontsize=10)
    return fig


def all_figures(recording: Recording, limits: TrajectoryLimits, out_dir: Path, *,
                filter_tau_s: float, stroke_m: float, usable_stroke_m: float,
                near_limit_fraction: float, gravity_mps2: float = 9.80665
                ) -> dict[str, str]:
    """Write every figure that the recording supports; return {key: file name}."""
    out: dict[str, str] = {}
    if recording.kind == 'pose':
        out['trajectory_limits'] = static_limits(recording, limits,
                                                 out_dir / 'trajectory_limits.png').name
        return out
    out['trajectory_limits'] = trajectory_limits(
        recording, limits, out_dir / 'trajectory_limits.png', filter_tau_s=filter_tau_s).name
    out['workspace_use'] = workspace_use(recording, limits, out_dir / 'workspace_use.png',
                                         near_limit_fraction=near_limit_fraction).name
    for key, written in (
            ('command_vs_achieved', command_vs_achieved(
                recording, out_dir / 'command_vs_achieved.png')),
            ('actuator_extensions', actuator_extensions(
                recording, out_dir / 'actuator_extensions.png', stroke_m=stroke_m,
                usable_stroke_m=usable_stroke_m, limit_stroke_m=limits.settings.stroke_m)),
            ('inputs', inputs(recording, out_dir / 'inputs.png', gravity_mps2=gravity_mps2))):
        if written is not None:
            out[key] = written.name
    return out
