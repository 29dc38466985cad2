# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of motion_monitor_node: CPU at 100 Hz input and the latency of a finding.

Case 1B's signal is run offline through the closed loop at 100 Hz; a driver in this
process publishes its pose, commanded pose, actuator commands and tilt target at
100 Hz in real time (scenario stamps) to ``motion_monitor_node`` running as its own
process, and takes the findings back. CPU = the node process's user + system time
over the wall time of the run. Latency of a finding = the wall time it arrived
minus the wall time the sample at which its criterion was first met was published;
"first met" is the first 0.05 s step at which the report's criteria run on the
recording so far (the offline report of the prefix) give the finding: the report's
start time plus the criterion's own minimum duration (``tilt_min_duration_s`` for a
tilt hold), and for the whole-span tracking figures the moment the samples so far
show it. The published findings are also matched against the report's findings of
the same samples. Writes out_dir/monitor.json.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

RATE_HZ = 100.0
MET_GRID_S = 0.05


def _offline(duration_s: float) -> tuple[Any, list[dict[str, Any]], list[float]]:
    """Return (simulation result, report findings, first-met time of each finding)."""
    from motion_cueing.model.params import load_params
    from motion_cueing.flight.signals import case_signal
    from motion_cueing.offline.simulation import run_signal
    from workspace_limits.io.writer import simulation_to_bag
    from workspace_limits.compute import compute_limits, make_settings
    from workspace_limits.criteria import run_criteria
    from workspace_limits.criteria.context import context_from_recording
    from workspace_limits.io.load import load_bag
    from workspace_limits.report.summary import evaluate

    params = load_params(None)
    case = params.case('1B')
    res = run_signal(params, case_signal(case, params), RATE_HZ, duration_s,
                     case.command_stroke_m, name='1B_100hz')
    with tempfile.TemporaryDirectory() as tmp:
        rec = load_bag(simulation_to_bag(res, Path(tmp) / 'b'), params.platform)
    limits = compute_limits(rec, params, make_settings(params))
    findings = evaluate(rec, limits, None, params)['findings']
    ctx = context_from_recording(rec, limits, None, params)
    met = []
    for f in findings:
        t = MET_GRID_S
        while t <= duration_s + MET_GRID_S:
            found, _ = run_criteria(ctx.window(-math.inf, t))
            if any(g['kind'] == f['kind'] and g['dof'] == f['dof'] for g in found):
                break
            t += MET_GRID_S
        met.append(t)
    return res, findings, met


def _drive(res: Any, env: dict[str, str], domain: int, log_path: Path) -> dict[str, Any]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, Vector3Stamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from bench.nodes import _cpu_s, _spin, stop_process
    from motion_cueing.nodes import common, msgs

    log = log_path.open('w')
    proc = subprocess.Popen([sys.executable, '-m', 'motion_cueing.nodes.motion_monitor_node',
                             '--ros-args', '-p', 'summary_period_s:=1.0'], env=env,
                            stdout=log, stderr=subprocess.STDOUT)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node('bench_monitor_driver', context=ctx)
    qos = common.stream_qos()
    pubs = {name: node.create_publisher(cls, topic, qos) for name, cls, topic in (
        ('pose', PoseStamped, common.PLATFORM_POSE_TOPIC),
        ('command', PoseStamped, common.PLATFORM_COMMAND_TOPIC),
        ('ext', JointState, common.ACTUATOR_COMMAND_TOPIC),
        ('tilt', Vector3Stamped, common.DIAG_TILT_TOPIC))}
    received: list[tuple[float, Any]] = []
    health: list[Any] = []
    node.create_subscription(DiagnosticArray, common.DIAG_FINDINGS_TOPIC,
                             lambda m: received.append((time.monotonic(), m)), qos)
    node.create_subscription(DiagnosticArray, common.DIAG_MONITOR_TOPIC, health.append, qos)
    executor = common.make_executor(ctx)
    executor.add_node(node)
    n = res.time_s.size
    sent_wall = np.full(n, np.nan)
    state = {'k': 0, 't0': 0.0, 'active': False}
    t0_ns = node.get_clock().now().nanoseconds

    def on_timer() -> None:
        if not state['active']:
            return
        due = min(int((time.monotonic() - state['t0']) * RATE_HZ) + 1, n)
        while state['k'] < due:
            k = state['k']
            t_ns = t0_ns + int(round(res.time_s[k] * 1e9))
            pubs['command'].publish(msgs.pose_msg(t_ns, res.pose_command[k]))
            pubs['ext'].publish(msgs.joint_state_msg(t_ns, msgs.ACTUATOR_NAMES,
                                                     res.extensions_command[k]))
            pubs['tilt'].publish(msgs.vector3_msg(
                t_ns, [res.tilt_target[k, 0], res.tilt_target[k, 1], 0.0], 'cab'))
            pubs['pose'].publish(msgs.pose_msg(t_ns, res.pose[k]))
            sent_wall[k] = time.monotonic()
            state['k'] += 1

    node.create_timer(1.0 / RATE_HZ, on_timer)
    try:
        end = time.monotonic() + 90.0
        while not (all(p.get_subscription_count() >= 1 for p in pubs.values())
                   and node.count_publishers(common.DIAG_FINDINGS_TOPIC) >= 1):
            if time.monotonic() > end or proc.poll() is not None:
                raise RuntimeError(f'motion_monitor_node did not start, see {log_path}')
            executor.spin_once(timeout_sec=0.05)
        _spin(executor, 1.0)
        cpu0, wall0 = _cpu_s(proc.pid), time.monotonic()
        state.update(t0=time.monotonic(), active=True)
        while state['k'] < n:
            executor.spin_once(timeout_sec=0.002)
        cpu1, wall1 = _cpu_s(proc.pid), time.monotonic()
        _spin(executor, 2.0)  # the idle flush and the last summary
    finally:
        log.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop_process(proc)
    events = []
    for wall, msg in received:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            events.append({'event': values['event'], 'kind': st.name,
                           'dof': values['dof'] or None, 't_s': float(values['t_s']),
                           'detected_t_s': float(values['detected_t_s']), 'wall': wall})
    last = {kv.key: kv.value for kv in health[-1].status[0].values} if health else {}
    return {'events': events, 'sent_wall': sent_wall, 'cpu_percent':
            100.0 * (cpu1 - cpu0) / (wall1 - wall0), 'wall_s': wall1 - wall0,
            'summary': last}


