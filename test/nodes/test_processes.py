# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Console scripts as real processes: --help, unknown parameters, signals, a dying node.

Processes are started in parallel where they are independent (the machine is slow).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time

from nodes_harness import read_bag, stamp_ns
import numpy as np

from conftest import console_scripts, NODE_SCRIPTS, VENV_BIN

ABORT_SIGNS = ('Traceback', 'terminate called', 'Fatal Python error', 'Aborted',
               'error_already_set')


class Proc:
    """A process whose stderr is collected line by line in a thread."""

    def __init__(self, args, env, **kwargs):
        self.proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, **kwargs)
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip('\n'))

    def wait_for(self, predicate, timeout_s):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for line in list(self.lines):
                if predicate(line):
                    return line
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        return None

    def finish(self, timeout_s=60.0):
        self.proc.wait(timeout=timeout_s)
        self._thread.join(timeout=5.0)
        return self.proc.returncode, '\n'.join(self.lines)


def test_every_console_script_answers_help(ros_env):
    scripts = console_scripts()
    assert set(NODE_SCRIPTS) <= set(scripts)
    procs = {name: subprocess.Popen([os.path.join(VENV_BIN, name), '--help'], env=ros_env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name in scripts}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, (name, err)
        assert 'usage:' in out, name
        assert not any(sign in out + err for sign in ABORT_SIGNS), (name, err)
        if name in NODE_SCRIPTS:
            for section in ('subscribes:', 'publishes:', 'parameters of this node'):
                assert section in out, (name, section)
            assert 'qos_depth' in out and 'rate_hz' in out, name
    # Topics and parameters really come from the node's code.
    out = subprocess.run([os.path.join(VENV_BIN, 'cueing_node'), '--help'], env=ros_env,
                         capture_output=True, text=True, timeout=60).stdout
    assert 'aircraft/imu (Imu)' in out and 'motion/actuator_command (JointState)' in out
    assert 'settle_velocity_max_mps (default 0.5)' in out


def test_every_node_rejects_unknown_parameters(ros_env, tmp_path):
    params = tmp_path / 'typo.yaml'
    params.write_text('/**:\n  ros__parameters:\n    scaling.slope_reducton: [0.7, 0.7, 0.7, '
                      '0.7, 0.7, 0.7]\n')
    runs = {name: Proc([os.path.join(VENV_BIN, name), '--ros-args', '-p', 'rate_hx:=60.0'],
                       ros_env) for name in NODE_SCRIPTS}
    runs['file'] = Proc([os.path.join(VENV_BIN, 'cueing_node'), '--ros-args', '--params-file',
                         str(params)], ros_env)
    for name, run in runs.items():
        status, err = run.finish(120)
        assert status == 2, (name, err)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1, (name, err)
        if name == 'file':
            assert "'scaling.slope_reducton'" in lines[0]
            assert "did you mean 'scaling.slope_reduction'" in lines[0]
        else:
            assert "'rate_hx'" in lines[0] and "did you mean 'rate_hz'" in lines[0], lines[0]
            assert lines[0].startswith(name)


def test_a_parameter_of_the_wrong_type_says_what_to_write(ros_env, tmp_path):
    # rclpy's own words ("Trying to set parameter 'rate_hz' to '15' of type 'INTEGER',
    # expecting type 'DOUBLE'") become one line saying what to write, exit 2.
    params = tmp_path / 'int.yaml'
    params.write_text('/**:\n  ros__parameters:\n    rate_hz: 15\n')
    exe = os.path.join(VENV_BIN, 'cueing_node')
    runs = {'p': Proc([exe, '--ros-args', '-p', 'rate_hz:=15'], ros_env),
            'file': Proc([exe, '--ros-args', '--params-file', str(params)], ros_env),
            'list': Proc([exe, '--ros-args', '-p', 'scaling.scale:=[1,1,1,1,1,1]'], ros_env),
            'own': Proc([os.path.join(VENV_BIN, 'flight_signal_node'), '--ros-args', '-p',
                         'time_scale:=3'], ros_env)}
    expected = {'p': 'cueing_node: error: parameter rate_hz is a double: write 15.0 '
                     '(15 is an integer)',
                'file': 'cueing_node: error: parameter rate_hz is a double: write 15.0 '
                        '(15 is an integer)',
                'list': 'cueing_node: error: parameter scaling.scale is a list of doubles: '
                        'write [1.0,1.0,1.0,1.0,1.0,1.0] ([1, 1, 1, 1, 1, 1] is a list of '
                        'integers)',
                'own': 'flight_signal_node: error: parameter time_scale is a double: write '
                       '3.0 (3 is an integer)'}
    for name, run in runs.items():
        status, err = run.finish(120)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert status == 2 and lines == [expected[name]], (name, err)


def test_parameter_type_errors_name_the_value_to_write():
    from rclpy.exceptions import InvalidParameterTypeException
    from rclpy.parameter import Parameter

    from motion_cueing.nodes.common import parameter_type_error

    def line(name, value, expected):
        exc = InvalidParameterTypeException(Parameter(name, value=value), expected.name)
        return parameter_type_error(name, exc)

    assert line('qos_depth', 5.0, Parameter.Type.INTEGER) == (
        'parameter qos_depth is an integer: write 5 (5.0 is a double)')
    assert line('qos_depth', 5.5, Parameter.Type.INTEGER) == (
        'parameter qos_depth is an integer: write an integer (5.5 is a double)')
    assert line('publish_diagnostics', 1, Parameter.Type.BOOL) == (
        'parameter publish_diagnostics is a bool: write true or false (1 is an integer)')
    assert line('scenario', 5, Parameter.Type.STRING).startswith(
        "parameter scenario is a string: write it in quotes: -p \"scenario:='5'\"")


def test_recorder_and_player_reject_unknown_parameters(ros_env, tmp_path):
    rec = Proc([os.path.join(VENV_BIN, 'bag_recorder'), str(tmp_path / 'bag'), '--ros-args',
                '-p', 'flush_perod_s:=0.5'], ros_env)
    status, err = rec.finish(120)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert status == 2 and len(lines) == 1, err
    assert lines[0].startswith('bag_recorder: error:') and "'flush_perod_s'" in lines[0]
    assert "did you mean 'flush_period_s'" in lines[0]
    assert not (tmp_path / 'bag').exists() or not any((tmp_path / 'bag').rglob('*.mcap'))


def _handlers_installed(pid, timeout_s):
    """Wait until process ``pid`` catches SIGTERM (the script's first line has run).

    Before that the interpreter itself is starting (site, the ROS wheels' restart):
    no program can handle a signal there.
    """
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            with open(f'/proc/{pid}/status', encoding='ascii') as f:
                caught = next(int(ln.split()[1], 16) for ln in f if ln.startswith('SigCgt'))
        except (OSError, StopIteration):
            return False
        if caught & (1 << (signal.SIGTERM - 1)):
            return True
        time.sleep(0.005)
    return False


def test_nodes_stop_on_sigint_and_sigterm_starting_spinning_and_stopping(ros_env):
    # The stop rule (docs/nodes.md): Ctrl-C one line and 130, SIGTERM 0 and no line.
    exe = os.path.join(VENV_BIN, 'cueing_node')
    cases = {'starting': (signal.SIGINT, 'early'), 'spinning': (signal.SIGINT, 'up'),
             'sigterm': (signal.SIGTERM, 'up'), 'stopping': (signal.SIGINT, 'twice'),
             'limits': (signal.SIGTERM, 'early')}
    runs = {}
    for name, (_sig, _when) in cases.items():
        script = exe if name != 'limits' else os.path.join(VENV_BIN, 'workspace_limits_node')
        runs[name] = Proc([script], ros_env)
    for name, (sig, when) in cases.items():
        if when == 'early':  # importing rclpy or constructing (the numba warm-up)
            assert _handlers_installed(runs[name].proc.pid, 30.0)
            runs[name].proc.send_signal(sig)
    for name, (sig, when) in cases.items():
        if when != 'early':
            assert runs[name].wait_for(lambda ln: '(pid ' in ln and 'subscribes' in ln, 90.0)
    time.sleep(0.5)
    for name, (sig, when) in cases.items():
        if when == 'up':
            runs[name].proc.send_signal(sig)
        elif when == 'twice':  # a second signal while it shuts down
            runs[name].proc.send_signal(sig)
            time.sleep(0.05)
            runs[name].proc.send_signal(sig)
    for name, run in runs.items():
        status, err = run.finish(60)
        sig = cases[name][0]
        assert status == (130 if sig == signal.SIGINT else 0), (name, err)
        assert not any(sign in err for sign in ABORT_SIGNS), (name, err)
        stops = [ln for ln in err.splitlines() if ': stopped by ' in ln]
        if sig == signal.SIGINT:
            assert len(stops) == 1 and 'stopped by Ctrl-C (SIGINT); ' in stops[0], (name, err)
        else:
            assert not stops, (name, err)
    up = runs['spinning'].lines
    start = [ln for ln in up if ln.startswith('cueing_node (pid')]
    assert len(start) == 1 and 'aircraft/imu' in start[0] and 'rate_hz 30.0' in start[0]


def _sim(env, out, duration_s=40):
    return Proc([os.path.join(VENV_BIN, 'motion_cueing_sim'), '--case', '1A', '--duration-s',
                 str(duration_s), '--out', str(out), '--processes'], env,
                start_new_session=True)  # its own process group, as in a terminal


def _started(run, name):
    line = run.wait_for(lambda ln: ln.startswith(f'{name} (pid '), 120.0)
    assert line is not None, '\n'.join(run.lines)
    return int(line.split('(pid ')[1].split(')')[0])


def _orphans(before):
    from motion_cueing.nodes.sim import _shm_group, _shm_in_use, shm_files

    used = _shm_in_use()
    # A participant's own segment (fastrtps_<16 hex>, with its _el lock) is removed
    # by a clean exit and left by a killed process; port files (fastrtps_port*) stay
    # after clean exits too and are shared by the domain.
    return [p for p in shm_files() - before if _shm_group(p) not in used
            and re.fullmatch(r'fastrtps_[0-9a-f]{16}(_el)?', os.path.basename(p))]


class LimitsCounter:
    """Count motion/workspace_limits messages on a domain (the loop is running)."""

    def __init__(self, domain):
        import rclpy
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        from motion_cueing.nodes.common import make_executor, stream_qos

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node('test_limits_counter', context=self.context)
        self.count = 0
        self.node.create_subscription(JointState, 'motion/workspace_limits', self._on,
                                      stream_qos())
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)

    def _on(self, msg):
        self.count += 1

    def spin_once(self):
        self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def test_sim_processes_ctrl_c_and_a_killed_node(ros_env, ros_domain, tmp_path):
    from domain_coordinator import domain_id

    from motion_cueing.nodes.sim import shm_files

    before = shm_files()
    with domain_id() as second_domain:
        env2 = dict(ros_env, ROS_DOMAIN_ID=str(second_domain))
        counters = [LimitsCounter(ros_domain), LimitsCounter(second_domain)]
        try:
            interrupted = _sim(ros_env, tmp_path / 'ctrl_c')
            killed = _sim(env2, tmp_path / 'killed')
            victim = _started(killed, 'platform_sim_node')
            end = time.monotonic() + 120.0
            pending = [0, 1]
            while pending and time.monotonic() < end:  # 2 s of the loop running
                for c in counters:
                    c.spin_once()
                if 0 in pending and counters[0].count >= 30:
                    os.killpg(interrupted.proc.pid, signal.SIGINT)  # Ctrl-C in a terminal
                    pending.remove(0)
                if 1 in pending and counters[1].count >= 30:
                    os.kill(victim, signal.SIGKILL)
                    pending.remove(1)
            assert not pending, ([c.count for c in counters], '\n'.join(
                interrupted.lines), '\n'.join(killed.lines))
            status_i, err_i = interrupted.finish(120)
            status_k, err_k = killed.finish(120)
        finally:
            for c in counters:
                c.close()
    # Ctrl-C: every node ends cleanly (the runner reports any that does not).
    assert status_i == 130, err_i
    assert not any(sign in err_i for sign in ABORT_SIGNS), err_i
    assert 'warning' not in err_i, err_i
    assert err_i.splitlines()[-1].startswith('motion_cueing_sim: stopped by Ctrl-C (SIGINT); '
                                             'the bag ')
    bag = read_bag(tmp_path / 'ctrl_c')
    assert len(bag.get('/aircraft/imu', [])) > 10, {k: len(v) for k, v in bag.items()}
    # SIGKILL of one node: one line naming it, a non-zero status, the bag closed.
    assert status_k == 1, err_k
    errors = [ln for ln in err_k.splitlines() if 'motion_cueing_sim' in ln
              and 'every node connected' not in ln]  # not the progress line
    assert len(errors) == 1, err_k
    assert f'platform_sim_node (pid {victim}) was killed by SIGKILL' in errors[0]
    assert not any(sign in err_k for sign in ABORT_SIGNS), err_k
    bag = read_bag(tmp_path / 'killed')
    imu = [stamp_ns(m) for _, m in bag['/aircraft/imu']]
    cmd = [stamp_ns(m) for _, m in bag['/motion/actuator_command']]
    fb = [stamp_ns(m) for _, m in bag['/motion/actuator_feedback']]
    assert len(imu) > 10
    # Complete up to the end: the input without a hole, a command for every input,
    # feedback up to the kill.
    np.testing.assert_allclose(np.diff(imu), 1e9 / 15.0, atol=1.0)
    assert cmd == imu
    assert 0 < len(fb) < len(imu) and fb == imu[:len(fb)]
    # The runner removed what its killed child left in /dev/shm.
    assert _orphans(before) == []
