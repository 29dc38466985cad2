# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The platform is safe from any command, and the player does not mix outputs into a graph.

A rogue node and a replayed bag beside a live cueing node.

Live nodes run in this process on a private context; the player is a real process.
The bound checked is the guard's: the extensions fed back never move faster than
``max_velocity_mps`` between two feedback samples (from their stamps) and never
leave the stroke, and the fault is latched.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np

from nodes_harness import Collector, positions, spin_for, spin_until, stamp_ns
from rclpy.node import Node
from rclpy.parameter import Parameter
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from motion_cueing.model.kinematics import quiescent_extension
from motion_cueing.nodes import common, msgs
from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case
from workspace_limits.io.writer import simulation_to_bag

BIN = os.path.dirname(sys.executable)
GEOMETRY = load_params(None).platform
Q = quiescent_extension(GEOMETRY)
V_MAX = 1.2  # the default max_velocity_mps
T0_NS = 1_000_000_000


def live_graph(context, **platform):
    from motion_cueing.nodes.cueing_node import CueingNode
    from motion_cueing.nodes.platform_sim_node import PlatformSimNode

    cueing = CueingNode(context=context, parameter_overrides=[
        Parameter('rate_hz', value=15.0), Parameter('stale_timeout_s', value=30.0)])
    params = dict(rate_hz=15.0, settle_velocity_mps=0.5, settle_acceleration_mps2=5.0,
                  **platform)
    plat = PlatformSimNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])
    driver = Node('test_driver', context=context)
    fb = Collector(driver, JointState, '/' + common.ACTUATOR_FEEDBACK_TOPIC)
    cmd = Collector(driver, JointState, '/' + common.ACTUATOR_COMMAND_TOPIC)
    diag = Collector(driver, DiagnosticArray, '/' + common.DIAG_PLATFORM_GUARD_TOPIC)
    ex = common.make_executor(context)
    for node in (cueing, plat, driver):
        ex.add_node(node)
    return cueing, plat, driver, (fb, cmd, diag), ex


def check_feedback(fb: Collector) -> float:
    """Assert the feedback bound; return the largest speed seen (m/s)."""
    t = np.array([stamp_ns(m) for m in fb.messages], dtype=np.int64)
    x = positions(fb.messages)
    assert np.all(np.diff(t) > 0)  # stamps never go back, also while settling
    speed = np.abs(np.diff(x, axis=0)) / (np.diff(t)[:, None] * 1e-9)
    assert np.max(speed) <= V_MAX * (1 + 1e-9), np.max(speed)
    assert np.max(np.abs(x)) <= GEOMETRY.stroke_m
    return float(np.max(speed))


def test_rogue_full_stroke_step_is_slewed_and_latches_the_fault(context):
    cueing, plat, driver, (fb, cmd, diag), ex = live_graph(context)
    rogue = Node('rogue', context=context)
    ex.add_node(rogue)
    imu = driver.create_publisher(Imu, common.IMU_TOPIC, common.stream_qos())
    bad = None
    client = driver.create_client(Trigger, '/platform_sim_node/reset_fault')
    try:
        assert spin_until(ex, lambda: imu.get_subscription_count() >= 1 and len(diag) > 0, 30.0)
        step = np.where(np.arange(6) % 2 == 0, GEOMETRY.stroke_m, -GEOMETRY.stroke_m)
        k, t_end = 0, time.monotonic() + 15.0
        while time.monotonic() < t_end and not plat.guard.faulted:
            t = T0_NS + round(k / 15.0 * 1e9)
            imu.publish(msgs.imu_msg(t, [1.0, 0.0, -9.81], [0.0, 0.0, 0.0]))
            spin_for(ex, 1.0 / 30.0)
            if k == 8:  # the rogue appears while the cueing node runs
                bad = rogue.create_publisher(JointState, common.ACTUATOR_COMMAND_TOPIC,
                                             common.stream_qos())
            if k >= 8:  # stamped just after the cueing node's command: forward in time
                bad.publish(msgs.joint_state_msg(t + 1_000_000, msgs.ACTUATOR_NAMES, step))
            spin_for(ex, 1.0 / 30.0)
            k += 1
        assert plat.guard.faulted, 'no fault'
        assert 'publishers' in plat.guard.fault_reason
        assert plat.guard.slewed_commands > 0  # the step was slewed before the fault
        rogue.destroy_publisher(bad)
        assert spin_until(ex, lambda: plat.guard.settled, 20.0)
        spin_for(ex, 0.5)
        top = check_feedback(fb)
        state, values = msgs.diagnostic_values(diag.messages[-1], 'platform_guard')
        assert state == 'fault' and 'publishers' in values['fault_reason']
        assert int(values['slewed_commands']) == plat.guard.slewed_commands
        np.testing.assert_allclose(positions(fb.messages)[-1], Q, atol=1e-3)
        # Reset over the service once settled; the cueing node's commands are followed.
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        assert spin_until(ex, future.done, 10.0)
        assert future.result().success, future.result().message
        assert not plat.guard.faulted
        print(f'rogue: {plat.guard.slewed_commands} commands slewed, top feedback speed '
              f'{top:.3f} m/s (limit {V_MAX})')
    finally:
        for node in (rogue, driver, plat, cueing):
            node.destroy_node()


