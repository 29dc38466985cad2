# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the report on a 1-hour full recording against rosbags' own reading (issue 24).

The recording: one hour of recorded aircraft inputs at 60 Hz (a band-limited test
signal written as a CSV) through ``motion_cueing_offline --input-csv ... --out-bag``:
every node topic, about 1.9 million messages. It is made once and cached in
``out_dir/full_recording/`` (the CSV, its seed and size are in its name). In the same
run, each in a child process of its own: rosbags reads and deserialises every
message of the bag (``AnyReader.messages`` + ``deserialize``), and
``workspace_limits_report`` reports it; wall time and peak RSS (``wait4`` of that
child) of each. Goals: report wall <= 0.4 x rosbags' time, peak RSS <= 500 MB.
Writes ``out_dir/full_recording.json``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

RATE_HZ = 60.0
DURATION_S = 3600.0
SEED = 24
TIME_RATIO_GOAL = 0.4
RSS_GOAL_MB = 500.0

_ROSBAGS_READ = """
import sys, time
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from pathlib import Path
start = time.perf_counter()
n = 0
with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
    for conn, _t, raw in r.messages():
        r.deserialize(raw, conn.msgtype)
        n += 1
print(n, time.perf_counter() - start)
"""


def input_csv(path: Path, *, rate_hz: float = RATE_HZ, duration_s: float = DURATION_S,
              seed: int = SEED) -> Path:
    """Write recorded-input CSV ``time_s,f_x,f_y,f_z,p,q,r``: slow sines plus gusts.

    Plausible for the cueing node's checks: |f| well below 100 m/s^2, rates below
    10 rad/s.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * rate_hz))
    t = np.arange(n) / rate_hz
    amp = np.array([1.5, 0.8, 0.6, 0.05, 0.05, 0.04])
    cols = np.zeros((n, 6))
    for k in range(6):
        for _ in range(5):
            f = rng.uniform(0.005, 0.4)
            cols[:, k] += amp[k] / 5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    cols[:, 2] -= 9.80665
    data = np.concatenate([t[:, None], cols], axis=1)
    np.savetxt(path, data, delimiter=',', header='time_s,f_x,f_y,f_z,p,q,r', comments='',
               fmt='%.9g')
    return path


def full_recording(cache: Path) -> tuple[Path, dict[str, Any]]:
    """Return (bag, how it was made), making it with motion_cueing_offline if not cached."""
    cache.mkdir(parents=True, exist_ok=True)
    stem = f'inputs_{RATE_HZ:g}hz_{DURATION_S:g}s_seed{SEED}'
    bag = cache / f'{stem}_bag'
    info_path = cache / f'{stem}.json'
    if bag.is_dir() and (bag / 'metadata.yaml').is_file() and info_path.is_file():
        return bag, json.loads(info_path.read_text())
    csv = input_csv(cache / f'{stem}.csv')
    start = time.perf_counter()
    # Only the bag is kept (the offline run's signals.csv of an hour is 240 MB).
    with tempfile.TemporaryDirectory(prefix='offline_', dir=cache) as offline:
        proc = subprocess.run([sys.executable, '-m', 'motion_cueing.offline.cli',
                               '--input-csv', str(csv), '--set', f'rate_hz={RATE_HZ}',
                               '--out', offline, '--out-bag', str(bag)],
                              capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f'motion_cueing_offline failed: {proc.stderr.strip()}')
    info = {'made_s': time.perf_counter() - start,
            'command': f'motion_cueing_offline --input-csv {csv.name} --set rate_hz={RATE_HZ} '
                       f'--out-bag {bag.name}'}
    info_path.write_text(json.dumps(info, indent=2) + '\n')
    return bag, info


def _child(argv: list[str]) -> tuple[float, float, str]:
    """Run a child process; return (wall s, its peak RSS MB, stdout)."""
    start = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    out = proc.stdout.read() if proc.stdout else ''
    err = proc.stderr.read() if proc.stderr else ''
    if proc.returncode != 0:
        raise RuntimeError(f'{argv[1:3]} failed ({proc.returncode}): {err.strip()[-500:]}')
    return wall, usage.ru_maxrss / 1024.0, out


def run(out_dir: Path) -> dict[str, Any]:
    """Run the benchmark; write out_dir/full_recording.json and return it."""
    out_dir = Path(out_dir)
    bag, made = full_recording(out_dir / 'full_recording')
    bag_mb = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
    load_before = os.getloadavg()[0]
    rosbags_s, rosbags_rss, printed = _child([sys.executable, '-c', _ROSBAGS_READ, str(bag)])
    n_messages = int(printed.split()[0])
    report_dir = out_dir / 'full_recording' / 'report'
    report_s, report_rss, _ = _child([sys.executable, '-m', 'workspace_limits.report.cli',
                                      str(bag), '--out', str(report_dir), '--quiet'])
    summary = json.loads((report_dir / 'summary.json').read_text())
    ratio = report_s / rosbags_s
    result: dict[str, Any] = {
        'bag': str(bag), 'bag_mb': round(bag_mb, 1), 'messages': n_messages,
        'pose_samples': summary['samples_used'], 'duration_s': summary['duration_s'],
        'made_by': made['command'],
        'rosbags_read_deserialize_s': round(rosbags_s, 2),
        'rosbags_peak_rss_mb': round(rosbags_rss, 1),
        'report_wall_s': round(report_s, 2),
        'report_peak_rss_mb': round(report_rss, 1),
        'report_to_rosbags_time_ratio': round(ratio, 3),
        'time_ratio_goal': TIME_RATIO_GOAL, 'time_ratio_goal_met': ratio <= TIME_RATIO_GOAL,
        'peak_rss_goal_mb': RSS_GOAL_MB, 'peak_rss_goal_met': report_rss <= RSS_GOAL_MB,
        'findings': summary['finding_counts'],
        'load_average_1min_before': round(load_before, 2),
        'load_average_1min_after': round(os.getloadavg()[0], 2),
        'machine': platform.platform(), 'cpu_count': os.cpu_count(),
    }
    print(f'full recording ({n_messages} messages, {bag_mb:.0f} MB): report {report_s:.1f} s '
          f'= {ratio:.2f} x rosbags\' read {rosbags_s:.1f} s (goal <= {TIME_RATIO_GOAL}: '
          f'{"met" if ratio <= TIME_RATIO_GOAL else "NOT met"}); peak RSS {report_rss:.0f} MB '
          f'(goal <= {RSS_GOAL_MB:.0f}: {"met" if report_rss <= RSS_GOAL_MB else "NOT met"})',
          flush=True)
    (out_dir / 'full_recording.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench')), indent=2))
