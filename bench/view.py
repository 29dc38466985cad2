# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the 3D view: visualization_node's CPU at 100 Hz poses, the report's GIF.

A driver in this process publishes motion/platform_pose, motion/platform_command and
motion/workspace_limits at 100 Hz each (a smooth trajectory, scenario stamps) for
``duration_s`` to ``visualization_node`` running as its own process at view_rate_hz 30,
and counts the MarkerArrays that come back. CPU = the node process's user + system
time over the wall time of the run, in % of one core (goal <= 10 %). Run twice: without
the Foxglove server (foxglove_port 0) and with it, a websockets client subscribed to
the scene and the plot channels. Then the report's ``--animation`` of a 50 s recording
(case 1A offline, 150 frames): CPU seconds of :func:`write_animation`. Writes
out_dir/view.json. Figures measured on a loaded machine are not valid results: the
load average before each run is in the JSON.
"""

from __future__ import annotations

import asyncio
import json
import os
from pathlib import Path
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np

RATE_HZ = 100.0
VIEW_RATE_HZ = 30.0
CPU_LIMIT_PERCENT = 10.0


def _trajectory(n: int) -> np.ndarray:
    t = np.arange(n) / RATE_HZ
    pose = np.zeros((n, 6))
    pose[:, 0] = 0.3 * np.sin(0.9 * t)
    pose[:, 2] = -0.15 * np.sin(0.5 * t)
    pose[:, 3] = 0.08 * np.sin(1.7 * t)
    pose[:, 4] = 0.1 * np.sin(0.7 * t + 0.3)
    pose[:, 5] = 0.05 * np.sin(1.3 * t)
    return pose


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def _client(port: int, stop: threading.Event, frames: list[int]) -> None:
    """Subscribe to every advertised channel and count the frames until ``stop``."""
    import websockets

    async def run() -> None:
        async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                                      max_size=None, open_timeout=60) as ws:
            channels: dict[str, Any] = {}
            end = time.monotonic() + 10.0
            while len(channels) < 6 and time.monotonic() < end:
                op = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
                if op['op'] == 'advertise':
                    channels.update({c['topic']: c for c in op['channels']})
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': i + 1, 'channelId': c['id']} for i, c in enumerate(channels.values())]}))
            while not stop.is_set():
                try:
                    msg = await asyncio.wait_for(ws.recv(), 0.5)
                except asyncio.TimeoutError:
                    continue
                if isinstance(msg, bytes):
                    frames[0] += 1

    asyncio.run(run())


def _drive(env: dict[str, str], domain: int, duration_s: float, foxglove_port: int,
           log_path: Path) -> dict[str, Any]:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray

    from bench.nodes import _cpu_s, _spin, stop_process
    from motion_cueing.model.params import load_params
    from motion_cueing.nodes import common, msgs
    from workspace_limits.exact import dynamic_limits_reference

    n = int(duration_s * RATE_HZ)
    poses = _trajectory(n)
    lim = dynamic_limits_reference(poses, load_params(None).platform)
    limits = np.stack([np.asarray(lim.lower), np.asarray(lim.upper)], axis=2).reshape(n, 12)
    log = log_path.open('w')
    proc = subprocess.Popen([sys.executable, '-m', 'motion_cueing.nodes.startup',
                             'visualization_node', '--ros-args', '-p',
                             f'view_rate_hz:={VIEW_RATE_HZ}', '-p',
                             f'foxglove_port:={foxglove_port}'],
                            env=env, stdout=log, stderr=subprocess.STDOUT)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node('bench_view_driver', context=ctx)
    qos = common.stream_qos()
    pub_pose = node.create_publisher(PoseStamped, common.PLATFORM_POSE_TOPIC, qos)
    pub_cmd = node.create_publisher(PoseStamped, common.PLATFORM_COMMAND_TOPIC, qos)
    pub_lim = node.create_publisher(JointState, common.WORKSPACE_LIMITS_TOPIC, qos)
    arrays: list[float] = []
    node.create_subscription(MarkerArray, common.VIEW_TOPIC,
                             lambda _m: arrays.append(time.monotonic()), qos)
    executor = common.make_executor(ctx)
    executor.add_node(node)
    stop = threading.Event()
    frames = [0]
    client = None
    t0_ns = node.get_clock().now().nanoseconds
    try:
        end = time.monotonic() + 90.0
        while not (pub_pose.get_subscription_count() >= 1
                   and node.count_publishers(common.VIEW_TOPIC) >= 1):
            if time.monotonic() > end or proc.poll() is not None:
                raise RuntimeError(f'visualization_node did not start, see {log_path}')
            executor.spin_once(timeout_sec=0.05)
        if foxglove_port:
            client = threading.Thread(target=_client, args=(foxglove_port, stop, frames),
                                      daemon=True)
            client.start()
        _spin(executor, 2.0)
        arrays.clear()
        frames[0] = 0
        cpu0, wall0 = _cpu_s(proc.pid), time.monotonic()
        k = 0
        while k < n:
            due = min(n, int((time.monotonic() - wall0) * RATE_HZ) + 1)
            while k < due:
                t_ns = t0_ns + int(round(k * 1e9 / RATE_HZ))
                pub_pose.publish(msgs.pose_msg(t_ns, poses[k]))
                pub_cmd.publish(msgs.pose_msg(t_ns, poses[k]))
                pub_lim.publish(msgs.joint_state_msg(t_ns, msgs.LIMIT_NAMES, limits[k]))
                k += 1
            executor.spin_once(timeout_sec=0.002)
        cpu1, wall1 = _cpu_s(proc.pid), time.monotonic()
        received = len([t for t in arrays if t <= wall1])
    finally:
        stop.set()
        if client is not None:
            client.join(timeout=5.0)
        log.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop_process(proc)
    wall = wall1 - wall0
    return {'cpu_percent': round(100.0 * (cpu1 - cpu0) / wall, 2), 'wall_s': round(wall, 2),
            'poses_sent': n, 'marker_arrays': received,
            'marker_rate_hz': round(received / wall, 2),
            'foxglove_frames': frames[0] if foxglove_port else None}


def _animation(out_dir: Path) -> dict[str, Any]:
    from motion_cueing.model.params import load_params
    from motion_cueing.offline.simulation import run_case
    from workspace_limits.compute import compute_limits, make_settings
    from workspace_limits.io.load import load_bag
    from workspace_limits.io.writer import simulation_to_bag
    from workspace_limits.report.animation import MAX_FRAMES, write_animation
    from workspace_limits.report.summary import evaluate

    params = load_params(None)
    res = run_case(params, '1A')
    with tempfile.TemporaryDirectory() as tmp:
        rec = load_bag(simulation_to_bag(res, Path(tmp) / 'b'), params.platform)
    limits = compute_limits(rec, params, make_settings(params))
    findings = evaluate(rec, limits, None, params)['findings']
    target = out_dir / 'view_animation'
    target.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot  # noqa: F401 - imported before timing: the report has it already

    cpu0, wall0 = time.process_time(), time.perf_counter()
    files = write_animation(rec, limits, params, target, findings=findings)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    size = (target / files['animation']).stat().st_size
    return {'animation_frames': MAX_FRAMES, 'animation_samples': rec.samples_used,
            'animation_cpu_s': round(cpu, 2), 'animation_wall_s': round(wall, 2),
            'animation_bytes': size, 'animation_files': sorted(files.values())}


def run(out_dir: Path, *, duration_s: float = 20.0) -> dict[str, Any]:
    """Run the benchmark; write out_dir/view.json; return the dict."""
    from domain_coordinator import domain_id

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env = dict(os.environ)
    result: dict[str, Any] = {'pose_rate_hz': RATE_HZ, 'view_rate_hz': VIEW_RATE_HZ,
                              'duration_s': duration_s, 'cpu_limit_percent': CPU_LIMIT_PERCENT,
                              'cpu_count': os.cpu_count()}
    for label, port in (('markers', 0), ('markers_and_foxglove', _free_port())):
        load = round(os.getloadavg()[0], 2)
        with domain_id() as did:
            env['ROS_DOMAIN_ID'] = str(did)
            res = _drive(env, did, duration_s, port, out_dir / f'view_node_{label}.log')
        res['load_average_1min_before'] = load
        result[label] = res
        result[f'{label}_cpu_percent'] = res['cpu_percent']
        result[f'{label}_marker_rate_hz'] = res['marker_rate_hz']
    result.update(_animation(out_dir))
    result['load_average_1min_after'] = round(os.getloadavg()[0], 2)
    (out_dir / 'view.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1].startswith('-'):
        print('usage: python -m bench.view [OUT_DIR [DURATION_S]]  (default out/bench 20)')
        sys.exit(0 if sys.argv[1] in ('-h', '--help') else 2)
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench'),
                         duration_s=float(sys.argv[2]) if len(sys.argv) > 2 else 20.0),
                     indent=2))
