# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""motion_monitor_node in-process: case 1B's topics in, the report's findings out."""

from __future__ import annotations

import numpy as np
import pytest

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nodes_harness import Collector, spin_until
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from motion_cueing.nodes import common, msgs
from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case
from workspace_limits.io.writer import simulation_to_bag
from workspace_limits.compute import compute_limits, make_settings
from workspace_limits.io.load import load_bag
from workspace_limits.monitor import match_report
from workspace_limits.report.summary import evaluate

T0_NS = 1_000_000_000_000
DURATION_S = 12.0


def _events(collector):
    out = []
    for msg in collector.messages:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            out.append({'event': values['event'], 'kind': st.name,
                        'dof': values['dof'] or None, 't_s': float(values['t_s']),
                        'level': st.level, 'message': st.message, 'values': values})
    return out


def test_monitor_node_publishes_the_reports_findings_of_case_1b(context, tmp_path):
    from motion_cueing.nodes.motion_monitor_node import MotionMonitorNode

    params = load_params()
    res = run_case(params, '1B', duration_s=DURATION_S)
    rec = load_bag(simulation_to_bag(res, tmp_path / 'b'), params.platform)
    summary = evaluate(rec, compute_limits(rec, params, make_settings(params)), None, params)

    node = MotionMonitorNode(context=context, parameter_overrides=[
        Parameter('summary_period_s', value=0.2), Parameter('flush_after_s', value=0.2)])
    driver = Node('test_driver', context=context)
    qos = common.stream_qos()
    pubs = {name: driver.create_publisher(cls, topic, qos) for name, cls, topic in (
        ('pose', PoseStamped, common.PLATFORM_POSE_TOPIC),
        ('command', PoseStamped, common.PLATFORM_COMMAND_TOPIC),
        ('ext', JointState, common.ACTUATOR_COMMAND_TOPIC),
        ('tilt', Vector3Stamped, common.DIAG_TILT_TOPIC))}
    findings = Collector(driver, DiagnosticArray, common.DIAG_FINDINGS_TOPIC)
    health = Collector(driver, DiagnosticArray, common.DIAG_MONITOR_TOPIC)
    executor = common.make_executor(context)
    executor.add_node(node)
    executor.add_node(driver)
    try:
        assert spin_until(executor, lambda: all(p.get_subscription_count() >= 1
                                                for p in pubs.values())
                          and node._pub.get_subscription_count() >= 1
                          and node._summary_pub.get_subscription_count() >= 1)
        spin_until(executor, lambda: False, 0.2)
        n = res.time_s.size
        for k in range(n):
            t_ns = T0_NS + int(round(res.time_s[k] * 1e9))
            pubs['command'].publish(msgs.pose_msg(t_ns, res.pose_command[k]))
            pubs['ext'].publish(msgs.joint_state_msg(t_ns, msgs.ACTUATOR_NAMES,
                                                     res.extensions_command[k]))
            pubs['tilt'].publish(msgs.vector3_msg(
                t_ns, [res.tilt_target[k, 0], res.tilt_target[k, 1], 0.0], 'cab'))
            pubs['pose'].publish(msgs.pose_msg(t_ns, res.pose[k]))
            if k == 40:  # bad messages in the stream: dropped, counted, node goes on
                bad = msgs.pose_msg(t_ns + 1, res.pose[k])
                bad.pose.position.x = float('nan')
                pubs['pose'].publish(bad)
                pubs['ext'].publish(msgs.joint_state_msg(t_ns + 1, ['a', 'b'], [0.0, 0.0]))
            if k % 10 == 9:
                spin_until(executor, lambda: node.poses >= k - 5, 5.0)
        assert spin_until(executor, lambda: node.poses == n, 20.0)

        def flushed():
            return health.messages and msgs.diagnostic_values(
                health.messages[-1], 'motion_monitor')[1].get('evaluated_t_s') == repr(
                    float(rec.time_s[-1]))
        assert spin_until(executor, flushed, 10.0)
        spin_until(executor, lambda: False, 0.3)
    finally:
        executor.shutdown()
        node.destroy_node()
        driver.destroy_node()

    events = _events(findings)
    missing, extra = match_report(summary['findings'], events, node.monitor.settings.step_s)
    assert summary['findings'] and not missing and not extra, (missing, extra)
    (tilt,) = [e for e in events if e['kind'] == 'tilt_target_not_reached']
    assert tilt['level'] == DiagnosticStatus.ERROR and tilt['dof'] == 'pitch'
    assert tilt['event'] == 'start' and 'seed case 1B' in tilt['message']
    assert {'dof', 't_s', 't_end_s', 'event', 'detected_t_s', 'reached_fraction'} <= set(
        tilt['values'])
    assert all(np.isfinite(float(v)) for e in events for k, v in e['values'].items()
               if k.endswith('_s'))
    # Summary: counts per kind, the bad messages, the window.
    _, values = msgs.diagnostic_values(health.messages[-1], 'motion_monitor')
    assert values['count_tilt_target_not_reached'] == '1'
    assert int(values['count_tracking_error']) == len(
        [f for f in summary['findings'] if f['kind'] == 'tracking_error'])
    assert int(values['rejected']) >= 2 and int(values['poses']) == rec.samples_used
    assert float(values['window_s']) == pytest.approx(30.0)
    # No aircraft/imu in this stream: the perception criteria say so, nothing else.
    assert values['not_evaluated'] == 'perception'


@pytest.mark.parametrize('name, value', [('step_s', 0.0), ('window_s', 0.1),
                                         ('pose_source', 'imu'), ('extra_signals', ['nope']),
                                         ('confirm_steps', 0)])
def test_monitor_node_rejects_bad_parameters(context, name, value):
    from motion_cueing.nodes.motion_monitor_node import MotionMonitorNode

    with pytest.raises(common.NodeConfigError):
        MotionMonitorNode(context=context, parameter_overrides=[Parameter(name, value=value)])
