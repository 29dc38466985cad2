# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A newcomer's mistakes are caught and the report says what it did (issue-style checks).

Named topics that are not in the bag, stamps that go backwards and gaps, a
``signals.csv`` given as ``--poses-csv``, criteria without their signals, ``--set``
overrides, the demo's per-case folders, and the documented defaults of every
report option against the code.
"""

from __future__ import annotations

import json
from pathlib import Path
import re

import numpy as np
import pytest

from motion_cueing.offline import demo
from motion_cueing.model.params import load_params, params_from_flat, ParamsError, parse_set_values
from motion_cueing.offline.simulation import run_case, write_csv
from workspace_limits.io.writer import _message, BagWriter
from workspace_limits.report.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]


def run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def pose_bag(path, n=40):
    poses = np.zeros((n, 6))
    poses[:, 0] = np.linspace(0.0, 0.2, n)
    w = BagWriter()
    w.add_pose('/motion/platform_pose', 10**9 + np.arange(n) * 10**7, poses)
    w.add_joints('/motion/actuator_feedback', 10**9 + np.arange(n) * 10**7, np.zeros((n, 6)))
    return w.write(path)


def test_a_named_topic_that_is_not_in_the_bag_is_an_error(tmp_path, capsys):
    bag = pose_bag(tmp_path / 'bag')
    out = str(tmp_path / 'o')
    for option, typo in (('--pose-topic', 'motion/platfrom_pose'),
                         ('--extensions-topic', 'motion/actuator_feedbak')):
        rc, _, err = run([str(bag), '--out', out, option, typo], capsys)
        lines = err.strip().splitlines()
        assert rc == 2 and len(lines) == 1, err
        assert typo in lines[0] and option in lines[0]
        assert '/motion/platform_pose' in lines[0] and '/motion/actuator_feedback' in lines[0]
    rc, _, err = run([str(bag), '--out', out, '--pose-topic', '/motion/platform_pose',
                      '--no-figures', '--quiet'], capsys)
    assert rc == 0 and err == ''


def write_raw_bag(path, stamps_ns, poses):
    """Write PoseStamped messages in the given (recorded) order, stamps as given."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    types = ts.types
    topic, msgtype = '/motion/platform_pose', 'geometry_msgs/msg/PoseStamped'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, msgtype, typestore=ts)
        for k, (stamp, pose) in enumerate(zip(stamps_ns, poses)):
            header = types['std_msgs/msg/Header'](
                stamp=types['builtin_interfaces/msg/Time'](sec=int(stamp) // 10**9,
                                                           nanosec=int(stamp) % 10**9),
                frame_id='motion_base_ned')
            msg = _message(types, msgtype, header, pose)
            writer.write(conn, 10**9 + k * 10**6, ts.serialize_cdr(msg, msgtype))
    return path


