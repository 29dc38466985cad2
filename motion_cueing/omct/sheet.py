# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Figures of the OMCT in the literature's form (matplotlib imported inside)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

_STYLE = {'adaptive': dict(color='tab:blue', marker='o'),
          'classical': dict(color='tab:red', marker='s'),
          'mpc': dict(color='tab:green', marker='^')}
_MARKERS = ('o', 's', '^', 'v', 'D')


def sheet_gain(entry: Mapping[str, Any]) -> tuple[list[float], str]:
    """Return (the gains the sheet draws for a test, their axis unit).

    Tests 7 and 8 (rotation -> specific force) relative to g, the aircraft's own
    (m/s^2)/rad: 1 is a cue as large as the airplane's; the others in their units.
    """
    if 'gain_relative_to_g' in entry:
        return list(entry['gain_relative_to_g']), 'relative to g (aircraft = 1)'
    return list(entry['gain']), str(entry.get('gain_units', ''))


def plot_sheet(result: Mapping[str, Any], path: str | Path, *, title: str = '') -> Path:
    """
    Write the OMCT sheet: per test a gain panel (log-log) above a phase panel.

    ``result`` is :func:`motion_cueing.omct.analysis.run_omct`'s dict; every algorithm in it
    is drawn on the same panels. Tests 1-5 in the upper half, 6-10 in the lower; tests 7
    and 8 relative to g (:func:`sheet_gain`).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    numbers = sorted({int(k) for per in result.values() for k in per})
    ncol = min(5, len(numbers))
    nrow_tests = (len(numbers) + ncol - 1) // ncol
    fig, axes = plt.subplots(2 * nrow_tests, ncol, figsize=(3.4 * ncol, 4.6 * nrow_tests),
                             squeeze=False, sharex=True)
    for i, number in enumerate(numbers):
        r, c = divmod(i, ncol)
        ax_g, ax_p = axes[2 * r, c], axes[2 * r + 1, c]
        for j, (alg, per) in enumerate(result.items()):
            entry = per.get(str(number))
            if entry is None:
                continue
            style = dict(_STYLE.get(alg, {'marker': _MARKERS[j % len(_MARKERS)]}),
                         markersize=3.5, linewidth=1.2)
            w = entry['frequencies_radps']
            gain, units = sheet_gain(entry)
            ax_g.loglog(w, gain, label=alg, **style)
            ax_p.semilogx(w, entry['phase_deg'], **style)
            name = entry['name']
            if 'gain_relative_to_g' in entry:
                ax_g.axhline(1.0, color='0.5', linewidth=0.8, linestyle=':')
        ax_g.set_title(f'{number}: {name.replace("_", " ")}', fontsize=9)
        ax_g.set_ylabel(f'gain, {units}', fontsize=8)
        ax_p.set_ylabel('phase, deg', fontsize=8)
        ax_p.set_xlabel('frequency, rad/s', fontsize=8)
        for ax in (ax_g, ax_p):
            ax.grid(True, which='both', linewidth=0.3)
            ax.tick_params(labelsize=7)
        lo, hi = ax_p.get_ylim()
        ax_p.set_ylim(min(lo, -90.0), max(hi, 90.0))
        if i == 0:
            ax_g.legend(fontsize=8)
    for j in range(len(numbers), nrow_tests * ncol):
        r, c = divmod(j, ncol)
        axes[2 * r, c].set_visible(False)
        axes[2 * r + 1, c].set_visible(False)
    fig.suptitle(title or 'Objective Motion Cueing Test: simulator output / aircraft input '
                 'at the pilot reference point', fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_distortion(result: Mapping[str, Any], path: str | Path) -> Path:
    """Write the distortion (RMS outside the fundamental / RMS) per test and frequency."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    algs = list(result)
    fig, axes = plt.subplots(1, len(algs), figsize=(5.5 * len(algs), 3.8), squeeze=False,
                             sharey=True)
    cmap = plt.get_cmap('tab10')
    for ax, alg in zip(axes[0], algs):
        for k, (number, entry) in enumerate(sorted(result[alg].items(),
                                                   key=lambda kv: int(kv[0]))):
            ax.semilogx(entry['frequencies_radps'], entry['distortion'], marker='.',
                        color=cmap(k % 10), label=f'{number} {entry["name"]}')
        ax.set_title(f'{alg}: distortion', fontsize=9)
        ax.set_xlabel('frequency, rad/s', fontsize=8)
        ax.grid(True, which='both', linewidth=0.3)
    axes[0, 0].set_ylabel('RMS outside the fundamental / RMS', fontsize=8)
    axes[0, -1].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
