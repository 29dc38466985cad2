# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Offline runs of recorded inputs: ``motion_cueing_offline --input-csv / --input-bag``.

The numbers must be the cueing node's for the same messages: the node fed a bag by
``bag_player`` (its reader, node and timing) publishes exactly the offline run's
commands, and the offline run's ``--out-bag`` is a bag ``workspace_limits_report``
reads unchanged.
"""

from __future__ import annotations

import csv
from pathlib import Path
import threading

import numpy as np
import pytest

from nodes_harness import Collector, positions, read_bag, spin_for, spin_until, stamp_ns

from motion_cueing.model.cueing import CueingPipeline
from motion_cueing.offline.cli import main as offline_main
from motion_cueing.model.params import default_params_path, load_params, params_from_flat
from motion_cueing.offline.recorded_input import (cueing_inputs, MAX_ANGULAR_ACCELERATION_RADPS2,
                                                  MAX_RATE_RADPS, MAX_SPECIFIC_FORCE_MPS2,
                                                  read_input_bag, read_input_csv)
from motion_cueing.offline.simulation import csv_columns, run_case, run_samples
from workspace_limits.io.writer import BagWriter

G = 9.80665


def _write_csv(path: Path, header: list[str], rows) -> Path:
    with path.open('w', newline='') as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow([repr(float(v)) for v in row])
    return path


def _read_signals(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=np.float64)


def _config(tmp_path: Path, rate_hz: float) -> Path:
    text = default_params_path().read_text()
    text = text.replace('    rate_hz: 30.0\n', f'    rate_hz: {rate_hz!r}\n', 1)
    assert f'rate_hz: {rate_hz!r}' in text
    path = tmp_path / 'config.yaml'
    path.write_text(text)
    return path


def test_a_case_written_as_csv_runs_as_the_case_bit_for_bit(tmp_path):
    params = load_params()
    case = run_case(params, '1', duration_s=6.0)  # 15 Hz
    src = _write_csv(tmp_path / 'case1.csv', ['time_s', 'f_x', 'f_y', 'f_z', 'p', 'q', 'r'],
                     np.hstack([case.time_s[:, None], case.f_cg, case.omega_body]))
    out = tmp_path / 'out'
    assert offline_main(['--input-csv', str(src), '--out', str(out),
                         '--config', str(_config(tmp_path, 15.0))]) == 0
    header, table = _read_signals(out / 'signals.csv')
    assert header == csv_columns()  # signals.csv keeps its column names
    np.testing.assert_array_equal(table[:, 0], case.time_s)
    first = header.index('extension_command_1_m')
    np.testing.assert_array_equal(table[:, first:first + 6], case.extensions_command)
    for name in ('fig_3_12_inputs.png', 'fig_3_13_platform.png'):
        assert (out / name).stat().st_size > 10_000


def test_irregular_steps_and_angular_acceleration_columns(tmp_path):
    rng = np.random.default_rng(3)
    dt = rng.uniform(0.01, 0.06, 120)  # irregular, none near 1/30 within 1 us
    dt = np.where(np.abs(dt - 1 / 30) < 1e-4, 0.02, dt)
    t = np.concatenate([[0.5], 0.5 + np.cumsum(dt)])
    n = t.size
    f = np.column_stack([2.0 * np.sin(t), 0.5 * np.cos(2 * t), -G + 0.3 * np.sin(3 * t)])
    w = np.column_stack([0.05 * np.sin(t), 0.1 * np.sin(2 * t), 0.02 * np.cos(t)])
    w_dot = np.column_stack([0.05 * np.cos(t), 0.2 * np.cos(2 * t), -0.02 * np.sin(t)])
    cols = ['q', 'time_s', 'f_x', 'f_y', 'f_z', 'p', 'r', 'q_dot', 'p_dot', 'r_dot']  # any order
    data = np.column_stack([w[:, 1], t, f, w[:, 0], w[:, 2], w_dot[:, 1], w_dot[:, 0],
                            w_dot[:, 2]])
    src = _write_csv(tmp_path / 'flight.csv', cols, data)
    out = tmp_path / 'out'
    assert offline_main(['--input-csv', str(src), '--out', str(out)]) == 0
    header, table = _read_signals(out / 'signals.csv')
    # independent expectation: the pipeline stepped by the time differences, first step
    # 1 / rate_hz, with the given angular accelerations
    params = load_params()
    pipe = CueingPipeline(params)
    steps = np.concatenate([[1.0 / params.rate_hz], np.diff(np.round(t * 1e9)) * 1e-9])
    want = np.array([pipe.step(f[k], w[k], steps[k], w_dot[k]).extensions_command_m
                     for k in range(n)])
    first = header.index('extension_command_1_m')
    np.testing.assert_array_equal(table[:, first:first + 6], want)
    np.testing.assert_allclose(table[:, 0], t, rtol=0, atol=1e-12)
    # without the columns the rates are differenced instead: other numbers
    plain = _write_csv(tmp_path / 'plain.csv', cols[:7], data[:, :7])
    assert offline_main(['--input-csv', str(plain), '--out', str(tmp_path / 'o2')]) == 0
    _, table2 = _read_signals(tmp_path / 'o2' / 'signals.csv')
    assert np.max(np.abs(table2[:, first:first + 6] - want)) > 1e-9


def test_the_printed_rate_is_the_inputs_own(tmp_path, capsys):
    # A 50 Hz recording run with the config's rate_hz of 30 Hz: the line names 50 Hz
    # (the steps come from the stamps), and says what rate_hz still sets.
    t = np.arange(100) / 50.0
    f = np.column_stack([0.5 * np.sin(t), np.zeros(100), np.full(100, -G)])
    src = _write_csv(tmp_path / 'fifty.csv', ['time_s', 'f_x', 'f_y', 'f_z', 'p', 'q', 'r'],
                     np.column_stack([t, f, np.zeros((100, 3))]))
    assert offline_main(['--input-csv', str(src), '--out', str(tmp_path / 'out')]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith('input fifty: 100 samples at 50 Hz (from the stamps; rate_hz 30 '
                            'sets only the first step and the gap clamp)'), first


@pytest.mark.parametrize('text, needle', [
    ('', 'empty file'),
    ('time_s,f_x,f_y,f_z,p,q\n0,0,0,-9.8,0,0\n', 'missing column(s) r'),
    ('time_s,f_x,f_y,f_z,p,q,r,p_dot\n0,0,0,-9.8,0,0,0,0\n', 'p_dot,q_dot,r_dot or none'),
    ('time_s,f_x,f_y,f_z,p,q,r\n0,0,0,-9.8,0,0,0\n0.1,0,x,-9.8,0,0,0\n', 'line 3: not a number'),
    ('time_s,f_x,f_y,f_z,p,q,r\n0,0,0,-9.8,0,0,0\n0,0,0,-9.8,0,0,0\n', 'line 3: time_s must'),
    ('time_s,f_x,f_y,f_z,p,q,r\n-1,0,0,-9.8,0,0,0\n', 'line 2: time_s must be finite'),
    ('time_s,f_x,f_y,f_z,p,q,r\n0,0,0,-9.8,0,0,0\n0.1,0,0,-9.8,nan,0,0\n', 'line 3: non-finite'),
    ('time_s,f_x,f_y,f_z,p,q,r\n0,0,0,-200,0,0,0\n', 'line 2: |f| > 100'),
    ('time_s,f_x,f_y,f_z,p,q,r\n0,0,0,-9.8,0,0,0\n0.1,0,0,-9.8,0\n', 'line 3: 5 fields'),
    ('time_s,f_x,f_y,f_z,p,q,r\n', 'no data rows'),
])
def test_bad_csv_one_line_exit_2(tmp_path, capsys, text, needle):
    src = tmp_path / 'bad.csv'
    src.write_text(text)
    assert offline_main(['--input-csv', str(src), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err, err


def test_bad_bags_one_line_exit_2(tmp_path, capsys):
    w = BagWriter()
    w.add_pose('/motion/platform_pose', [1, 2], np.zeros((2, 6)))
    no_imu = w.write(tmp_path / 'no_imu')
    plain = tmp_path / 'plain'
    plain.mkdir()
    for bag, needle in ((no_imu, 'aircraft/imu not in bag'), (plain, 'not a rosbag2 bag'),
                        (tmp_path / 'nope', 'does not exist')):
        assert offline_main(['--input-bag', str(bag), '--out', str(tmp_path / 'out')]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and needle in err, err
    exists = tmp_path / 'exists'
    exists.mkdir()
    assert offline_main(['--case', '1', '--out', str(tmp_path / 'o'), '--out-bag',
                         str(exists)]) == 2
    assert 'already exists' in capsys.readouterr().err


def _input_bag(path: Path) -> Path:
    """Write a recorded flight with everything the node's input rules deal with."""
    rng = np.random.default_rng(5)
    dt_ns = np.full(100, round(1e9 / 30))  # nominal 30 Hz, integer ns (snapped)
    dt_ns[10:30] = rng.integers(15_000_000, 50_000_000, 20)  # irregular
    dt_ns[50] = 200_000_000  # a gap: the step is clamped to 4 / rate_hz
    t_ns = 5_000_000_000 + np.cumsum(dt_ns)
    t = (t_ns - t_ns[0]) * 1e-9
    ramp = np.clip((t - 0.3) / 0.5, 0.0, 1.0)
    f = np.column_stack([3.0 * ramp, 0.8 * np.sin(2 * t), -G - 0.5 * np.sin(3 * t)])
    w = np.column_stack([0.1 * np.sin(3 * t), 0.05 * ramp, 0.08 * np.sin(t)])
    w_dot = np.column_stack([0.3 * np.cos(3 * t), 0.01 * np.ones_like(t), 0.08 * np.cos(t)])
    f[20, 1] = np.nan  # rejected: non-finite
    f[40, 0] = 150.0  # rejected: implausible
    t_ns[60] = t_ns[59]  # rejected: the stamp does not move forward
    acc = np.ones(t.size, dtype=bool)
    # none for 70..79: 70 still uses the one of 69 (33 ms old), 71..79 are older than
    # 1.5 periods (50 ms) and take the backward difference of the rates; so do 85 (after
    # two missing), 88 to 90 (88's and 90's rejected, 87's and 89's missing)
    acc[70:80] = False
    acc[[84, 85, 87, 89]] = False
    acc_t = t_ns.copy()
    w_dot[88] = [np.nan, 0.0, 0.0]  # rejected
    w_dot[90, 2] = 2.0 * MAX_ANGULAR_ACCELERATION_RADPS2  # rejected
    writer = BagWriter()
    # added first: at equal stamps the angular acceleration precedes the IMU sample
    writer.add_vector3('/aircraft/angular_acceleration', acc_t[acc], w_dot[acc],
                       'aircraft_body_frd')
    writer.add_imu('/aircraft/imu', t_ns, f, w)
    return writer.write(path)