def test_backwards_stamps_and_gaps_warn_and_evaluate_the_monotonic_part(tmp_path, capsys):
    # 5 s at 100 Hz with samples 3.0 .. 3.5 s missing (a gap), then 60 "settling"
    # messages recorded afterwards but stamped 2.0 .. 2.59 s (backwards).
    t_main = np.round(np.arange(501) * 0.01, 2)
    t_main = t_main[(t_main < 3.0) | (t_main > 3.5)]
    t_back = np.round(2.0 + np.arange(60) * 0.01, 2)
    t_all = np.concatenate([t_main, t_back])
    poses = np.zeros((t_all.size, 6))
    poses[:, 0] = 0.1 * np.sin(t_all)
    poses[t_main.size:, 0] = -0.3  # the backwards part is elsewhere: must not be used
    bag = write_raw_bag(tmp_path / 'mixed', (10**9 + np.round(t_all * 1e9)).astype(np.int64),
                        poses)
    out = tmp_path / 'o'
    rc, _, err = run([str(bag), '--out', str(out), '--no-figures', '--quiet'], capsys)
    assert rc == 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('workspace_limits_report: warning:'), err
    assert 'backwards on 60 message(s)' in lines[0] and '1 gap(s)' in lines[0]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['skipped_by_reason']['stamp_backwards'] == 60
    assert summary['samples_used'] == t_main.size
    assert summary['samples_total'] == t_all.size
    tl = summary['timeline']
    assert tl['backwards'] == {'/motion/platform_pose': 60} and tl['gaps'] == 1
    assert tl['largest_gap_s'] == pytest.approx(0.52, abs=1e-6)
    assert tl['largest_gap_t_s'] == pytest.approx(2.99, abs=1e-6)
    rows = np.loadtxt(out / 'limits.csv', delimiter=',', skiprows=1, ndmin=2)
    np.testing.assert_allclose(rows[:, 0], t_main, atol=1e-9)
    np.testing.assert_allclose(rows[:, 1], 0.1 * np.sin(t_main), atol=1e-12)
    assert 'Time line warning' in (out / 'report.md').read_text()
    # A clean bag gives no warning.
    rc, _, err = run([str(pose_bag(tmp_path / 'clean')), '--out', str(tmp_path / 'c'),
                      '--no-figures', '--quiet'], capsys)
    assert rc == 0 and err == ''


@pytest.fixture(scope='module')
def signals_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp('sig') / 'signals.csv'
    return write_csv(run_case(load_params(None), '1B'), path)


def test_signals_csv_is_a_poses_csv_with_its_signals(signals_csv, tmp_path, capsys):
    out = tmp_path / 'o'
    rc, stdout, _ = run(['--poses-csv', str(signals_csv), '--out', str(out), '--no-figures'],
                        capsys)
    assert rc == 0
    s = json.loads((out / 'summary.json').read_text())
    assert s['not_evaluated'] == [] and 'not evaluated' not in stdout
    assert {'pose_command', 'tilt_target', 'extensions_command'} <= set(s['input']['signals'])
    tilt = [f for f in s['findings'] if f['kind'] == 'tilt_target_not_reached']
    assert [(f['dof'], f['cause']) for f in tilt] == [('pitch', 'platform')]
    assert 'tilt_target_not_reached 1' in stdout
    # The header names the expected columns briefly, not the 64 of the file.
    text = signals_csv.read_text().replace('pose_x_m', 'pose_xx_m', 1)
    bad = tmp_path / 'bad.csv'
    bad.write_text(text)
    rc, _, err = run(['--poses-csv', str(bad), '--out', str(out)], capsys)
    line = err.strip()
    assert rc == 2 and '\n' not in line and 'missing pose_x_m' in line
    assert len(line) < 300 and 'extension_feedback_1_m' not in line


def test_criteria_without_their_signals_are_listed_as_not_evaluated(tmp_path, capsys):
    path = tmp_path / 'poses.csv'
    t = np.arange(100) * 0.05
    path.write_text('time_s,x,y,z,roll,pitch,yaw\n' + ''.join(
        f'{ti},{0.1 * np.sin(ti)},0,0,0,0,0\n' for ti in t))
    out = tmp_path / 'o'
    rc, stdout, _ = run(['--poses-csv', str(path), '--out', str(out), '--no-figures'], capsys)
    assert rc == 0
    s = json.loads((out / 'summary.json').read_text())
    assert [(n['criterion'], n['missing']) for n in s['not_evaluated']] == [
        ('tilt', ['tilt_target']), ('tracking', ['pose_command'])]
    assert 'not evaluated: tilt (missing tilt_target)' in stdout
    assert 'not evaluated: tracking (missing pose_command)' in stdout
    md = (out / 'report.md').read_text()
    assert 'reached its tilt targets' not in md and 'followed its commands' not in md
    assert '**Not evaluated**' in md and 'motion/platform_command' in md
    # A single pose cannot have a tilt or a tracking finding either.
    rc, stdout, _ = run(['--pose', '0', '0', '0', '0', '0', '0', '--out', str(tmp_path / 'p'),
                         '--no-figures'], capsys)
    assert rc == 0 and 'not evaluated: tracking' in stdout


