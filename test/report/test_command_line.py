# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Error paths of workspace_limits_report: exit status 2, one line on stderr, no traceback.

Also the parts of the CLI contract that are not about numbers: --help explains
every option, the console script runs as a real process, a bad bag among several
fails alone, and the plot decimation keeps every peak.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from motion_cueing.model.kinematics import actuator_extensions
from motion_cueing.model.params import load_params
from workspace_limits.io.writer import BagWriter
from workspace_limits.report.cli import build_parser, main
from workspace_limits.report.figures import envelope

GEOMETRY = load_params(None).platform


def small_pose_bag(path, n=40, storage='mcap', topic='/motion/platform_pose'):
    poses = np.zeros((n, 6))
    poses[:, 0] = np.linspace(0.0, 0.2, n)
    w = BagWriter()
    w.add_pose(topic, 10**9 + np.arange(n) * 10**7, poses)
    return w.write(path, storage=storage)


def run_error(capsys, argv, *needles):
    """Run main(argv); assert exit 2 and one stderr line containing every needle."""
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse errors exit from parse_args
        rc = exc.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith('workspace_limits_report: error:'), err
    assert 'Traceback' not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def test_missing_and_not_a_bag(tmp_path, capsys):
    out = str(tmp_path / 'out')
    run_error(capsys, [str(tmp_path / 'nope'), '--out', out], 'does not exist')
    plain = tmp_path / 'plain'
    plain.mkdir()
    (plain / 'x.txt').write_text('hello')
    run_error(capsys, [str(plain), '--out', out], 'not a rosbag2 bag')
    run_error(capsys, [str(plain / 'x.txt'), '--out', out], 'not a bag')


