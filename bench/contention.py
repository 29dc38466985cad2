# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The cueing node under contention: two busy processes beside it, 250 Hz input (issue 24).

Two processes that only burn CPU run on the machine (2 cores here) while the driver of
:mod:`bench.nodes` feeds ``cueing_node`` at 250 Hz from another process. A node
starved of CPU must not build a backlog: it steps to the newest input and counts the
ones it skipped (``skipped_inputs`` on motion/diagnostics/cueing_state). Goals:
p99 latency (input stamp to command received) <= 20 ms, skipped inputs counted.
Writes out_dir/contention.json.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import numpy as np

RATE_HZ = 250.0
BUSY_PROCESSES = 2
P99_GOAL_MS = 20.0


def run(out_dir: Path, *, duration_s: float = 20.0) -> dict[str, Any]:
    """Run the benchmark; write out_dir/contention.json and return it."""
    from domain_coordinator import domain_id

    from bench.nodes import _drive, _percentile, counted, print_goals, stall_episodes

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    load_before = os.getloadavg()[0]
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(BUSY_PROCESSES)]
    try:
        with domain_id() as did:
            env['ROS_DOMAIN_ID'] = str(did)
            part = _drive(did, duration_s, env, out_dir / 'contention_cueing.log', 'cueing',
                          rate_hz=RATE_HZ)
    finally:
        for proc in busy:  # only the processes started here, by their handle
            proc.kill()
            proc.wait()
    lat = part['latency_ms']
    state = part['cueing_state']
    skipped = counted(part, 'skipped_inputs')  # during the measured inputs only
    p99 = _percentile(lat, 99)
    result: dict[str, Any] = {
        'input_rate_hz': round(part['n_sent'] / part['elapsed_s'], 2),
        'busy_processes': BUSY_PROCESSES, 'cpu_count': os.cpu_count(),
        'messages_sent': part['n_sent'], 'commands_received': part['n_received'],
        'inputs_skipped_by_node': skipped,
        'backlog_events': counted(part, 'backlog_events'),
        'node_steps': counted(part, 'steps'),
        'stale_events': counted(part, 'stale_events'),
        'unanswered_not_skipped': part['n_sent'] - part['n_received'] - max(skipped, 0),
        'latency_p50_ms': _percentile(lat, 50), 'latency_p99_ms': p99,
        'latency_max_ms': round(float(np.max(lat)), 3) if lat.size else None,
        'latency_p99_goal_ms': P99_GOAL_MS,
        'stall_episodes_over_20ms': stall_episodes(lat)[0] if lat.size else None,
        'cueing_cpu_percent': round(part['cpu_percent'], 1),
        'bare_process_stalls_over_20ms': part['probe']['gaps'],
        'load_average_1min_before': round(load_before, 2),
        'load_average_1min_after': round(os.getloadavg()[0], 2),
        'cueing_state_at_end': state,
    }
    (out_dir / 'contention.json').write_text(json.dumps(result, indent=2) + '\n')
    print_goals(f'cueing_node at {RATE_HZ:g} Hz beside {BUSY_PROCESSES} busy processes', [
        ('p99 latency, ms', p99, P99_GOAL_MS, f'max {result["latency_max_ms"]} ms'),
        ('inputs neither answered nor counted as skipped', result['unanswered_not_skipped'],
         0, f'{skipped} skipped by the node in {result["backlog_events"]} backlog events'),
    ], load_before, result['load_average_1min_after'])
    return result


if __name__ == '__main__':
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench')), indent=2))
