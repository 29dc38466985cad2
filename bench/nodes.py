# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the cueing node at 1 kHz, fed from another process (issue 4).

A driver in this process publishes aircraft/imu at 1000 Hz (stamp = the clock at
publication) to ``cueing_node`` running as its own process with ``rate_hz:=1000.0``
and takes motion/actuator_command back; latency = receive time - input stamp
(the command carries its input's stamp), so it includes both transports and the
cueing step. The same driver measures a trivial pass-through node
(:mod:`bench.passthrough_node`) in the same run, in alternating segments
(pass-through, cueing, pass-through, cueing, ...) so that a change in the load of
the machine hits both alike: ``latency_p99_ms`` / ``passthrough_latency_p99_ms`` is
what the cueing node adds. Writes out_dir/nodes.json and out_dir/nodes_latency.png.
"""

from __future__ import annotations

import gc
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import time
from typing import Any

import numpy as np

RATE_HZ = 1000.0


def _cpu_s(pid: int) -> float:
    """Return user + system CPU seconds of process ``pid``."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node_command(kind: str, rate_hz: float = RATE_HZ) -> list[str]:
    """Return the command line (after the interpreter) of the node measured as ``kind``."""
    if kind == 'cueing':
        return ['-m', 'motion_cueing.nodes.cueing_node', '--ros-args', '-p',
                f'rate_hz:={float(rate_hz)}']
    return ['-m', 'bench.passthrough_node']


_PROBE = """
import json, sys, time
last = time.monotonic(); end = last + float(sys.argv[1]); gaps = []
while time.monotonic() < end:
    time.sleep(0.001)
    now = time.monotonic()
    if now - last > 0.02:
        gaps.append((now - last) * 1000.0)
    last = now
print(json.dumps({'gaps': len(gaps), 'max_ms': max(gaps, default=0.0)}))
"""


def start_stall_probe(duration_s: float) -> subprocess.Popen[str]:
    """Start a process without ROS that sleeps 1 ms in a loop and counts gaps > 20 ms.

    Run beside the measurement, it tells stalls of the machine from those of the nodes.
    """
    return subprocess.Popen([sys.executable, '-c', _PROBE, str(duration_s)],
                            stdout=subprocess.PIPE, text=True)


class NoAnswer(RuntimeError):
    """The node under test matched but never answered a probe."""


def _drive(domain_id: int, duration_s: float, env: dict[str, str], log_path: Path,
           kind: str = 'cueing', rate_hz: float = RATE_HZ, *,
           command: list[str] | None = None) -> dict[str, Any]:
    """Feed a node process input at ``rate_hz`` for ``duration_s``; return what came back.

    ``command``: the node's command line after the interpreter (default
    :func:`node_command`).
    """
    import rclpy
    from rclpy.node import Node
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Imu, JointState

    from motion_cueing.nodes import msgs
    from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, DIAG_CUEING_STATE_TOPIC,
                                            IMU_TOPIC, make_executor, stream_qos)

    log = log_path.open('a')
    proc = subprocess.Popen([sys.executable, *(command or node_command(kind, rate_hz))],
                            env=env,
                            stdout=log, stderr=subprocess.STDOUT)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = Node('bench_driver', context=ctx)
    clock = node.get_clock()
    g = 9.80665
    sent: dict[int, None] = {}
    latency_ns: list[int] = []
    received: set[int] = set()

    probes: set[int] = set()
    answered: list[int] = []

    def on_command(msg: JointState) -> None:
        now = clock.now().nanoseconds
        t_ns = msgs.stamp_to_ns(msg.header.stamp)
        if t_ns in probes:
            answered.append(t_ns)
        if t_ns in sent:  # not the settling commands after the end (node clock stamps)
            received.add(t_ns)
            latency_ns.append(now - t_ns)

    last_state: dict[str, Any] = {}

    def on_state(msg: DiagnosticArray) -> None:
        message, values = msgs.diagnostic_values(msg, 'cueing')
        last_state.clear()
        last_state.update(values, state=message)

    pub = node.create_publisher(Imu, IMU_TOPIC, stream_qos())
    node.create_subscription(DiagnosticArray, DIAG_CUEING_STATE_TOPIC, on_state, stream_qos())
    node.create_subscription(JointState, ACTUATOR_COMMAND_TOPIC, on_command, stream_qos())
    executor = make_executor(ctx)
    executor.add_node(node)
    state = {'k': 0, 't0': 0.0, 'active': False, 'last_tick': 0.0, 'driver_gaps': 0}

    def on_timer() -> None:
        if not state['active']:
            return
        now = time.monotonic()
        if now - state['last_tick'] > 0.02:  # this (measuring) process was stalled
            state['driver_gaps'] += 1
        state['last_tick'] = now
        due = int((now - state['t0']) * rate_hz) + 1
        while state['k'] < due:
            k = state['k']
            t = k / rate_hz
            t_ns = clock.now().nanoseconds
            if t_ns in sent:
                t_ns += 1
            pub.publish(msgs.imu_msg(t_ns, (1.5 * np.sin(0.5 * t), 0.3 * np.sin(t),
                                            -g + 0.2 * np.sin(2 * t)),
                                     (0.02 * np.sin(t), 0.03 * np.sin(0.7 * t), 0.0)))
            sent[t_ns] = None
            state['k'] += 1

    node.create_timer(1.0 / rate_hz, on_timer)
    try:
        end = time.monotonic() + 60.0
        while not (pub.get_subscription_count() >= 1 and node.count_publishers(
                ACTUATOR_COMMAND_TOPIC) >= 1):
            if time.monotonic() > end or proc.poll() is not None:
                raise RuntimeError(f'{kind} node did not start, see {log_path}')
            executor.spin_once(timeout_sec=0.05)
        # Matched counts can include a process of the previous segment that is gone:
        # measure only once this process answers (probe stamps are not measured).
        answer_by = time.monotonic() + 30.0
        while not answered:
            if time.monotonic() > answer_by or proc.poll() is not None:
                raise NoAnswer(f'{kind} node does not answer, see {log_path}')
            t_probe = clock.now().nanoseconds
            probes.add(t_probe)
            pub.publish(msgs.imu_msg(t_probe, (0.0, 0.0, -g), (0.0, 0.0, 0.0)))
            _spin(executor, 0.02)
        _spin(executor, 1.0)
        # The node's counters before the measured inputs (the probes are in them).
        state_before = dict(last_state)
        cpu0, wall0 = _cpu_s(proc.pid), time.monotonic()
        probe = start_stall_probe(duration_s)
        gc.collect()
        gc.disable()  # the measuring side must not add its own collector pauses
        state.update(t0=time.monotonic(), last_tick=time.monotonic(), active=True)
        try:
            _spin(executor, duration_s)
        finally:
            gc.enable()
        state['active'] = False
        elapsed = time.monotonic() - state['t0']
        cpu1, wall1 = _cpu_s(proc.pid), time.monotonic()
        n_sent = state['k']
        _spin(executor, 1.0)  # the tail of the answers
        exited = proc.poll()
        probe_result = json.loads(probe.communicate(timeout=30)[0])
    finally:
        log.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop_process(proc)
    lat_ms = np.array(latency_ns, dtype=np.float64) * 1e-6
    # Fraction answered per second of the segment: losses at the start, in bursts, ...
    order = np.array(list(sent), dtype=np.int64)
    got = np.array([t in received for t in sent], dtype=bool)
    per_s = [round(float(np.mean(got[i:i + int(rate_hz)])), 3)
             for i in range(0, order.size - int(rate_hz) + 1, int(rate_hz))]
    return {'n_sent': n_sent, 'elapsed_s': elapsed,
            'n_received': len(received & set(sent)), 'latency_ms': lat_ms,
            'cpu_percent': 100.0 * (cpu1 - cpu0) / (wall1 - wall0),
            'cueing_state': dict(last_state), 'cueing_state_before': state_before,
            'cueing_exited': exited,
            'driver_gaps': state['driver_gaps'], 'probe': probe_result,
            'n_probes': len(probes), 'n_probes_answered': len(set(answered)),
            'answered_per_s': per_s}