def test_bag_input_follows_the_node_rules(tmp_path):
    bag = _input_bag(tmp_path / 'flight')
    inputs = cueing_inputs(read_input_bag(bag), 30.0)
    assert inputs.rejected == {'rejected_messages': 3, 'rejected_angular_acceleration': 2}
    assert inputs.t_ns.size == 97 and np.all(np.diff(inputs.t_ns) > 0)
    assert inputs.dt_s[0] == 1 / 30 and np.sum(inputs.dt_s == 1 / 30) > 60
    assert np.max(inputs.dt_s) == pytest.approx(4 / 30)
    kept_t = inputs.t_ns.tolist()
    missing = [i for i, t in enumerate(read_input_bag(bag).imu_t_ns.tolist())
               if t in kept_t and not inputs.has_omega_dot[kept_t.index(t)]]
    assert missing == list(range(71, 80)) + [85, 88, 89, 90]
    assert (MAX_SPECIFIC_FORCE_MPS2, MAX_RATE_RADPS) == (100.0, 10.0)


def test_node_fed_the_bag_publishes_the_offline_commands_bit_for_bit(tmp_path, ros_domain):
    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from motion_cueing.nodes import common
    from motion_cueing.nodes.bag_player import BagPlayerNode, play
    from motion_cueing.nodes.bag_player import read_bag as player_read_bag
    from motion_cueing.nodes.cueing_node import CueingNode
    from workspace_limits.report.cli import main as report_main

    bag = _input_bag(tmp_path / 'flight')
    # the offline run of the bag, with its bag in the node topics
    out_bag = tmp_path / 'offline_bag'
    assert offline_main(['--input-bag', str(bag), '--out', str(tmp_path / 'offline'),
                         '--out-bag', str(out_bag)]) == 0
    params = load_params()
    inputs = cueing_inputs(read_input_bag(bag), params.rate_hz)
    offline = run_samples(params, (inputs.t_ns - inputs.t_ns[0]) / 1e9, inputs.f_cg_mps2,
                          inputs.omega_radps, inputs.dt_s, inputs.omega_dot_radps2)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    nodes = []
    try:
        node = CueingNode(context=ctx)
        nodes.append(node)
        # the node's input limits are the ones the offline run applies
        for name, value in (('max_specific_force_mps2', MAX_SPECIFIC_FORCE_MPS2),
                            ('max_rate_radps', MAX_RATE_RADPS),
                            ('max_angular_acceleration_radps2',
                             MAX_ANGULAR_ACCELERATION_RADPS2)):
            assert node.get_parameter(name).value == value
        driver = Node('test_driver', context=ctx)
        nodes.append(driver)
        got = Collector(driver, JointState, '/' + common.ACTUATOR_COMMAND_TOPIC)
        tilt = Collector(driver, Vector3Stamped, '/' + common.DIAG_TILT_TOPIC)
        ex = common.make_executor(ctx)
        for n in nodes:
            ex.add_node(n)
        # the node publishes diagnostics only to matched subscribers: match them first
        assert spin_until(ex, lambda: all(
            len(node.get_subscriptions_info_by_topic(t)) >= 1 for t in
            ('/' + common.ACTUATOR_COMMAND_TOPIC, '/' + common.DIAG_TILT_TOPIC)), 30.0)
        assert spin_until(ex, lambda: node._tilt_pub.get_subscription_count() > 0
                          and node._cmd_pub.get_subscription_count() > 0, 30.0)
        # bag_player's own reader, node and timing, in this process: it starts only once
        # the cueing node itself sees its publishers (not any subscriber on the domain)
        topics, messages = player_read_bag(bag)
        player = BagPlayerNode(topics, context=ctx)
        nodes.append(player)
        assert spin_until(ex, lambda: player.matched(1) and all(
            node.count_publishers(t) >= 1 for t in ('/aircraft/imu',
                                                    '/aircraft/angular_acceleration')), 30.0)
        spin_for(ex, 0.3)
        thread = threading.Thread(target=play, args=(player, messages), kwargs={'rate': 2.0},
                                  daemon=True)
        thread.start()
        n = inputs.t_ns.size
        done = spin_until(ex, lambda: len(got) >= n and len(tilt) >= n, 60.0)
        thread.join(timeout=30.0)
        assert done, (len(got), len(tilt), n, node.counters, player.published)
        assert node.counters['rejected_messages'] == 3
        assert node.counters['rejected_angular_acceleration'] == 2
        assert [stamp_ns(m) for m in got.messages] == inputs.t_ns.tolist()
        np.testing.assert_array_equal(positions(got.messages), offline.extensions_command)
        node_tilt = np.array([[m.vector.x, m.vector.y] for m in tilt.messages])
        np.testing.assert_array_equal(node_tilt, offline.tilt_target)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    # the offline bag: the node topics, the input stamps, the same commands
    rec = read_bag(out_bag)
    for topic in ('/aircraft/imu', '/motion/actuator_command', '/motion/platform_command',
                  '/motion/actuator_feedback', '/motion/platform_pose',
                  '/motion/diagnostics/tilt_target'):
        assert topic in rec, topic
    cmd = [m for _, m in rec['/motion/actuator_command']]
    assert [stamp_ns(m) for m in cmd] == inputs.t_ns.tolist()
    np.testing.assert_array_equal(positions(cmd), offline.extensions_command)
    # and the limit report reads it unchanged
    assert report_main([str(out_bag), '--out', str(tmp_path / 'report')]) == 0
    assert (tmp_path / 'report' / 'summary.json').is_file()


def test_params_of_another_rate_are_used_for_the_steps(tmp_path):
    # the same bag at rate_hz 15: 1/30 s steps are no longer the nominal one
    bag = _input_bag(tmp_path / 'flight')
    inputs = cueing_inputs(read_input_bag(bag), 15.0)
    assert inputs.dt_s[0] == 1 / 15 and not np.any(inputs.dt_s[1:] == 1 / 30)
    result = run_samples(params_from_flat({'rate_hz': 15.0}), inputs.t_ns / 1e9,
                         inputs.f_cg_mps2, inputs.omega_radps, inputs.dt_s,
                         inputs.omega_dot_radps2, rate_hz=15.0)
    assert result.rate_hz == 15.0 and np.all(np.isfinite(result.extensions_command))
    csv_in = read_input_csv(_write_csv(tmp_path / 'x.csv', ['time_s', 'f_x', 'f_y', 'f_z',
                                                            'p', 'q', 'r'],
                                       [[0.0, 0, 0, -G, 0, 0, 0], [0.1, 1, 0, -G, 0, 0, 0]]))
    assert csv_in.imu_t_ns.tolist() == [0, 100_000_000]