def test_replay_beside_a_live_cueing_node(tmp_path, ros_env):
    """Every node a process; what the platform did is read from a recording."""
    from nodes_harness import read_bag

    # UDP only: other test runs on this machine remove /dev/shm/fastrtps_* files they
    # did not create, which silently breaks the shared-memory transport.
    ros_env = dict(ros_env, FASTDDS_BUILTIN_TRANSPORTS='UDPv4')

    bag = simulation_to_bag(run_case(load_params(None), '1A', duration_s=40.0), tmp_path / 'b')
    n = 600
    rec_out = tmp_path / 'live'

    def start(*argv: str) -> subprocess.Popen:
        return subprocess.Popen([os.path.join(BIN, argv[0]), *argv[1:]], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def play(*args: str) -> tuple[int, str]:
        res = subprocess.run([os.path.join(BIN, 'bag_player'), str(bag), '--wait-timeout-s',
                              '60', '--discovery-s', '1.0', *args], env=ros_env,
                             capture_output=True, text=True, timeout=180)
        return res.returncode, res.stderr

    live = [start('cueing_node', '--ros-args', '-p', 'rate_hz:=15.0',
                  '-p', 'stale_timeout_s:=30.0'),
            start('platform_sim_node', '--ros-args', '-p', 'rate_hz:=15.0',
                  '-p', 'settle_velocity_mps:=0.5', '-p', 'settle_acceleration_mps2:=5.0')]
    recorder = start('bag_recorder', str(rec_out), '--topics', common.IMU_TOPIC,
                     common.ACTUATOR_COMMAND_TOPIC, common.ACTUATOR_FEEDBACK_TOPIC,
                     common.DIAG_PLATFORM_GUARD_TOPIC)
    try:
        # 1. Default: a live publisher of recorded outputs -> only the inputs; --fast
        # (paced on the live commands) drops nothing; counts printed per topic.
        rc, err = play('--fast', '--wait-for-subscribers', '2')
        assert rc == 0, err
        assert 'replaying only the inputs /aircraft/imu' in err, err
        assert '/motion/actuator_command (' in err and 'paced on' in err
        assert '  /aircraft/imu: 600' in err and 'published 600 messages' in err
        # 2. The command topic asked for by name: refused in one line.
        rc, err = play('--topics', 'motion/actuator_command')
        assert rc == 2 and len(err.strip().splitlines()) == 1, err
        assert 'live publishers exist for /motion/actuator_command (' in err
        # 3. Forced onto the live command topic: the platform faults and settles.
        # (200 messages/s: the replay lasts 3 s, longer than both sides take to match)
        rc, err3 = play('--topics', 'motion/actuator_command', '--allow-live-publishers',
                        '--fast', '--fast-rate-hz', '200')
        assert rc == 0, err3
        time.sleep(2.5)  # settling at 0.5 m/s
    finally:
        recorder.send_signal(signal.SIGTERM)  # the normal end of a recording: exit 0
        _, rec_err = recorder.communicate(timeout=60)
        for p in live:
            p.send_signal(signal.SIGINT)
        for p in live:
            try:
                p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    assert recorder.returncode == 0, rec_err
    got = read_bag(rec_out)
    cmd = [m for _, m in got['/' + common.ACTUATOR_COMMAND_TOPIC]]
    want = [T0_NS + round(k / 15 * 1e9) for k in range(n)]
    assert [stamp_ns(m) for m in cmd[:n]] == want  # every input answered, in order
    fb = Collector.__new__(Collector)
    fb.messages = [m for _, m in got['/' + common.ACTUATOR_FEEDBACK_TOPIC]]
    check_feedback(fb)
    states = [m.status[0] for _, m in got['/' + common.DIAG_PLATFORM_GUARD_TOPIC]]
    values = [{kv.key: kv.value for kv in st.values} for st in states]
    # The live replay ran with the guard quiet; the forced one latched the fault.
    before = [v for v in values if v['faults'] == '0']
    assert before and all(v['slewed_commands'] == '0' for v in before)
    assert max(int(v['commands']) for v in before) == n
    assert states[-1].message in ('fault', 'settling') and values[-1]['fault_reason'], (
        values[-1], err3, len(fb.messages))
    print('replay fault:', values[-1]['fault_reason'])