def stall_episodes(lat_ms: np.ndarray, threshold_ms: float = 20.0) -> tuple[int, int]:
    """Return (episodes, messages) of runs of consecutive latencies above ``threshold_ms``.

    An episode is a stall (of either process or the VM) and the queue drain after it.
    """
    over = np.asarray(lat_ms) > threshold_ms
    edges = np.flatnonzero(np.diff(np.concatenate([[0], over.astype(np.int8), [0]])))
    return int(edges.size // 2), int(np.count_nonzero(over))


def _spin(executor: Any, duration_s: float) -> None:
    """Spin ``executor`` for ``duration_s`` (the benches' driver loops)."""
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.005)


def stop_process(proc: subprocess.Popen[Any]) -> None:
    """End a benchmarked node process: SIGTERM, then SIGKILL after 10 s."""
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _plot(lat_ms: np.ndarray, path: Path, p50: float, p99: float,
          base_ms: np.ndarray | None = None) -> None:
    """Write the latency histogram and the latency against time (stalls show as ramps).

    ``base_ms``: the pass-through node's latencies, drawn beside the cueing node's.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax_t) = plt.subplots(2, 1, figsize=(8, 6.5))
    hi = max(5.0, float(np.percentile(lat_ms, 99.9)))
    ax.hist(np.clip(lat_ms, 0, hi), bins=200, range=(0, hi), color='tab:blue',
            label='cueing_node')
    if base_ms is not None and base_ms.size:
        ax.hist(np.clip(base_ms, 0, hi), bins=200, range=(0, hi), color='tab:orange',
                histtype='step', label='pass-through node (same run)')
    ax.set_yscale('log')
    ax.axvline(p50, color='k', ls='--', label=f'p50 {p50:.3f} ms')
    ax.axvline(p99, color='tab:red', ls='--', label=f'p99 {p99:.3f} ms')
    ax.set_xlabel('latency input stamp -> actuator command received, ms')
    ax.set_ylabel('messages')
    ax.set_title(f'cueing_node at {RATE_HZ:.0f} Hz, fed from another process')
    ax.legend()
    ax_t.plot(np.arange(lat_ms.size) / RATE_HZ, lat_ms, lw=0.6, label='cueing_node')
    if base_ms is not None and base_ms.size:
        ax_t.plot(np.arange(base_ms.size) / RATE_HZ, base_ms, lw=0.6, color='tab:orange',
                  alpha=0.7, label='pass-through')
        ax_t.legend(fontsize=8)
    ax_t.set_yscale('log')
    ax_t.set_xlabel('message index / 1000 Hz, s (segments joined)')
    ax_t.set_ylabel('latency, ms')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def counted(part: dict[str, Any], key: str) -> int:
    """Return how much the node's counter ``key`` grew during the measured inputs."""
    return (int(part['cueing_state'].get(key, 0))
            - int(part.get('cueing_state_before', {}).get(key, 0)))


