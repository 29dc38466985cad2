# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Every console script stops the same way on Ctrl-C (docs/nodes.md, "Stopping").

Each script of setup.py is started with arguments that keep it busy (``LONG_RUNNING``:
a script without an entry fails the test, so a new script must say how it is kept
busy), gets SIGINT on its whole process group - a terminal's Ctrl-C - once it has
started working, and must then exit 130 with exactly one line
``SCRIPT: stopped by Ctrl-C (SIGINT); <what was kept>`` on stderr, no traceback, and
outputs that are either complete or absent (no half report, no bag without its
index, no staging directory left behind). The scripts run in parallel.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import threading
import time

import pytest

from conftest import console_scripts, VENV_BIN

ABORT_SIGNS = ('Traceback', 'terminate called', 'Fatal Python error', 'Aborted',
               'error_already_set')
#: A ROS process's start-up line (motion_cueing.nodes.common.startup_line).
STARTED = r'^\w+ \(pid \d+\): subscribes'

# script -> (arguments ({tmp}: the test's directory), when it is busy, what it leaves).
# When: ('line', REGEX[, S]) - (S seconds after) a line of its output matches;
# ('handlers', S) - S seconds after it catches SIGTERM (Python catches SIGINT from its
# start, SIGTERM only once a script installs the stop rule: its main() runs).
LONG_RUNNING = {
    'motion_cueing_offline': (['--case', '1A', '--duration-s', '3000', '--out',
                               '{tmp}/offline'], ('handlers', 1.0), 'offline'),
    'workspace_limits_report': (['--poses-csv', '{tmp}/poses.csv', '--out', '{tmp}/report'],
                                ('line', r'read \d+ pose samples'), 'report'),
    'motion_cueing_omct': (['--out', '{tmp}/omct', '--tests', '4,6', '--workers', '2'],
                           ('handlers', 2.0), 'omct'),
    'motion_cueing_tune': (['--scenarios', '1', '--duration-s', '8', '--budget', '100000',
                            '--workers', '1', '--no-figures', '--out', '{tmp}/tune'],
                           ('line', r'evaluations, best objective'), 'tune'),
    'bag_recover': (['{tmp}/unfinished', '--out', '{tmp}/recovered'], ('handlers', 0.3),
                    'recover'),
    'motion_cueing_sim': (['--case', '1A', '--out', '{tmp}/sim'],
                          ('line', r'^motion_cueing_sim: case 1A: every node connected', 2.0),
                          'sim'),
    'bag_recorder': (['{tmp}/recorded'], ('line', STARTED), 'recorder'),
    'motion_cueing_geometry': (['--base-radius-m', '0.60', '--base-pair-angle-deg', '18',
                                '--platform-radius-m', '0.45', '--platform-pair-angle-deg',
                                '12', '--neutral-length-m', '0.75', '--stroke-m', '0.10',
                                '--usable-stroke-m', '0.09', '--out', '{tmp}/rig.yaml',
                                '--figure', '{tmp}/rig.png'], ('handlers', 0.3), 'rig'),
    'bag_player': (['{tmp}/slow_bag', '--wait-for-subscribers', '0', '--discovery-s', '0.1'],
                   ('line', r'^bag_player \(pid'), None),
    # Waits for a cueing node that never comes: runs until stopped.
    'flight_signal_node': (['--ros-args', '-p', 'wait_for_node:=no_such_node'],
                           ('line', STARTED), None),
    # Listens on a free UDP port for a simulator that never sends: runs until stopped.
    'flight_bridge_node': (['--ros-args', '-p', 'port:=0'], ('line', STARTED), None),
}
for _node in ('cueing_node', 'platform_sim_node', 'inverse_kinematics_node',
              'workspace_limits_node', 'perception_node', 'motion_monitor_node',
              'motion_driver_node',  # the driver stays parked: nothing to park first
              'visualization_node'):
    LONG_RUNNING[_node] = ([], ('line', STARTED), None)