def run(out_dir: Path, *, duration_s: float = 20.0) -> dict[str, Any]:
    """Run the benchmark; write out_dir/monitor.json; return the dict."""
    from domain_coordinator import domain_id

    from workspace_limits.monitor import match_report, MonitorSettings

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    # On the shared build machine the connection between the two processes broke
    # mid-run in some runs (both ways; the shared-memory transport, which rmw_fastrtps
    # uses on localhost whatever FASTDDS_BUILTIN_TRANSPORTS says, may have lost its
    # files: test runs beside it remove the /dev/shm/fastrtps_* files that appear
    # while they run; not verified). A run in which not every pose reached the
    # node is retried, at most three attempts; the count is in the result.
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env = dict(os.environ)
    res, findings, met = _offline(duration_s)
    load_before = round(os.getloadavg()[0], 2)
    attempts = 0
    while True:  # a run in which no message got through is retried (see above)
        attempts += 1
        with domain_id() as did:
            env['ROS_DOMAIN_ID'] = str(did)
            run_res = _drive(res, env, did, out_dir / 'monitor_node.log')
        got = int(run_res['summary'].get('poses', '0'))
        if got == res.time_s.size or attempts == 3:
            break
        print(f'bench monitor: the node got {got} of {res.time_s.size} poses (attempt '
              f'{attempts}): the transport broke, again', flush=True)
    events = run_res['events']
    step = MonitorSettings().step_s
    missing, extra = match_report(findings, events, step)
    latencies = []
    for f, t_met in zip(findings, met):
        hit = next((e for e in events if e['event'] == 'start' and e['kind'] == f['kind']
                    and e['dof'] == f['dof'] and abs(e['t_s'] - f['t_s']) <= step + 1e-9),
                   None)
        k = min(int(math.ceil(t_met * RATE_HZ - 1e-9)), res.time_s.size - 1)
        entry = {'kind': f['kind'], 'dof': f['dof'], 'report_t_s': round(f['t_s'], 3),
                 'first_met_t_s': round(t_met, 3), 'published': hit is not None}
        if hit is not None:
            entry['latency_s'] = round(hit['wall'] - float(run_res['sent_wall'][k]), 3)
            entry['detected_t_s'] = hit['detected_t_s']
        latencies.append(entry)
    lat = [e['latency_s'] for e in latencies if 'latency_s' in e]
    s = run_res['summary']
    result = {
        'input_rate_hz': RATE_HZ, 'duration_s': duration_s,
        'topics_in': 4, 'messages_in_per_s': 4 * RATE_HZ,
        'monitor_cpu_percent': round(run_res['cpu_percent'], 1),
        'cpu_limit_percent': 20.0,
        'latency_max_s': max(lat) if lat else None,
        'latency_limit_s': 2.0,
        'findings_report': len(findings), 'findings_missing': len(missing),
        'findings_extra': len(extra),
        'update_cpu_ms_mean': float(s.get('cpu_ms_mean', 'nan')),
        'update_cpu_ms_max': float(s.get('cpu_ms_max', 'nan')),
        'window_samples': int(s.get('window_samples', 0)),
        'window_s': float(s.get('window_s', 'nan')), 'step_s': step,
        'load_average_1min_before': load_before,
        'attempts': attempts,
        'poses_received': int(s.get('poses', 0)), 'poses_sent': int(res.time_s.size),
        'cpu_count': os.cpu_count(),
        'latencies': latencies,
    }
    (out_dir / 'monitor.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1].startswith('-'):
        print('usage: python -m bench.monitor [OUT_DIR [DURATION_S]]  (default out/bench 20)')
        sys.exit(0 if sys.argv[1] in ('-h', '--help') else 2)
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench'),
                         duration_s=float(sys.argv[2]) if len(sys.argv) > 2 else 20.0),
                     indent=2))