def test_no_usable_topic_lists_topics(tmp_path, capsys):
    w = BagWriter()
    w.add_imu('/aircraft/imu', [1, 2, 3], np.zeros((3, 3)), np.zeros((3, 3)))
    bag = w.write(tmp_path / 'imu_only')
    line = run_error(capsys, [str(bag), '--out', str(tmp_path / 'o')], 'no usable topic',
                     '/aircraft/imu', 'sensor_msgs/msg/Imu')
    assert 'platform_pose' in line
    run_error(capsys, [str(bag), '--out', str(tmp_path / 'o'), '--source', 'extensions'],
              'no extensions topic')
    w = BagWriter()
    w.add_vector3('/motion/platform_pose', [1, 2], np.zeros((2, 3)))
    bag = w.write(tmp_path / 'wrong_type')
    run_error(capsys, [str(bag), '--out', str(tmp_path / 'o')], 'Vector3Stamped',
              'expected geometry_msgs/msg/PoseStamped')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_corrupt_and_truncated_files(tmp_path, capsys, storage):
    bag = small_pose_bag(tmp_path / 'bag', n=400, storage=storage)
    (data,) = [p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3')]
    raw = data.read_bytes()
    data.write_bytes(raw[:len(raw) // 2])
    if storage == 'mcap':  # cut in a record: what came before it is read (bag_recovery)
        assert main([str(bag), '--out', str(tmp_path / 'o'), '--no-figures', '--quiet']) == 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and 'unfinished bag' in err[0] and 'recovered' in err[0]
    else:
        run_error(capsys, [str(bag), '--out', str(tmp_path / 'o')], 'cannot read bag')
    data.write_bytes(b'\x00garbage' * 100)
    run_error(capsys, [str(bag), '--out', str(tmp_path / 'o')], 'cannot read bag')


def test_malformed_message(tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / 'bad_msgs'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/motion/platform_pose', 'geometry_msgs/msg/PoseStamped',
                                     typestore=ts)
        writer.write(conn, 1, b'\x00\x01\x00\x00' + b'\x05' * 10)
    run_error(capsys, [str(path), '--out', str(tmp_path / 'o')], 'malformed',
              '/motion/platform_pose')


def test_bad_csv_inputs(tmp_path, capsys):
    out = str(tmp_path / 'o')
    wrong = tmp_path / 'wrong.csv'
    wrong.write_text('t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n')
    run_error(capsys, ['--poses-csv', str(wrong), '--out', out], 'expected columns',
              'missing time_s')
    cell = tmp_path / 'cell.csv'
    cell.write_text('time_s,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n0.1,0,abc,0,0,0,0\n')
    run_error(capsys, ['--poses-csv', str(cell), '--out', out], 'bad cell')
    empty = tmp_path / 'empty.csv'
    empty.write_text('time_s,x,y,z,roll,pitch,yaw\n')
    run_error(capsys, ['--poses-csv', str(empty), '--out', out], 'no data rows')
    run_error(capsys, ['--extensions-csv', str(tmp_path / 'none.csv'), '--out', out],
              'does not exist')
    run_error(capsys, ['--extensions-csv', str(wrong), '--out', out], 'actuator_1')
    back = tmp_path / 'back.csv'
    back.write_text('time_s,x,y,z,roll,pitch,yaw\n1,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n')
    run_error(capsys, ['--poses-csv', str(back), '--out', out], 'must not decrease')
    far = tmp_path / 'far.csv'  # every sample beyond the physical stroke: nothing usable
    ext = actuator_extensions(np.array([[0.0, 0.0, -1.5, 0.0, 0.0, 0.0]] * 2), GEOMETRY)
    np.savetxt(far, np.column_stack([[0.0, 0.1], ext]), delimiter=',', comments='',
               header='time_s,' + ','.join(f'actuator_{i}' for i in range(1, 7)))
    run_error(capsys, ['--extensions-csv', str(far), '--out', out], 'no usable pose sample',
              'fk_not_converged 2')


def test_bad_options(tmp_path, capsys):
    bag = str(small_pose_bag(tmp_path / 'bag'))
    out = str(tmp_path / 'o')
    run_error(capsys, [bag, '--out', out, '--method', 'newton'], '--method')
    run_error(capsys, [bag, '--out', out, '--stroke-m', '-1'], '--stroke-m')
    run_error(capsys, [bag, '--out', out, '--stroke-m', '5'], '--stroke-m')
    run_error(capsys, [bag, '--out', out, '--step', '0.9'], '--step')
    run_error(capsys, [bag, '--out', out, '--near-limit-fraction', '2'],
              '--near-limit-fraction')
    run_error(capsys, [bag, '--out', out, '--jobs', '0'], '--jobs')
    run_error(capsys, [bag, '--pose', '0', '0', '0', '0', '0', '0', '--out', out],
              'exactly one input')
    run_error(capsys, ['--out', out], 'exactly one input')
    run_error(capsys, ['--pose', '0', '0', '0', '--out', out], '--pose')
    run_error(capsys, ['--pose', 'a', '0', '0', '0', '0', '0', '--out', out], 'invalid float')
    run_error(capsys, [bag], '--out')
    run_error(capsys, [bag, '--out', out, '--config', str(tmp_path / 'none.yaml')],
              'none.yaml')
    cfg = tmp_path / 'bad.yaml'
    cfg.write_text('/**:\n  ros__parameters:\n    platform:\n      stroke_mm: 1.0\n')
    run_error(capsys, [bag, '--out', out, '--config', str(cfg)], 'platform.stroke_mm')
    a_file = tmp_path / 'file'
    a_file.write_text('')
    run_error(capsys, [bag, '--out', str(a_file)], 'not a directory')


def test_one_bad_bag_among_several(tmp_path, capsys):
    good = small_pose_bag(tmp_path / 'good')
    out = tmp_path / 'out'
    rc = main([str(good), str(tmp_path / 'missing'), '--out', str(out), '--jobs', '2',
               '--quiet', '--no-figures'])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and 'missing' in err[0]
    with (out / 'summary.csv').open() as stream:
        rows = list(csv.DictReader(stream))
    assert [(r['bag'], r['status']) for r in rows] == [('good', 'ok'), ('missing', 'error')]
    assert (out / 'good' / 'limits.csv').exists()


def test_console_script_process_and_help(tmp_path):
    env = dict(os.environ, MPLBACKEND='Agg')
    script = Path(sys.executable).with_name('workspace_limits_report')
    cmd = ([str(script)] if script.exists()
           else [sys.executable, '-m', 'workspace_limits.report.cli'])
    proc = subprocess.run(cmd + [str(tmp_path / 'nothing'), '--out', str(tmp_path / 'o')],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count('\n') == 1 and 'does not exist' in proc.stderr
    assert 'Traceback' not in proc.stderr
    text = build_parser().format_help()
    for option in ('--out', '--pose', '--poses-csv', '--extensions-csv', '--source',
                   '--pose-topic', '--extensions-topic', '--config', '--stroke-m',
                   '--method', '--step', '--filter-tau-s', '--jobs', '--quiet',
                   'limits.csv', 'summary.json', 'trajectory_limits.png', 'Exit status'):
        assert option in text


def test_envelope_keeps_every_peak():
    rng = np.random.default_rng(1)
    n = 100_003
    t = np.arange(n) * 0.01
    y = rng.normal(size=(n, 2))
    y[54_321, 0] = 40.0
    y[777, 1] = -40.0
    y[5, 1] = np.nan
    te, ye = envelope(t, y, columns=500)
    assert te.shape == (1000,) and ye.shape == (1000, 2)
    assert np.nanmax(ye[:, 0]) == 40.0 and np.nanmin(ye[:, 1]) == -40.0
    np.testing.assert_array_equal(np.nanmax(ye, axis=0), np.nanmax(y, axis=0))
    np.testing.assert_array_equal(np.nanmin(ye, axis=0), np.nanmin(y, axis=0))
    assert np.all(np.diff(te) >= 0.0)


def test_unwritable_out_is_one_line_even_with_progress_on(tmp_path, capsys):
    bag = small_pose_bag(tmp_path / 'bag')
    blocker = tmp_path / 'file.csv'
    blocker.write_text('x')
    # progress is on (no --quiet): the error must still be the only stderr line
    run_error(capsys, [str(bag), '--out', str(blocker / 'sub')], 'sub')
    csv = tmp_path / 'poses.csv'
    csv.write_text('time_s,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n')
    run_error(capsys, ['--poses-csv', str(csv), '--out', str(blocker / 'sub')], 'sub')


def test_ctrl_c_among_several_bags_keeps_the_finished_reports(tmp_path):
    # One worker, three bags: Ctrl-C after the first report leaves that report
    # complete in DIR, none of the others (not half of one), and no summary.csv.
    import re
    import signal

    bags = []
    for k in range(3):
        n = 40_000
        poses = np.zeros((n, 6))
        poses[:, 0] = 0.3 * np.sin(np.arange(n) * 0.002 + k)
        w = BagWriter()
        w.add_pose('/motion/platform_pose', 10**9 + np.arange(n) * 10**7, poses)
        bags.append(str(w.write(tmp_path / f'bag{k}', storage='mcap')))
    out = tmp_path / 'reports'
    proc = subprocess.Popen([os.path.join(os.path.dirname(sys.executable),
                                          'workspace_limits_report'), *bags, '--out', str(out),
                             '--jobs', '1'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        for line in proc.stdout:
            if '[1/3' in line:
                break
        os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C: the workers too
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert 'Traceback' not in err, err
    stops = [ln for ln in err.splitlines() if ln.startswith(
        'workspace_limits_report: stopped by Ctrl-C (SIGINT); ')]
    assert len(stops) == 1, err
    m = re.search(r'the reports of (\d) of 3 bags are complete in .*\((.*)\); no summary\.csv',
                  stops[0])
    assert m, stops[0]
    done = m.group(2).split(', ')
    assert len(done) == int(m.group(1)) and 1 <= len(done) < 3
    assert sorted(p.name for p in out.iterdir()) == sorted(done)  # nothing half, no csv
    for name in done:
        summary = json.loads((out / name / 'summary.json').read_text())
        assert summary['samples_used'] == 40_000 and (out / name / 'report.md').is_file()
