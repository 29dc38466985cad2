# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Pose error of the cueing loop against its rate, for both input holds.

A smooth analytic input on all six channels (level flight until t = 0, then a
smooth onset; the same as test/model/test_input_hold.py) is run through
``CueingPipeline`` at 15 .. 240 Hz with ``input_hold`` first_order and zero_order;
the error is the largest pose difference (any DOF, m or rad) from a 3840 Hz
first-order run at the common sample times, over 12 s. The measured order is the
least-squares slope of log(error) against log(rate). With a measured angular
acceleration and with the backward difference of the rates.

Writes out_dir/input_hold.json and out_dir/input_hold_order.png;
``python -m bench.input_hold --figure docs/img/input_hold_order.png`` regenerates
the docs/configuration.md figure only.
"""

from __future__ import annotations

import json
from pathlib import Path
import sys
from typing import Any

import numpy as np

RATES_HZ = (15.0, 30.0, 60.0, 120.0, 240.0)
REFERENCE_HZ = 3840.0
DURATION_S = 12.0
HOLDS = ('first_order', 'zero_order')


def _input(t: np.ndarray, g: float = 9.80665) -> tuple[np.ndarray, np.ndarray]:
    s = np.sin(np.pi * np.clip(t, 0.0, None) / 4.0) ** 2
    f = np.stack([2.5 * s * np.sin(0.8 * t) + 1.0 * s, 1.2 * s * np.sin(0.5 * t + 0.3),
                  -g + 0.8 * s * np.sin(1.1 * t)], axis=-1)
    w = np.stack([0.08 * s * np.sin(0.9 * t), 0.05 * s * np.sin(0.6 * t + 1.0),
                  0.06 * s * np.sin(0.4 * t)], axis=-1)
    return f, w


def _poses(hold: str, rate_hz: float, measured_omega_dot: bool) -> np.ndarray:
    from motion_cueing.model.cueing import CueingPipeline
    from motion_cueing.model.params import params_from_flat

    pipe = CueingPipeline(params_from_flat({'input_hold': hold}))
    t = np.arange(int(round(DURATION_S * rate_hz)) + 1) / rate_hz
    f, w = _input(t)
    h = 1e-5
    wd = (_input(t + h)[1] - _input(t - h)[1]) / (2.0 * h)
    return np.array([pipe.step(f[k], w[k], 1.0 / rate_hz,
                               wd[k] if measured_omega_dot else None).pose_command
                     for k in range(t.size)])


def errors() -> dict[str, dict[str, list[float]]]:
    """Return {omega_dot mode: {hold: [max pose error per rate]}}."""
    res: dict[str, dict[str, list[float]]] = {}
    for mode, measured in (('measured_omega_dot', True), ('backward_difference', False)):
        ref = _poses('first_order', REFERENCE_HZ, measured)
        res[mode] = {hold: [float(np.max(np.abs(_poses(hold, r, measured)
                                                - ref[::int(REFERENCE_HZ / r)])))
                            for r in RATES_HZ] for hold in HOLDS}
    return res


def order(errs: list[float]) -> float:
    """Least-squares slope of -log(error) against log(rate)."""
    return float(-np.polyfit(np.log(RATES_HZ), np.log(errs), 1)[0])


def plot(errs: dict[str, dict[str, list[float]]], path: Path) -> None:
    """Write the error-against-rate figure (log-log) for both holds."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from matplotlib.ticker import NullFormatter

    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    rates = np.array(RATES_HZ)
    colors = {'first_order': 'tab:blue', 'zero_order': 'tab:red'}
    labels = {'first_order': 'first_order (trapezoid, default)',
              'zero_order': "zero_order (the seed's hold)"}
    for mode, style in (('measured_omega_dot', '-o'), ('backward_difference', '--x')):
        for hold in HOLDS:
            e = errs[mode][hold]
            extra = 'measured angular acc.' if mode == 'measured_omega_dot' else \
                'backward difference'
            ax.loglog(rates, e, style, color=colors[hold], ms=5,
                      label=f'{labels[hold]}, {extra}: order {order(e):.2f}')
    for slope, hold in ((1, 'zero_order'), (2, 'first_order')):
        e0 = errs['measured_omega_dot'][hold][0] * 1.8
        ax.loglog(rates, e0 * (rates[0] / rates) ** slope, ':', color='0.5', lw=1)
        ax.annotate(f'slope -{slope}', (rates[-1], e0 * (rates[0] / rates[-1]) ** slope),
                    textcoords='offset points', xytext=(4, 0), fontsize=8, color='0.4')
    ax.set_xticks(rates, [f'{r:.0f}' for r in rates])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlim(12.0, 420.0)
    ax.set_xlabel('cueing rate, Hz')
    ax.set_ylabel('max pose error vs 3840 Hz reference, m or rad')
    ax.set_title('Cueing pose error against rate, smooth 6-channel input, 12 s')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7, loc='upper center', bbox_to_anchor=(0.5, -0.14), ncol=1)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out_dir: Path) -> dict[str, Any]:
    """Run the sweep; write out_dir/input_hold.json and input_hold_order.png."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    errs = errors()
    plot(errs, out_dir / 'input_hold_order.png')
    result: dict[str, Any] = {
        'rates_hz': list(RATES_HZ), 'reference_hz': REFERENCE_HZ, 'duration_s': DURATION_S,
        'max_pose_error': errs,
        'order_first_order': round(order(errs['measured_omega_dot']['first_order']), 3),
        'order_zero_order': round(order(errs['measured_omega_dot']['zero_order']), 3),
        'order_first_order_backward_difference':
            round(order(errs['backward_difference']['first_order']), 3),
        'order_zero_order_backward_difference':
            round(order(errs['backward_difference']['zero_order']), 3),
        'figures': ['input_hold_order.png'],
    }
    (out_dir / 'input_hold.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    if len(sys.argv) == 3 and sys.argv[1] == '--figure':
        plot(errors(), Path(sys.argv[2]))
    elif len(sys.argv) <= 2 and not sys.argv[1:2] == ['--help']:
        print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench')),
                         indent=2))
    else:
        print('usage: python -m bench.input_hold [OUT_DIR] | --figure PNG')
        sys.exit(0 if sys.argv[1:2] == ['--help'] else 2)