def test_set_overrides_take_the_declared_type():
    flat = parse_set_values(['platform.usable_stroke_m=0.6', 'limits.filter_tau_s=1',
                             'cases.command_stroke_m=[0, 0, 0.12]', 'cases.names=[1, 1A, 1B]'])
    assert flat == {'platform.usable_stroke_m': 0.6, 'limits.filter_tau_s': 1.0,
                    'cases.command_stroke_m': [0.0, 0.0, 0.12],
                    'cases.names': ['1', '1A', '1B']}
    assert isinstance(flat['limits.filter_tau_s'], float)
    p = load_params(None, set_values=['cases.command_stroke_m=[0.0, 0.0, 0.12]'])
    assert p.cases == params_from_flat({'cases.command_stroke_m': [0.0, 0.0, 0.12]}).cases
    assert p.case('1B').command_stroke_m == 0.12
    with pytest.raises(ParamsError, match='did you mean platform.usable_stroke_m'):
        parse_set_values(['platform.usable_strok_m=0.6'])
    with pytest.raises(ParamsError, match='KEY=VALUE'):
        parse_set_values(['platform.usable_stroke_m'])
    with pytest.raises(ParamsError, match='must be a double'):
        parse_set_values(['platform.usable_stroke_m=wide'])
    with pytest.raises(ParamsError, match='must be a list'):
        parse_set_values(['cases.command_stroke_m=0.1'])


def test_set_on_both_clis(tmp_path, capsys):
    from motion_cueing.offline.cli import main as offline_main

    out = tmp_path / 'lateral'
    rc = offline_main(['--case', '1', '--set', 'cases.pulse_channel=[f_y, f_x, f_x]',
                       '--set', 'cases.pulse_magnitude_mps2=[4.903325, 3.0, 3.0]',
                       '--duration-s', '30', '--out', str(out)])
    assert rc == 0
    rc, _, _ = run(['--poses-csv', str(out / 'signals.csv'), '--out', str(tmp_path / 'r'),
                    '--no-figures', '--quiet', '--set', 'limits.filter_tau_s=0.25'], capsys)
    assert rc == 0
    s = json.loads((tmp_path / 'r' / 'summary.json').read_text())
    assert s['settings']['filter_tau_s'] == 0.25
    assert s['dofs']['x']['excursion'] < 0.01  # a lateral pulse
    assert s['dofs']['y']['excursion'] > 0.3
    assert offline_main(['--case', '1', '--set', 'cases.pulse_chanel=[f_y]',
                         '--out', str(out)]) == 2
    assert 'did you mean cases.pulse_channel' in capsys.readouterr().err
    rc, _, err = run(['--pose', '0', '0', '0', '0', '0', '0', '--out', str(tmp_path / 'p'),
                      '--set', 'limits.filter_tau_z=1.0'], capsys)
    assert rc == 2 and 'limits.filter_tau_s' in err


def test_readme_claims_reproduce():
    """docs/configuration.md's numbers of the lateral pulse and the 1B stroke sensitivity."""
    base = load_params(None)
    lateral = load_params(None, set_values=['cases.pulse_channel=[f_y, f_x, f_x]',
                                            'cases.pulse_magnitude_mps2=[4.903325, 3.0, 3.0]'])
    r = run_case(lateral, '1')
    assert np.nanmax(np.abs(r.pose[:, 1])) == pytest.approx(0.42, abs=0.005)  # sway, m
    assert np.nanmax(np.abs(r.pose[:, 3])) == pytest.approx(0.20, abs=0.005)  # roll, rad
    for stroke, share in ((0.12, 0.62), (0.15, 0.78), (0.20, 0.97)):
        p = load_params(None, set_values=[f'cases.command_stroke_m=[0.0, 0.0, {stroke}]'])
        r = run_case(p, '1B')
        reached = np.nanmax(r.pose[:, 4]) / np.max(r.tilt_target[:, 1])
        assert reached == pytest.approx(share, abs=0.005), stroke
    assert base.case('1B').command_stroke_m == 0.15


