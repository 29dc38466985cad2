# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The documentation's commands work as written.

Every shell block of README.md and docs/*.md is checked: each command of a console
script of this package uses only options its ``--help`` lists, and only parameters
(``-p NAME:=VALUE``) the node declares. Blocks tagged ``bash runnable`` are run as
written, in order, in a scratch directory holding ``config/`` (the only change: the
``ROS_DOMAIN_ID`` they export becomes the test's own), and their results checked.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import signal
import subprocess

from nodes_harness import read_bag, stamp_ns
import numpy as np
import pytest

from conftest import console_scripts, NODE_SCRIPTS, REPO_ROOT, VENV_BIN

DOCS = [os.path.join(REPO_ROOT, 'README.md')] + sorted(
    glob.glob(os.path.join(REPO_ROOT, 'docs', '*.md')))
FENCE = re.compile(r'^```([^\n`]*)\n(.*?)^```', re.M | re.S)


def shell_blocks():
    """Yield (file, info string, text) of every sh/bash block of the docs."""
    for path in DOCS:
        text = open(path, encoding='utf-8').read()
        for match in FENCE.finditer(text):
            info = match.group(1).strip()
            if info.split(' ')[0] in ('sh', 'bash', 'shell'):
                yield os.path.relpath(path, REPO_ROOT), info, match.group(2)


def commands(block):
    """Return the commands of a block as token lists (continuations joined)."""
    joined = re.sub(r'\\\n\s*', ' ', block)
    out = []
    for line in joined.splitlines():
        line = line.split(' #')[0].strip()
        if not line or line.startswith('#'):
            continue
        for part in re.split(r'\s*(?:&&|;|&(?!\d))\s*', line):
            try:
                tokens = shlex.split(part)
            except ValueError:
                continue
            if tokens:
                out.append(tokens)
    return out


def _help(script, env, cache={}):  # noqa: B006 - a deliberate per-session cache
    if script not in cache:
        if script in NODE_SCRIPTS:
            from motion_cueing.nodes.startup import node_help

            cache[script] = node_help(script)
        else:
            cache[script] = subprocess.run([os.path.join(VENV_BIN, script), '--help'],
                                           env=env, capture_output=True, text=True,
                                           timeout=120).stdout
    return cache[script]


def test_doc_commands_use_existing_options_and_parameters(ros_env):
    from motion_cueing.model.params import default_flat_parameters

    scripts = set(console_scripts())
    shared = set(default_flat_parameters())
    checked = 0
    for path, _info, block in shell_blocks():
        for tokens in commands(block):
            if tokens[0] not in scripts:
                continue
            checked += 1
            help_text = _help(tokens[0], ros_env)
            options = re.findall(r'(?<![\w-])--?[a-z][\w-]*', help_text)
            ros = False
            for i, tok in enumerate(tokens[1:], 1):
                if tok == '--ros-args':
                    ros = True
                elif ros and tokens[i - 1] == '-p':
                    name = tok.split(':=')[0]
                    assert f'  {name} (default' in help_text or name in shared, (
                        f'{path}: {tokens[0]} has no parameter {name}')
                elif not ros and tok.startswith('-') and not re.match(r'-\d', tok):
                    assert tok.split('=')[0] in options, f'{path}: {tokens[0]} {tok}?'
    assert checked >= 15  # the docs really have commands of ours


def _runnable_blocks():
    return [(path, block) for path, info, block in shell_blocks()
            if 'runnable' in info.split()]


def test_runnable_doc_recipes_run_as_written(ros_env, ros_domain, tmp_path):
    blocks = _runnable_blocks()
    assert len(blocks) >= 2
    os.symlink(os.path.join(REPO_ROOT, 'config'), tmp_path / 'config')
    for path, block in blocks:
        script = re.sub(r'export ROS_DOMAIN_ID=\d+', f'export ROS_DOMAIN_ID={ros_domain}',
                        block)
        assert 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in script, path
        # Its own process group: on a failure nothing it started is left running.
        proc = subprocess.Popen(['bash', '-e', '-c', script], cwd=tmp_path, env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            _out, err = proc.communicate(timeout=150)
        except subprocess.TimeoutExpired:
            left = subprocess.run(['ps', '-o', 'pid,stat,etime,args', '-g', str(proc.pid)],
                                  capture_output=True, text=True).stdout
            os.killpg(proc.pid, signal.SIGKILL)
            _out, err = proc.communicate()
            raise AssertionError(f'{path}: recipe did not finish; running: {left}; '
                                 f'{_out[-2000:]} {err[-3000:]}') from None
        finally:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        assert proc.returncode == 0, (path, block, err[-3000:])
        assert 'Traceback' not in err and 'terminate called' not in err, err[-3000:]
    # The hand run: the whole piece of case 1A, answered, settled back to the null pose.
    bag = read_bag(tmp_path / 'out' / 'hand_run')
    imu = [stamp_ns(m) for _, m in bag['/aircraft/imu']]
    assert len(imu) == 90  # 6 s at 15 Hz: nothing lost at the start
    for topic, msgs in bag.items():
        stamps = np.array([stamp_ns(m) for _, m in msgs if hasattr(m, 'header')])
        assert np.all(np.diff(stamps) >= 0), f'{topic}: stamps go backwards'
    poses = bag['/motion/platform_command']
    assert len(poses) > len(imu)  # settling commands after the input
    last = poses[-1][1].pose
    assert (last.position.x, last.position.y, last.position.z) == (0.0, 0.0, 0.0)
    assert stamp_ns(poses[len(imu)][1]) > imu[-1]
    assert (tmp_path / 'out' / 'hand_run_report' / 'report.md').is_file()
    # The replay with the new configuration: every input, a command for each.
    tuned = read_bag(tmp_path / 'out' / 'hand_run_tuned')
    assert [stamp_ns(m) for _, m in tuned['/aircraft/imu']] == imu
    cmd = [stamp_ns(m) for _, m in tuned['/motion/actuator_command']]
    assert cmd[:len(imu)] == imu
    assert (tmp_path / 'out' / 'hand_run_tuned_report' / 'report.md').is_file()
    # docs/bridges.md: JSBSim flew 7.5 s at 60 Hz through the bridge into the recorder.
    bridge = read_bag(tmp_path / 'out' / 'jsbsim_bridge')
    assert len(bridge['/aircraft/imu']) > 200
    assert len(bridge['/aircraft/pilot_specific_force']) == len(bridge['/aircraft/imu'])
    assert bridge['/motion/diagnostics/bridge']


@pytest.mark.parametrize('path', DOCS)
def test_docs_set_up_ros_themselves(path):
    # The project documents itself: no helper script from outside the repository.
    assert 'ros-env.sh' not in open(path, encoding='utf-8').read(), path
