# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the report's perception section: memory and time, whole arrays vs chunks.

On a generated recording of 1 and of 2 hours (poses at 60 Hz with a jittered time
base, so the poses are resampled; aircraft imu at 100 Hz; the tilt rate; cues of
every kind), the perception section computed the old way over the whole arrays
(``add_perception_whole``) and chunk by chunk (``add_perception``: the
``PerceptionSection`` over ``WholeSource`` chunks of 32 768 poses), without the
figure: the Python heap's peak while it runs (``tracemalloc``, the recording itself
excluded: it is built before) and the wall time of a separate untraced run. Goal
(issue 24): what the section holds does not grow with the recording. Writes
``perception_memory.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import tempfile
import time
import tracemalloc
from typing import Any, Callable

import numpy as np

from motion_cueing.model.params import load_params
from workspace_limits.io.load import Recording

RATE_HZ = 60.0
HOURS = (1.0, 2.0)


def recording(hours: float, seed: int = 0) -> Recording:
    """Return a synthetic recording of ``hours`` with poses, imu and the tilt rate."""
    g = 9.80665
    rng = np.random.default_rng(seed)
    n = int(hours * 3600.0 * RATE_HZ)
    t = np.arange(n) / RATE_HZ + rng.uniform(-0.3, 0.3, n) / RATE_HZ
    pose = np.zeros((n, 6))
    pose[:, 0] = 0.25 * np.sin(2.0 * (t - 0.5))
    pose[:, 1] = -0.15 * np.sin(1.7 * t)
    pose[:, 3] = 0.15 * np.sin(0.8 * t)
    pose[:, 5] = np.angle(np.exp(1j * (3.3 * np.sin(0.08 * t) + 0.1 * np.sin(1.5 * t))))
    it = np.arange(-0.5, hours * 3600.0 + 0.5, 0.01)
    imu = np.zeros((it.size, 6))
    imu[:, 0] = -np.sin(2.0 * it)
    imu[:, 1] = -0.6 * np.sin(1.7 * it)
    imu[:, 2] = -g + 0.8 * (np.sin(0.9 * it) > 0.5)
    imu[:, 4] = 0.1 * np.sin(1.3 * it)
    imu[:, 5] = 0.264 * np.cos(0.08 * (it + 0.5)) + 0.15 * np.cos(1.5 * (it + 0.5))
    gate = (np.sin(0.2 * t) > -0.3).astype(float)
    signals = {'imu': (it, imu),
               'tilt_rate': (t, np.stack([0.12 * np.cos(0.8 * t) * gate, np.zeros(n)], 1))}
    return Recording(name='bench', kind='bag', source='motion/platform_pose', time_s=t,
                     pose=pose, t0_ns=0, total_samples=n, skipped={}, topics={},
                     signals=signals, timeline={}, span_s=(-math.inf, math.inf))


def _measure(fn: Callable[..., Any], rec: Recording, params: Any) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        summary: dict[str, Any] = {'findings': [], 'finding_counts': {}}
        fn(rec, params, Path(tmp), summary, figures=False)
        wall = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        tracemalloc.start()
        fn(rec, params, Path(tmp), {'findings': [], 'finding_counts': {}}, figures=False)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return {'wall_s': round(wall, 2), 'peak_heap_mb': round(peak / 1e6, 1),
            'findings': len(summary['findings'])}


def run(out: Path) -> dict[str, Any]:
    """Measure both ways at each length; write ``perception_memory.json``."""
    from workspace_limits.report.perception import add_perception, add_perception_whole

    params = load_params()
    result: dict[str, Any] = {}
    for hours in HOURS:
        rec = recording(hours)
        row = {'poses': rec.samples_used,
               'whole': _measure(add_perception_whole, rec, params),
               'chunks': _measure(add_perception, rec, params)}
        result[f'{hours:g}h'] = row
        del rec
    first, last = (result[f'{h:g}h']['chunks']['peak_heap_mb'] for h in (HOURS[0], HOURS[-1]))
    result['chunks_peak_growth_mb'] = round(last - first, 1)
    for hours in HOURS:
        row = result[f'{hours:g}h']
        result[f'whole_peak_mb_{hours:g}h'] = row['whole']['peak_heap_mb']
        result[f'chunks_peak_mb_{hours:g}h'] = row['chunks']['peak_heap_mb']
        result[f'whole_s_{hours:g}h'] = row['whole']['wall_s']
        result[f'chunks_s_{hours:g}h'] = row['chunks']['wall_s']
    (out / 'perception_memory.json').write_text(json.dumps(result, indent=2) + '\n')
    return result