class Run:
    """A console script in its own process group, its output collected by threads."""

    def __init__(self, name, args, env):
        self.name = name
        self.proc = subprocess.Popen([os.path.join(VENV_BIN, name), *args], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, start_new_session=True)
        self.out: list[str] = []
        self.err: list[str] = []
        self.started = time.monotonic()
        self.ready_at: float | None = None
        self.sent_at: float | None = None
        self.ended_at: float | None = None
        self.threads = [threading.Thread(target=self._read, args=(s, b), daemon=True)
                        for s, b in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))]
        for t in self.threads:
            t.start()

    @staticmethod
    def _read(stream, lines):
        for line in stream:
            lines.append(line.rstrip('\n'))

    def handlers_installed(self):
        """Return whether the process catches SIGTERM (its stop rule is installed)."""
        try:
            with open(f'/proc/{self.proc.pid}/status', encoding='ascii') as f:
                caught = next(int(ln.split()[1], 16) for ln in f if ln.startswith('SigCgt'))
        except (OSError, StopIteration):
            return False
        return bool(caught & (1 << (signal.SIGTERM - 1)))

    def busy(self, when):
        """Return whether the script has started working (``when`` of LONG_RUNNING)."""
        kind, arg, *after = when
        if self.ready_at is None:
            if kind == 'line':
                seen = any(re.search(arg, ln) for ln in self.out + self.err)
            else:
                seen = self.handlers_installed()
            if seen:
                self.ready_at = time.monotonic()
        delay = arg if kind == 'handlers' else (after[0] if after else 0.0)
        return self.ready_at is not None and time.monotonic() - self.ready_at >= delay

    def interrupt(self):
        os.killpg(self.proc.pid, signal.SIGINT)  # the whole group, as a terminal does
        self.sent_at = time.monotonic()

    def finish(self, timeout_s):
        try:
            self.proc.wait(timeout=timeout_s)
        finally:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        for t in self.threads:
            t.join(timeout=5.0)
        return self.proc.returncode


# ------------------------------------------------------------------ inputs and outputs

def _poses_csv(path, n=150_000, rate_hz=100.0):
    import numpy as np

    t = np.arange(n) / rate_hz
    pose = np.zeros((n, 6))
    pose[:, 0] = 0.3 * np.sin(0.2 * t)
    pose[:, 4] = 0.1 * np.sin(0.13 * t)
    np.savetxt(path, np.column_stack([t, pose]), delimiter=',', fmt='%.6f',
               header='time_s,x,y,z,roll,pitch,yaw', comments='')


