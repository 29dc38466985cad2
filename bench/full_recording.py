# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the report on a 1-hour full recording against rosbags' own reading (issue 24).

The recording: one hour of recorded aircraft inputs at 60 Hz (a band-limited test
signal written as a CSV) through ``motion_cueing_offline --input-csv ... --out-bag``:
every node topic, about 1.9 million messages. It is made once and cached in
``out_dir/full_recording/`` (the CSV, its seed and size are in its name). In the same
run, each in a child process of its own: rosbags reads and deserialises every
message of the bag (``AnyReader.messages`` + ``deserialize``), and
``workspace_limits_report`` reports it; wall time and peak RSS (the child's own
``VmHWM``) of each. The same for a 2-hour recording of the same kind. Goals: report
wall <= 0.4 x rosbags' time, peak RSS <= 500 MB at both lengths and about equal
(within ``RSS_SAME_MB``).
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
LONG_S = 7200.0  # the second, longer recording: memory must not grow with the length
RSS_SAME_MB = 25.0  # "about equal": peak RSS of the two within this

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


def full_recording(cache: Path, duration_s: float = DURATION_S) -> tuple[Path, dict[str, Any]]:
    """Return (bag, how it was made), making it with motion_cueing_offline if not cached."""
    cache.mkdir(parents=True, exist_ok=True)
    stem = f'inputs_{RATE_HZ:g}hz_{duration_s:g}s_seed{SEED}'
    bag = cache / f'{stem}_bag'
    info_path = cache / f'{stem}.json'
    if bag.is_dir() and (bag / 'metadata.yaml').is_file() and info_path.is_file():
        return bag, json.loads(info_path.read_text())
    csv = input_csv(cache / f'{stem}.csv', duration_s=duration_s)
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


def _vm_hwm_mb(pid: int) -> float | None:
    """Return the process's peak resident set (``VmHWM``), MB, or None once it is gone."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as f:
            for line in f:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _child(argv: list[str]) -> tuple[float, float, str]:
    """Run a child process; return (wall s, its peak RSS MB, stdout).

    The peak is the child's own ``VmHWM``, read every 20 ms while it runs (monotonic, so
    the last reading misses at most the last 20 ms). Not ``wait4``'s ``ru_maxrss``: Linux
    carries the parent's peak over a fork into the child's, so a child of a bench process
    that has grown to 1.2 GB reports at least 1.2 GB whatever it used.
    """
    start = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Drain the pipes in threads so a chatty child never blocks on a full pipe.
    import threading

    chunks: dict[str, list[str]] = {'out': [], 'err': []}

    def drain(stream: Any, key: str) -> None:
        chunks[key].append(stream.read())

    threads = [threading.Thread(target=drain, args=(proc.stdout, 'out'), daemon=True),
               threading.Thread(target=drain, args=(proc.stderr, 'err'), daemon=True)]
    for t in threads:
        t.start()
    peak = 0.0
    while True:
        pid, status = os.waitpid(proc.pid, os.WNOHANG)
        if pid:
            break
        hwm = _vm_hwm_mb(proc.pid)
        if hwm is not None:
            peak = max(peak, hwm)
        time.sleep(0.02)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    for t in threads:
        t.join()
    out, err = ''.join(chunks['out']), ''.join(chunks['err'])
    if proc.returncode != 0:
        raise RuntimeError(f'{argv[1:3]} failed ({proc.returncode}): {err.strip()[-500:]}')
    return wall, peak, out


def _measure(bag: Path, report_dir: Path) -> dict[str, Any]:
    """Return rosbags' read and the report of one bag, one after the other (same load)."""
    rosbags_s, rosbags_rss, printed = _child([sys.executable, '-c', _ROSBAGS_READ, str(bag)])
    report_s, report_rss, _ = _child([sys.executable, '-m', 'workspace_limits.report.cli',
                                      str(bag), '--out', str(report_dir), '--quiet'])
    summary = json.loads((report_dir / 'summary.json').read_text())
    return {'bag': str(bag), 'bag_mb': round(sum(f.stat().st_size for f in bag.iterdir())
                                             / 1e6, 1),
            'messages': int(printed.split()[0]), 'pose_samples': summary['samples_used'],
            'duration_s': summary['duration_s'],
            'rosbags_read_deserialize_s': round(rosbags_s, 2),
            'rosbags_peak_rss_mb': round(rosbags_rss, 1),
            'report_wall_s': round(report_s, 2), 'report_peak_rss_mb': round(report_rss, 1),
            'report_to_rosbags_time_ratio': round(report_s / rosbags_s, 3),
            'findings': summary['finding_counts']}


def run(out_dir: Path) -> dict[str, Any]:
    """Run the benchmark; write out_dir/full_recording.json and return it.

    The hour, then the same kind of recording of ``LONG_S`` (two hours): the report's
    peak RSS of both shows whether its memory depends on the length.
    """
    out_dir = Path(out_dir)
    cache = out_dir / 'full_recording'
    bag, made = full_recording(cache)
    long_bag, _ = full_recording(cache, LONG_S)
    load_before = os.getloadavg()[0]
    hour = _measure(bag, cache / 'report')
    load_mid = os.getloadavg()[0]
    long = _measure(long_bag, cache / 'report_long')
    ratio = hour['report_to_rosbags_time_ratio']
    rss, rss_long = hour['report_peak_rss_mb'], long['report_peak_rss_mb']
    growth = rss_long - rss
    independent = max(rss, rss_long) <= RSS_GOAL_MB and abs(growth) <= RSS_SAME_MB
    result: dict[str, Any] = {
        **{k: v for k, v in hour.items()}, 'made_by': made['command'],
        'time_ratio_goal': TIME_RATIO_GOAL, 'time_ratio_goal_met': ratio <= TIME_RATIO_GOAL,
        'peak_rss_goal_mb': RSS_GOAL_MB, 'peak_rss_goal_met': rss <= RSS_GOAL_MB,
        'long': long,
        'long_peak_rss_growth_mb': round(growth, 1),
        'peak_rss_independent_of_length': independent,
        'load_average_1min_before': round(load_before, 2),
        'load_average_1min_between': round(load_mid, 2),
        'load_average_1min_after': round(os.getloadavg()[0], 2),
        'machine': platform.platform(), 'cpu_count': os.cpu_count(),
    }
    print(f'full recording ({hour["messages"]} messages, {hour["bag_mb"]:.0f} MB): report '
          f'{hour["report_wall_s"]:.1f} s = {ratio:.2f} x rosbags\' read '
          f'{hour["rosbags_read_deserialize_s"]:.1f} s (goal <= {TIME_RATIO_GOAL}: '
          f'{"met" if ratio <= TIME_RATIO_GOAL else "NOT met"}); peak RSS {rss:.0f} MB at '
          f'{hour["duration_s"] / 3600:.0f} h, {rss_long:.0f} MB at '
          f'{long["duration_s"] / 3600:.0f} h (goal <= {RSS_GOAL_MB:.0f} MB whatever the '
          f'length: {"met" if independent else "NOT met"}); {long["duration_s"] / 3600:.0f} h: '
          f'{long["report_to_rosbags_time_ratio"]:.2f} x rosbags', flush=True)
    (out_dir / 'full_recording.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench')), indent=2))