def _merge(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """Pool the segments of one node: latencies, counts, CPU time weighted by time."""
    return {
        'n_sent': sum(p['n_sent'] for p in parts),
        'n_received': sum(p['n_received'] for p in parts),
        'elapsed_s': sum(p['elapsed_s'] for p in parts),
        'latency_ms': np.concatenate([p['latency_ms'] for p in parts]),
        'cpu_percent': (sum(p['cpu_percent'] * p['elapsed_s'] for p in parts)
                        / sum(p['elapsed_s'] for p in parts)),
        'cueing_state': parts[-1]['cueing_state'],
        'skipped': sum(counted(p, 'skipped_inputs') for p in parts),
        'cueing_exited': next((p['cueing_exited'] for p in parts
                               if p['cueing_exited'] is not None), None),
        'driver_gaps': sum(p['driver_gaps'] for p in parts),
        'probe': {'gaps': sum(p['probe']['gaps'] for p in parts),
                  'max_ms': max(p['probe']['max_ms'] for p in parts)},
    }


def _percentile(lat: np.ndarray, q: float) -> float:
    return round(float(np.percentile(lat, q)), 4) if lat.size else float('nan')


def run(out_dir: Path, *, duration_s: float = 30.0, segments: int = 2) -> dict[str, Any]:
    """Run the benchmark; write out_dir/nodes.json and nodes_latency.png; return the dict.

    Each node gets ``duration_s`` of input in total, in ``segments`` alternating
    segments (pass-through first).
    """
    from domain_coordinator import domain_id

    from bench.cueing import step_time_us

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    load_before = round(os.getloadavg()[0], 2)
    step_us = step_time_us()
    parts: dict[str, list[dict[str, Any]]] = {'passthrough': [], 'cueing': []}
    for kind in parts:
        (out_dir / f'nodes_{kind}.log').write_text('')
    retries = 0
    dropouts: list[dict[str, Any]] = []
    for _ in range(segments):
        for kind in parts:
            for attempt in range(3):
                # A domain of its own per segment; a node that never answers (seen here
                # when a killed process of someone else left Fast DDS shared-memory
                # files on that domain) is retried on a fresh domain.
                with domain_id() as did:
                    env['ROS_DOMAIN_ID'] = str(did)
                    try:
                        part = _drive(did, duration_s / segments, env,
                                      out_dir / f'nodes_{kind}.log', kind)
                    except NoAnswer:
                        retries += 1
                        if attempt == 2:
                            raise
                        continue
                # A whole second without one answer while the node runs is the transport
                # (Fast DDS shared memory clobbered by other processes on this machine),
                # not the node: such a segment is run again, at most twice.
                if 0.0 in part['answered_per_s'] and attempt < 2:
                    dropouts.append({'node': kind, 'answered_fraction_per_s':
                                     part['answered_per_s']})
                    continue
                parts[kind].append(part)
                break
    res, base = _merge(parts['cueing']), _merge(parts['passthrough'])
    # Per segment: where messages went missing (cueing: the node counts the inputs it
    # stepped, so lost = lost on the way in + lost on the way back).
    per_segment = [
        {'node': kind, 'segment': i, 'sent': p['n_sent'], 'received': p['n_received'],
         'node_steps': (counted(p, 'steps')
                        if kind == 'cueing' else None),
         'latency_p99_ms': _percentile(p['latency_ms'], 99),
         'cpu_percent': round(p['cpu_percent'], 1),
         'answered_fraction_per_s': p['answered_per_s']}
        for i in range(segments) for kind, p in ((k, parts[k][i]) for k in parts)]
    lat, lat_base = res['latency_ms'], base['latency_ms']
    p50, p99 = _percentile(lat, 50), _percentile(lat, 99)
    p99_base = _percentile(lat_base, 99)
    import rclpy

    result = {
        'input_rate_hz': round(res['n_sent'] / res['elapsed_s'], 2),
        'duration_s': round(res['elapsed_s'], 3),
        'segments_per_node': segments,
        'segments_retried': retries,
        'segments_rerun_after_transport_dropout': len(dropouts),
        'transport_dropouts': dropouts,
        'messages_sent': res['n_sent'],
        'messages_lost': res['n_sent'] - res['n_received'],
        'inputs_skipped_by_node': res['skipped'],
        'messages_lost_goal': 0,
        'latency_p50_ms': p50,
        'latency_p90_ms': _percentile(lat, 90),
        'latency_p95_ms': _percentile(lat, 95),
        'latency_p99_ms': p99,
        'latency_max_ms': round(float(np.max(lat)), 4) if lat.size else None,
        'latency_fraction_over_2ms': round(float(np.mean(lat > 2.0)), 5) if lat.size else None,
        'passthrough_latency_p50_ms': _percentile(lat_base, 50),
        'passthrough_latency_p90_ms': _percentile(lat_base, 90),
        'passthrough_latency_p99_ms': p99_base,
        'passthrough_messages_lost': base['n_sent'] - base['n_received'],
        'latency_p99_ratio_to_passthrough': round(p99 / p99_base, 3) if p99_base > 0 else None,
        'latency_p99_ratio_goal': 1.5,
        'latency_p99_goal_ms': 2.0,
        'load_average_1min_before': load_before,
        'load_average_1min_after': round(os.getloadavg()[0], 2),
        'stall_episodes_over_20ms': stall_episodes(lat)[0] if lat.size else None,
        'passthrough_stall_episodes_over_20ms':
            stall_episodes(lat_base)[0] if lat_base.size else None,
        'driver_stalls_over_20ms': res['driver_gaps'] + base['driver_gaps'],
        'bare_process_stalls_over_20ms': res['probe']['gaps'] + base['probe']['gaps'],
        'bare_process_stall_max_ms': round(max(res['probe']['max_ms'],
                                               base['probe']['max_ms']), 1),
        'messages_in_stall_episodes': stall_episodes(lat)[1] if lat.size else None,
        'cueing_step_us': round(step_us, 2),
        'cueing_cpu_percent': round(res['cpu_percent'], 1),
        'cueing_cpu_goal_percent': 30.0,
        'passthrough_cpu_percent': round(base['cpu_percent'], 1),
        'rate_hz_parameter': RATE_HZ,
        'machine': platform.platform(),
        'cpu_count': os.cpu_count(),
        'python': platform.python_version(),
        'versions': {'numpy': np.__version__,
                     'rclpy': getattr(rclpy, '__version__', 'jazzy')},
        'figures': ['nodes_latency.png'],
        'segments': per_segment,
        'cueing_state_at_end': res['cueing_state'],
        'cueing_process_exited_early': res['cueing_exited'] is not None,
    }
    if lat.size:
        _plot(lat, out_dir / 'nodes_latency.png', p50, p99, lat_base)
    (out_dir / 'nodes.json').write_text(json.dumps(result, indent=2) + '\n')
    print_goals('cueing_node at 1 kHz', [
        ('p99 latency / pass-through p99', result['latency_p99_ratio_to_passthrough'], 1.5,
         f'{p99:.2f} / {p99_base:.2f} ms'),
        ('CPU of the cueing process, % of a core', result['cueing_cpu_percent'], 30.0,
         f'pass-through {result["passthrough_cpu_percent"]} %'),
        ('p99 latency, ms', p99, 2.0, ''),
        ('messages lost (not answered)', result['messages_lost'], 0,
         f'{res["skipped"]} of them skipped by the node'),
    ], load_before, result['load_average_1min_after'])
    return result


def print_goals(title: str, rows: list[tuple[str, Any, float, str]], load_before: float,
                load_after: float) -> None:
    """Print each measured figure against its goal (<=), one line each."""
    print(f'{title} (load average {load_before:.1f} before, {load_after:.1f} after):',
          flush=True)
    for name, value, goal, note in rows:
        met = value is not None and value <= goal
        print(f'  {name}: {value} (goal <= {goal:g}: {"met" if met else "NOT met"})'
              + (f'  [{note}]' if note else ''), flush=True)


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1].startswith('-'):
        print('usage: python -m bench.nodes [OUT_DIR [DURATION_S]]  (default out/bench 30)')
        sys.exit(0 if sys.argv[1] in ('-h', '--help') else 2)
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench'),
                         duration_s=float(sys.argv[2]) if len(sys.argv) > 2 else 30.0),
                     indent=2))