def _bags(tmp):
    """Write an unfinished bag to recover (no metadata.yaml) and a slow one to play."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=1, nanosec=0), frame_id='x')
    state = types['sensor_msgs/msg/JointState'](
        header=header, name=[f'actuator_{i}' for i in range(1, 7)], position=np.zeros(6),
        velocity=np.zeros(0), effort=np.zeros(0))
    raw = bytes(store.serialize_cdr(state, 'sensor_msgs/msg/JointState'))
    with Writer(tmp / 'unfinished', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/motion/actuator_feedback', 'sensor_msgs/msg/JointState',
                                typestore=store)
        for k in range(60_000):
            w.write(conn, 10**9 + k * 10**7, raw)
    (tmp / 'unfinished' / 'metadata.yaml').unlink()
    with Writer(tmp / 'slow_bag', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/motion/actuator_feedback', 'sensor_msgs/msg/JointState',
                                typestore=store)
        for k in range(2):  # 100 s apart: the player waits for the second
            w.write(conn, 10**9 + k * 100 * 10**9, raw)


def _complete_bag(path):
    from rosbags.highlevel import AnyReader

    assert (path / 'metadata.yaml').is_file(), f'{path}: no metadata.yaml'
    with AnyReader([path]) as reader:
        return sum(1 for _ in reader.messages())


def _check_outputs(kind, tmp):
    """Assert that what ``kind`` leaves is complete or absent; return 'complete'/'absent'."""
    if kind == 'offline':
        out = tmp / 'offline'
        if not out.exists():
            return 'absent'
        names = {p.name for p in out.iterdir()}
        assert names == {'signals.csv', 'fig_3_12_inputs.png', 'fig_3_13_platform.png'}, names
        rows = sum(1 for _ in (out / 'signals.csv').open()) - 1
        assert rows == 45_000, rows  # 3000 s at 15 Hz: every row
        return 'complete'
    if kind == 'report':
        out = tmp / 'report'
        if not out.exists():
            return 'absent'
        summary = json.loads((out / 'summary.json').read_text())
        assert summary['samples_used'] == 150_000
        assert sum(1 for _ in (out / 'limits.csv').open()) == 150_001
        assert all((out / f).is_file() for f in summary['figures'].values())
        assert (out / 'report.md').is_file()
        return 'complete'
    if kind == 'omct':
        out = tmp / 'omct'
        if not out.exists():
            return 'absent'
        names = {p.name for p in out.iterdir()}
        assert names == {'omct.json', 'omct.csv', 'omct.png', 'omct_distortion.png'}, names
        json.loads((out / 'omct.json').read_text())
        return 'complete'
    if kind == 'tune':  # Ctrl-C during the search: the best result so far, complete
        summary = json.loads((tmp / 'tune' / 'tuning.json').read_text())
        assert summary['search']['stopped'] == 'interrupted'
        assert (tmp / 'tune' / 'tuned.yaml').is_file() and (tmp / 'tune' / 'tuning.md').is_file()
        return 'complete'
    if kind == 'recover':
        assert not (tmp / 'unfinished' / 'metadata.yaml').exists()  # the source untouched
        if not (tmp / 'recovered').exists():
            return 'absent'
        assert _complete_bag(tmp / 'recovered') == 60_000
        return 'complete'
    if kind == 'sim':
        if not (tmp / 'sim').exists():
            return 'absent'
        assert _complete_bag(tmp / 'sim') > 0  # stopped while flying
        return 'complete'
    if kind == 'rig':  # each file whole or not there, no partial file left
        assert not list(tmp.glob('.rig.partial*')), list(tmp.glob('.rig.partial*'))
        if (tmp / 'rig.yaml').exists():
            assert 'platform:' in (tmp / 'rig.yaml').read_text()
        if (tmp / 'rig.png').exists():
            assert (tmp / 'rig.png').read_bytes()[:4] == b'\x89PNG'
        return 'complete' if (tmp / 'rig.yaml').exists() else 'absent'
    if kind == 'recorder':
        _complete_bag(tmp / 'recorded')  # the bag is closed: complete, maybe empty
        return 'complete'
    raise AssertionError(kind)


def test_every_console_script_stops_the_same_way_on_ctrl_c(ros_env, tmp_path):
    from domain_coordinator import domain_id

    scripts = console_scripts()
    missing = [s for s in scripts if s not in LONG_RUNNING]
    assert not missing, (f'console scripts without an entry in LONG_RUNNING of '
                         f'test/test_stopping.py (arguments that keep them busy): {missing}')
    _poses_csv(tmp_path / 'poses.csv')
    _bags(tmp_path)
    env = dict(ros_env, MPLBACKEND='Agg')
    with domain_id() as sim_domain:  # the simulator's graph apart from the lone nodes
        runs = {}
        for name in scripts:
            args, _when, _kind = LONG_RUNNING[name]
            args = [a.replace('{tmp}', str(tmp_path)) for a in args]
            runs[name] = Run(name, args, dict(env, ROS_DOMAIN_ID=str(sim_domain))
                             if name == 'motion_cueing_sim' else env)
        try:
            end = time.monotonic() + 240.0
            waiting = set(runs)
            running = set(runs)
            while running and time.monotonic() < end:
                for name in sorted(running):
                    run = runs[name]
                    if run.proc.poll() is not None:
                        run.ended_at = time.monotonic()
                        running.discard(name)
                        waiting.discard(name)  # ended by itself: reported below
                    elif name in waiting and run.busy(LONG_RUNNING[name][1]):
                        run.interrupt()
                        waiting.discard(name)
                time.sleep(0.05)
            status = {name: run.finish(30.0) for name, run in runs.items()}
        finally:
            for run in runs.values():
                if run.proc.poll() is None:
                    os.killpg(run.proc.pid, signal.SIGKILL)
    problems = []
    kept = {}
    for name, run in runs.items():
        err = '\n'.join(run.err)
        text = err + '\n'.join(run.out)
        if run.sent_at is None:
            problems.append(f'{name} never got busy or ended first (status {status[name]}): '
                            f'give it longer arguments in LONG_RUNNING\n{text[-1500:]}')
            continue
        if status[name] != 130:
            problems.append(f'{name}: exit status {status[name]}, not 130\n{text[-1500:]}')
        if any(sign in text for sign in ABORT_SIGNS):
            problems.append(f'{name}: a traceback or abort\n{text[-3000:]}')
        stops = [ln for ln in run.err if re.match(rf'{name}: stopped by Ctrl-C \(SIGINT\); \S',
                                                  ln)]
        if len(stops) != 1:
            problems.append(f'{name}: {len(stops)} stop lines\n{err[-1500:]}')
        kind = LONG_RUNNING[name][2]
        if kind is not None:
            try:
                kept[name] = _check_outputs(kind, tmp_path)
            except (AssertionError, OSError, ValueError) as exc:
                problems.append(f'{name}: outputs neither complete nor absent: {exc!r}')
    partial = [str(p) for p in tmp_path.rglob('*.partial-*')]
    assert not partial, f'staging left behind: {partial}'
    assert not problems, '\n\n'.join(problems)
    took = {n: round(r.ended_at - r.sent_at, 1) for n, r in runs.items() if r.ended_at}
    print('outputs:', kept)
    print('s from Ctrl-C to exit:', took)


@pytest.mark.parametrize('signum, status', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_tool_stopped_while_committing_keeps_complete_outputs(tmp_path, signum, status):
    # The stop rule in-process: a signal during the commit is held back until the
    # outputs are in place, then reported with what was kept (no half directory).
    from motion_cueing.console import interrupt
    from motion_cueing.console.outputs import Staged

    final = tmp_path / 'out'
    final.mkdir()
    (final / 'other.txt').write_text('not ours')  # a file the tool does not write stays

    def main(argv):
        staged = Staged(final)
        for k in range(20):
            (staged.path / f'f{k}.txt').write_text(str(k))
        with interrupt.held():
            os.kill(os.getpid(), signum)  # arrives while the outputs are moved in
            time.sleep(0.05)
            staged.commit()
        interrupt.keep(f'{final} complete')
        return 0

    assert interrupt.run_cli('tool', main, []) == status
    assert sorted(p.name for p in final.iterdir()) == sorted(
        ['other.txt'] + [f'f{k}.txt' for k in range(20)])
    assert not list(tmp_path.glob('.*partial*'))


def test_a_tool_stopped_while_writing_leaves_nothing(tmp_path, capfd):
    from motion_cueing.console import interrupt
    from motion_cueing.console.outputs import Staged

    final = tmp_path / 'new' / 'out'

    def main(argv):
        with Staged(final) as staged:
            (staged.path / 'half.csv').write_text('a,b\n')
            interrupt.keep(f'nothing written to {final}')
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5.0)  # interrupted here
        return 0

    assert interrupt.run_cli('tool', main, []) == 130
    assert not final.exists() and not list(final.parent.iterdir())
    err = capfd.readouterr().err
    assert err == f'tool: stopped by Ctrl-C (SIGINT); nothing written to {final}\n'