def test_demo_replaces_only_its_own_case(tmp_path, monkeypatch, capsys):
    out = tmp_path / 'demo'
    kept = demo.case_dir(out, '1A') / 'report' / 'summary.json'
    kept.parent.mkdir(parents=True)
    kept.write_text('{}')
    stale = demo.case_dir(out, '1B') / 'old.txt'
    stale.parent.mkdir(parents=True)
    stale.write_text('from an earlier run')
    seen = []

    def fake_run(cmd, what):  # the three tools write into the folder they are given
        target = Path(cmd[cmd.index('--out') + 1])
        seen.append(target)
        target.mkdir(parents=True)
        (target / 'summary.json').write_text(json.dumps({'findings': []}))

    monkeypatch.setattr(demo, '_run', fake_run)
    assert demo.main(['--case', '1B', '--out', str(out)]) == 0
    assert kept.read_text() == '{}'  # case 1A untouched
    assert not stale.exists()  # case 1B's own folder replaced
    assert all(demo.case_dir(out, '1B') in p.parents for p in seen)
    assert demo.CASES == ('1', '1A', '1B')
    # Without --case: case 1A, then the V1-cut flight, each in its own folder.
    seen.clear()
    assert demo.main(['--out', str(out)]) == 0
    folders = {p.relative_to(out).parts[0] for p in seen}
    assert folders == {'case_1A', 'case_b737_v1_cut'}
    assert (demo.case_dir(out, '1B') / 'report' / 'summary.json').exists()  # 1B kept
    capsys.readouterr()


def documented_defaults():
    """Return {option: default cell} of every options table row in docs/report.md."""
    text = (ROOT / 'docs' / 'report.md').read_text()
    rows = {}
    for m in re.finditer(r'^\| `(--[a-z-]+)[^`]*` \| ([^|]+) \|', text, re.M):
        rows[m.group(1)] = m.group(2).strip()
    inline = re.findall(r'`(--[a-z-]+)` \(([0-9.]+)', text)
    return rows, inline


def test_documented_defaults_match_the_code():
    rows, inline = documented_defaults()
    params = load_params(None)
    config = {'limits.seed_step': params.limits.seed_step,
              'limits.filter_tau_s': params.limits.filter_tau_s,
              'platform.usable_stroke_m': params.platform.usable_stroke_m}
    parser = build_parser()
    options = [a for a in parser._actions if a.option_strings and a.dest != 'help']
    for action in options:
        name = max(action.option_strings, key=len)
        assert name in rows, f'{name} is not in the options tables of docs/report.md'
        cell, default = rows[name], action.default
        if isinstance(default, bool) or default == []:
            assert cell in ('off', 'none'), (name, cell)
        elif isinstance(default, (int, float)) and name != '--jobs':
            assert float(cell.strip('`')) == default, (name, cell, default)
        elif isinstance(default, str):
            assert cell.strip('`') == default, (name, cell, default)
        elif default is None:
            key = re.search(r'`([a-z_]+\.[a-z_0-9]+)`', cell)
            value = re.search(r'\(([0-9.]+)', cell)
            if key and value:  # "`limits.filter_tau_s` (0.5 s)": the config's value
                assert float(value.group(1)) == config[key.group(1)], (name, cell)
    defaults = {max(a.option_strings, key=len): a.default for a in options}
    for name, value in inline:
        assert name in defaults, name
        assert float(value) == defaults[name], (name, value, defaults[name])
    assert rows['--range-restricted-fraction'] == '0.75'
