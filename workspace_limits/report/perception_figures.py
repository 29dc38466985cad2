# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""``perception.png``: per channel the airplane's and the simulator's perceived cue.

One panel per channel (f_x, f_y, f_z + g in m/s^2; p, q, r in deg/s): the airplane
pilot's and the simulator pilot's perceived change from the 1 g rest, the band below
the perception threshold (grey: not felt) and the perception findings as shaded
spans. Long recordings are drawn as min/max envelopes per pixel column (peaks kept).
matplotlib is imported inside the function (core rule).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from motion_cueing.perception.vestibular import CHANNELS
from workspace_limits.criteria.perception import PerceptionComparison
from workspace_limits.report.figures import envelope

FloatArray = NDArray[np.float64]

KIND_COLOURS = {'false_cue': 'tab:red', 'spurious_cue': 'tab:pink',
                'missing_cue': 'tab:purple', 'tilt_perceived': 'tab:olive',
                'cue_lag': 'tab:cyan'}
LABELS = {'f_x': 'f_x [m/s^2]', 'f_y': 'f_y [m/s^2]', 'f_z': 'f_z + g [m/s^2]',
          'p': 'p [deg/s]', 'q': 'q [deg/s]', 'r': 'r [deg/s]'}


def plot_perception(cmp: PerceptionComparison, findings: Sequence[dict[str, Any]],
                    path: Path, *, title: str = '') -> Path:
    """Draw the six channels and save the figure at ``path``; return it."""
    # Long recordings: the min/max per pixel column (every peak stays drawn).
    te, both = envelope(cmp.time_s, np.concatenate([cmp.airplane_cue, cmp.simulator_cue],
                                                   axis=1))
    return plot_perception_series(te, both[:, 0:6], both[:, 6:12], cmp.threshold, cmp.dt_s,
                                  findings, path, title=title)


def plot_perception_series(time_s: FloatArray, airplane_cue: FloatArray,
                           simulator_cue: FloatArray, threshold: FloatArray, dt_s: float,
                           findings: Sequence[dict[str, Any]], path: Path, *,
                           title: str = '') -> Path:
    """Draw :func:`plot_perception` from series already decimated (envelopes keep peaks).

    ``time_s`` (M,), ``airplane_cue``, ``simulator_cue`` (M, 6): the perceived change
    from the 1 g rest (a min/max envelope or the samples), ``threshold`` (6,),
    ``dt_s`` the grid step (the shortest span drawn for a finding).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    t = time_s
    fig, axes = plt.subplots(3, 2, figsize=(13, 9), sharex=True)
    order = [(0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1)]
    kinds_seen: list[str] = []
    for k, name in enumerate(CHANNELS):
        ax = axes[order[k]]
        scale = math.degrees(1.0) if k >= 3 else 1.0
        a = airplane_cue[:, k] * scale
        s = simulator_cue[:, k] * scale
        th = float(threshold[k]) * scale
        ax.axhspan(-th, th, color='0.88', zorder=0)
        for f in findings:
            if f.get('dof') != name or 't_end_s' not in f or 'runs' in f:
                continue  # ('runs': the "N more runs" summary, not one span to shade)
            colour = KIND_COLOURS.get(f['kind'], 'tab:gray')
            if f['kind'] == 'cue_lag':
                ax.axvspan(f['t_s'], f['t_end_s'], ymin=0.0, ymax=0.05, color=colour,
                           alpha=0.8, zorder=1)
            else:
                ax.axvspan(f['t_s'], max(f['t_end_s'], f['t_s'] + dt_s), color=colour,
                           alpha=0.25, zorder=1)
            if f['kind'] not in kinds_seen:
                kinds_seen.append(f['kind'])
        ax.plot(t, a, color='tab:blue', lw=1.6, label='airplane pilot', zorder=3)
        ax.plot(t, s, color='tab:orange', lw=1.3, label='simulator pilot', zorder=4)
        ax.set_ylabel(LABELS[name])
        top = max(float(np.max(np.abs(np.concatenate([a, s])), initial=0.0)), 2.0 * th)
        ax.set_ylim(-1.1 * top, 1.1 * top)
        ax.grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel('time [s]')
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles.append(Patch(color='0.88', label='below the perception threshold'))
    handles += [Patch(color=KIND_COLOURS.get(kind, 'tab:gray'), alpha=0.5, label=kind)
                for kind in kinds_seen]
    fig.legend(handles=handles, loc='upper center', ncol=min(len(handles), 6),
               frameon=False, bbox_to_anchor=(0.5, 0.965))
    fig.suptitle(title or 'Perceived motion', y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
