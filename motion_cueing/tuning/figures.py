# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Figures of a tuning run (matplotlib imported inside the functions)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from motion_cueing.model.params import DOF_NAMES, params_from_flat
from motion_cueing.tuning.objective import INFEASIBLE

_UNITS = ('m', 'm', 'm', 'deg', 'deg', 'deg')


def plot_convergence(history: Sequence[Sequence[float]], ax: Any = None) -> Any:
    """Objective of every evaluation (feasible dots, infeasible marks) and the best."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4.5))
    h = np.asarray(history, dtype=np.float64).reshape(-1, 3)
    n, value, best = h[:, 0], h[:, 1], h[:, 2]
    feasible = value < INFEASIBLE
    ax.plot(n[feasible], value[feasible], '.', color='tab:blue', alpha=0.5,
            label='evaluation (feasible)')
    if np.any(~feasible):
        ax.plot(n[~feasible], np.full(np.count_nonzero(~feasible), np.nan), 'x',
                color='tab:red')
        ax.text(0.99, 0.97, f'{np.count_nonzero(~feasible)} infeasible evaluations '
                '(not shown)', transform=ax.transAxes, ha='right', va='top',
                fontsize=8, color='tab:red')
    ok = best < INFEASIBLE
    ax.step(n[ok], best[ok], where='post', color='k', lw=1.5, label='best so far')
    ax.set_xlabel('evaluation')
    ax.set_ylabel('objective (mean over tuned scenarios)')
    ax.set_title('Tuning convergence')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', bbox_to_anchor=(1.0, 0.9), fontsize=8)
    return ax


def _worst(summary: Mapping[str, Any]) -> str:
    scen = summary['scenarios']
    return max(scen, key=lambda n: scen[n]['before']['objective'])


def _before_after_grid(ylabels: Sequence[str], draw: Callable[[Any, int, int], None],
                       title: str, *, legend_row: int, ncol: int) -> Any:
    """Six rows (one per DOF or channel) by two columns (before, after tuning).

    ``draw(ax, column, row)`` fills one panel; the legend of panel ``(legend_row, 0)``
    becomes the figure's one legend.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(ylabels), 2, figsize=(12, 11), sharex=True, sharey='row')
    for col, label in enumerate(('before', 'after')):
        for row, ylabel in enumerate(ylabels):
            ax = axes[row, col]
            draw(ax, col, row)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(ylabel)
            if row == 0:
                ax.set_title(f'{label} tuning')
        axes[-1, col].set_xlabel('time (s)')
    handles, labels = axes[legend_row, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='upper center', ncol=ncol, fontsize=9,
               bbox_to_anchor=(0.5, 0.995))
    fig.suptitle(title, y=0.965)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def plot_before_after(result_before: Any, result_after: Any, limits_before: Any,
                      limits_after: Any, title: str) -> Any:
    """Pose with its dynamic limits, before (left) and after (right) tuning."""
    runs = ((result_before, limits_before), (result_after, limits_after))

    def draw(ax: Any, col: int, d: int) -> None:
        res, lim = runs[col]
        t = res.time_s
        k = 1.0 if d < 3 else 180.0 / np.pi
        ax.plot(t, res.pose[:, d] * k, color='k', lw=1.2, label='achieved pose')
        ax.plot(t, lim.lower[:, d] * k, color='tab:blue', lw=0.9, label='lower limit')
        ax.plot(t, lim.upper[:, d] * k, color='tab:red', lw=0.9, label='upper limit')
        if d in (3, 4):
            ax.plot(t, res.tilt_target[:, d - 3] * k, '--', color='tab:green', lw=0.9,
                    label='tilt target')

    return _before_after_grid([f'{DOF_NAMES[d]} ({_UNITS[d]})' for d in range(6)], draw,
                              title, legend_row=3, ncol=4)


def plot_perception_before_after(pairs: Sequence[Any], title: str) -> Any:
    """Perceived airplane against simulator per channel, before (left) and after (right)."""
    from motion_cueing.perception.vestibular import CHANNEL_UNITS, CHANNELS

    def draw(ax: Any, col: int, k: int) -> None:
        pair = pairs[col]
        ax.plot(pair.time_s, pair.airplane[:, k], color='k', lw=1.2,
                label='airplane pilot (perceived)')
        ax.plot(pair.time_s, pair.simulator[:, k], color='tab:orange', lw=1.0,
                label='simulator pilot (perceived)')

    return _before_after_grid([f'{n} ({u})' for n, u in zip(CHANNELS, CHANNEL_UNITS)], draw,
                              title, legend_row=0, ncol=2)


def save_omct_sheet(out: Path, base_flat: Mapping[str, Any], tuned_flat: Mapping[str, Any],
                    algorithm: str, workers: int, *, scheduler: str | None = None
                    ) -> tuple[list[str], dict[str, Any]]:
    """Write omct_tuned.png: the OMCT sheet of the starting and the tuned parameters."""
    from motion_cueing.omct.analysis import run_omct
    from motion_cueing.omct.sheet import plot_sheet

    sheets: dict[str, Any] = {}
    for label, flat in (('start', base_flat), ('tuned', tuned_flat)):
        result = run_omct(params_from_flat(flat), algorithm, workers=workers,
                          scheduler=scheduler)
        sheets[label] = result[algorithm]
    plot_sheet(sheets, out / 'omct_tuned.png',
               title=f'OMCT, {algorithm} algorithm: starting (start) against tuned parameters')
    return ['omct_tuned.png'], sheets


def save_tuning_figures(out: Path, summary: Mapping[str, Any], base_flat: Mapping[str, Any],
                        tuned_flat: Mapping[str, Any], inputs: Sequence[Any]) -> list[str]:
    """Write convergence.png and before_after.png (worst scenario); return the names."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from motion_cueing.tuning.objective import run_scenario
    from workspace_limits.exact import dynamic_limits

    names: list[str] = []
    fig, ax = plt.subplots(figsize=(8, 4.5))
    plot_convergence(summary['search']['history'], ax)
    fig.tight_layout()
    fig.savefig(out / 'convergence.png', dpi=110)
    plt.close(fig)
    names.append('convergence.png')

    worst = _worst(summary)
    # ``inputs`` are in the order of ``summary['scenarios']`` (tuned, then held out): the
    # names there are what the user typed (a CSV's path), an input's name may differ.
    scenario = inputs[list(summary['scenarios']).index(worst)]
    runs = []
    for flat in (base_flat, tuned_flat):
        params = params_from_flat(flat)
        res = run_scenario(params, scenario)
        runs.append((res, dynamic_limits(res.pose, params.platform)))
    sc = summary['scenarios'][worst]
    title = (f'{worst}: objective {sc["before"]["objective"]:.3f} -> '
             f'{sc["after"]["objective"]:.3f} (worst scenario before tuning)')
    fig = plot_before_after(runs[0][0], runs[1][0], runs[0][1], runs[1][1], title)
    fig.savefig(out / 'before_after.png', dpi=100)
    plt.close(fig)
    names.append('before_after.png')
    from motion_cueing.tuning.objective import perceived_pair_of

    pairs = [perceived_pair_of(res, scenario, params_from_flat(flat))
             for (res, _), flat in zip(runs, (base_flat, tuned_flat))]
    fig = plot_perception_before_after(pairs, title)
    fig.savefig(out / 'before_after_perception.png', dpi=100)
    plt.close(fig)
    names.append('before_after_perception.png')
    return names
