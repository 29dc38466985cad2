# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the report's figures fed chunk by chunk: memory flat in the length (issue 24).

A synthetic recording at 60 Hz with every plotted signal (pose, its command, the
extensions fed back at 30 Hz and commanded, aircraft/imu, centroid and scaled specific
force, platform acceleration, tilt target) and its exact limits, of 1 hour and of 2
hours, made in memory (not measured). Each is fed to ``FigureSet`` in the report's
chunks (``WholeSource``: views, no copies) and its five figures written. Measured:
the wall time (untraced), then under ``tracemalloc`` the peak of what the figures
allocate on top of their input and what they hold after the last chunk. Goal: the
peak at 2 h no more than 10 % above the peak at 1 h (memory that does not grow with
the recording). Writes ``out_dir/figures.json``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import tempfile
import time
import tracemalloc
from typing import Any

import numpy as np

RATE_HZ = 60.0
HOURS = (1.0, 2.0)
GOAL_GROWTH = 1.10


def synthetic_recording(hours: float, params: Any, seed: int = 3) -> Any:
    """Return a bag-like Recording of ``hours`` at 60 Hz with every plotted signal."""
    from motion_cueing.model.kinematics import actuator_extensions
    from workspace_limits.io.load import Recording

    rng = np.random.default_rng(seed)
    n = int(hours * 3600 * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    amp = np.array([0.25, 0.2, 0.12, 0.08, 0.08, 0.15])  # m, rad
    pose = np.zeros((n, 6))
    for k in range(6):
        for f, a in ((0.011 * (k + 1), 0.6), (0.13 + 0.02 * k, 0.3), (0.7 + 0.1 * k, 0.1)):
            pose[:, k] += amp[k] * a * np.sin(2 * np.pi * f * t + rng.uniform(0, 6))
    pose[(n * 2) // 3, 2] -= 0.15  # isolated extremes a decimation must keep
    pose[n - 5, 5] += 0.3
    ext = np.concatenate([actuator_extensions(pose[s:s + 50_000], params.platform)
                          for s in range(0, n, 50_000)])
    imu = np.column_stack([np.sin(0.05 * t), 0.5 * np.cos(0.03 * t),
                           -params.gravity_mps2 + 0.3 * np.sin(0.2 * t), np.zeros((n, 3))])
    imu += rng.normal(0, 0.05, (n, 6))
    scaled = np.column_stack([0.5 * imu[:, :3], np.zeros((n, 3))])
    scaled[:, 2] = -params.gravity_mps2 + 0.5 * (imu[:, 2] + params.gravity_mps2)
    accel = np.clip(0.4 * np.gradient(np.gradient(pose[:, :3], t, axis=0), t, axis=0), -3, 3)
    rec = Recording(name=f'synthetic_{hours:g}h', kind='bag', source='/motion/platform_pose',
                    time_s=t, pose=pose, total_samples=n,
                    skipped={'non_finite': 0, 'fk_not_converged': 0})
    rec.signals.update({
        'pose_command': (t, np.roll(pose, 3, axis=0)), 'tilt_target': (t, 0.5 * pose[:, 3:5]),
        'extensions': (t[::2] + 0.004, ext[::2]), 'extensions_command': (t, ext),
        'imu': (t, imu), 'centroid_specific_force': (t, imu[:, :3] + 0.01),
        'scaled_input': (t, scaled), 'platform_acceleration': (t, accel)})
    return rec


def _feed(recording: Any, limits: Any, settings: Any, params: Any, out: Path
          ) -> tuple[dict[str, str], int]:
    """Feed the recording's chunks to a FigureSet, write its figures; return (files, held B)."""
    from workspace_limits.io.chunks import WholeSource
    from workspace_limits.report.figures import FigureSet, limits_rows

    source = WholeSource(recording)
    figs = FigureSet(source.info, limits.neutral_lower, limits.neutral_upper, settings,
                     filter_tau_s=settings.filter_tau_s, stroke_m=params.platform.stroke_m,
                     usable_stroke_m=params.platform.usable_stroke_m, near_limit_fraction=0.1,
                     gravity_mps2=params.gravity_mps2)
    row = 0
    for chunk in source.chunks():
        rows = slice(row, row + chunk.samples_used)
        figs.add(chunk, limits_rows(limits, rows))
        row = rows.stop
    held = tracemalloc.get_traced_memory()[0] if tracemalloc.is_tracing() else 0
    return figs.finish(out), held


def run(out_dir: Path) -> dict[str, Any]:
    """Run the benchmark; write out_dir/figures.json."""
    os.environ.setdefault('MPLBACKEND', 'Agg')
    import matplotlib.pyplot  # noqa: F401 - its import is not the figures' memory

    from motion_cueing.model.params import load_params
    from workspace_limits.compute import compute_limits, make_settings

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    params = load_params(None)
    settings = make_settings(params)
    result: dict[str, Any] = {'rate_hz': RATE_HZ, 'goal_peak_growth': GOAL_GROWTH}
    with tempfile.TemporaryDirectory(prefix='bench_figures_') as tmp:
        warm = synthetic_recording(0.01, params)  # numba kernels and matplotlib warmed up
        _feed(warm, compute_limits(warm, params, settings), settings, params, Path(tmp))
        for hours in HOURS:
            rec = synthetic_recording(hours, params)
            limits = compute_limits(rec, params, settings)
            start = time.perf_counter()
            files, _ = _feed(rec, limits, settings, params, Path(tmp))
            wall = time.perf_counter() - start
            tracemalloc.start()
            _, held = _feed(rec, limits, settings, params, Path(tmp))
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            key = f'{hours:g}h'
            result[key] = {'pose_samples': rec.samples_used, 'figures': sorted(files),
                           'wall_s': round(wall, 2), 'peak_mb': round(peak / 1e6, 1),
                           'held_after_last_chunk_mb': round(held / 1e6, 2)}
            print(f'figures of {key}: {result[key]}', flush=True)
            del rec, limits
    first, last = (result[f'{h:g}h'] for h in (HOURS[0], HOURS[-1]))
    result['figures_peak_mb_1h'] = first['peak_mb']
    result['figures_peak_mb_2h'] = last['peak_mb']
    result['figures_wall_s_1h'] = first['wall_s']
    result['peak_growth'] = round(last['peak_mb'] / first['peak_mb'], 3)
    result['goal_met'] = result['peak_growth'] <= GOAL_GROWTH
    (out_dir / 'figures.json').write_text(json.dumps(result, indent=2) + '\n')
    return result
