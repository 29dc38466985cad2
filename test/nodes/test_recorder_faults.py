# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""bag_recorder under faults, as real processes with real signals.

SIGKILL before the first message, mid-run and right after a flush (mcap and
sqlite3): the recovered bag holds every message received up to one flush period
before the kill, stamps intact, readable by rosbags and by the report. A full disk
(a tiny tmpfs in a private mount namespace): reported once, what was written is
kept, exit status 1. Ctrl-C with messages flowing: a prompt, complete stop with the
counts per topic; a second Ctrl-C exits at once, the flushed part stays readable.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from nodes_harness import spin_for, spin_until
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from motion_cueing.nodes import common, msgs
from workspace_limits.io.recovery import recover, unfinished_reason, write_recovered

BIN = os.path.dirname(sys.executable)
FLUSH_S = 0.5
#: Scheduling slack of this shared 2-core VM (stalls of up to ~200 ms) on top of the
#: flush period in the loss bound.
SLACK_S = 0.5
RATE_HZ = 100.0
#: UDP only: other test runs on this machine remove /dev/shm/fastrtps_* files they
#: did not create, which silently breaks the shared-memory transport of live processes.
TRANSPORT = {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
TOPICS = ['aircraft/imu', 'motion/actuator_feedback']


def recorder(out: Path, storage: str, env: dict, *, flush_s: float = FLUSH_S,
             prefix: tuple[str, ...] = (), namespace: str = '') -> subprocess.Popen:
    ns = ['-r', f'__ns:={namespace}'] if namespace else []
    return subprocess.Popen(
        [*prefix, os.path.join(BIN, 'bag_recorder'), str(out), '--storage', storage,
         '--topics', *TOPICS, '--ros-args', '-p', f'flush_period_s:={flush_s}', *ns],
        env=dict(env, **TRANSPORT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)  # its own process group: the wrapper shell and the recorder


def kill_group(p: subprocess.Popen) -> None:
    """SIGKILL a recorder's process group (also under the unshare wrapper)."""
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait()


class Talker:
    """Publish aircraft/imu and motion/actuator_feedback sample k with stamp k ms."""

    def __init__(self, domain: int) -> None:
        self.ctx = rclpy.Context()
        saved = {k: os.environ.get(k) for k in TRANSPORT}
        os.environ.update(TRANSPORT)  # read when the participant is created
        try:
            rclpy.init(context=self.ctx, domain_id=domain)
            self.node = Node('fault_talker', context=self.ctx)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        self.imu = self.node.create_publisher(Imu, common.IMU_TOPIC, common.stream_qos())
        self.fb = self.node.create_publisher(JointState, common.ACTUATOR_FEEDBACK_TOPIC,
                                             common.stream_qos())
        self.ex = common.make_executor(self.ctx)
        self.ex.add_node(self.node)
        self.sent_at: list[float] = []  # monotonic time of each sample

    def wait_for(self, n: int, procs: list[subprocess.Popen]) -> None:
        def ready() -> bool:
            assert all(p.poll() is None for p in procs), [p.communicate() for p in procs]
            return (self.imu.get_subscription_count() >= n
                    and self.fb.get_subscription_count() >= n)
        assert spin_until(self.ex, ready, 90.0)
        spin_for(self.ex, 1.0)  # the readers match the writer too (not seen from here)

    def send(self) -> None:
        k = len(self.sent_at)
        t = 10**9 + k * 10**6
        self.imu.publish(msgs.imu_msg(t, [0.1 * np.sin(k / 10), 0.0, -9.81], [0.0, 0.0, 0.0]))
        self.fb.publish(msgs.joint_state_msg(t, msgs.ACTUATOR_NAMES,
                                             -0.146 + 0.01 * np.sin(k / 20 + np.arange(6))))
        self.sent_at.append(time.monotonic())

    def run(self, until: callable, max_s: float) -> None:
        """Send at RATE_HZ until ``until()`` (checked after every sample) or max_s."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < max_s and not until():
            self.send()
            end = t0 + len(self.sent_at) / RATE_HZ
            while time.monotonic() < end:
                self.ex.spin_once(timeout_sec=max(0.0, end - time.monotonic()))

    def sent_before(self, t: float) -> int:
        return sum(1 for s in self.sent_at if s <= t)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def check_recovered(bag: Path, tmp: Path, through: int, *, namespace: str = '') -> int:
    """Recover ``bag``: both topics hold the samples k0..k-1 in order, stamps intact.

    No sample is missing after the first one recorded (k0: under load a reader can
    match the writer after the writer matched it, and samples before that never
    reach it: volatile QoS), and every sample before ``through`` is in (k >= through).
    Returns the number of samples recovered per topic.
    """
    from rosbags.highlevel import AnyReader

    fixed = write_recovered(recover(bag), tmp / (bag.name + '_fixed'))
    stamps: dict[str, list[int]] = {}
    with AnyReader([fixed]) as reader:
        assert {c.topic for c in reader.connections} == {f'{namespace}/{t}' for t in TOPICS}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamps.setdefault(conn.topic, []).append(
                msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
    for topic in TOPICS:
        got = stamps.get(f'{namespace}/{topic}', [])
        k0 = (got[0] - 10**9) // 10**6 if got else 0
        assert got == [10**9 + (k0 + k) * 10**6 for k in range(len(got))], topic
        assert k0 + len(got) >= through, (topic, k0, len(got), through)
    return len(stamps.get(f'{namespace}/aircraft/imu', []))


def test_sigkill_at_any_moment_loses_at_most_one_flush_period(tmp_path, ros_env, ros_domain):
    # Killed before the first message: recorders of topics that nobody publishes
    # (a namespace of their own), with their subscriptions set up.
    talker = Talker(ros_domain)  # first: the recorders join its graph
    procs = {(s, m): recorder(tmp_path / f'{s}_{m}', s, ros_env,
                              namespace='/early' if m == 'before_first' else '')
             for s in ('mcap', 'sqlite3') for m in ('before_first', 'mid_run', 'after_flush')}
    killed_at: dict[tuple[str, str], float] = {}

    def kill(key: tuple[str, str]) -> None:
        procs[key].send_signal(signal.SIGKILL)
        killed_at[key] = time.monotonic()

    try:
        talker.wait_for(4, list(procs.values()))
        assert spin_until(talker.ex, lambda: all(
            talker.node.count_subscribers(f'/early/{t}') >= 2 for t in TOPICS), 60.0)
        for s in ('mcap', 'sqlite3'):
            kill((s, 'before_first'))
        t_start = time.monotonic()
        files = {s: tmp_path / f'{s}_after_flush' / (f'{s}_after_flush.'
                                                     + ('mcap' if s == 'mcap' else 'db3'))
                 for s in ('mcap', 'sqlite3')}
        last = {s: os.stat(f).st_mtime_ns for s, f in files.items()}

        def step() -> bool:
            now = time.monotonic()
            if now - t_start > 1.6:
                for s in ('mcap', 'sqlite3'):
                    if (s, 'mid_run') not in killed_at:
                        kill((s, 'mid_run'))
            for s, f in files.items():
                if (s, 'after_flush') in killed_at or now - t_start < 1.1:
                    continue
                mtime = os.stat(f).st_mtime_ns
                if mtime != last[s]:  # the file just changed: a flush
                    kill((s, 'after_flush'))
                last[s] = mtime
            return len(killed_at) == len(procs)

        talker.run(step, 6.0)
        for p in procs.values():
            p.wait(timeout=30)
            assert p.returncode == -signal.SIGKILL
    finally:
        for p in procs.values():
            kill_group(p)
        talker.close()
    for (s, m), t_kill in killed_at.items():
        bag = tmp_path / f'{s}_{m}'
        assert not (bag / 'metadata.yaml').exists() and unfinished_reason(bag)
        bound = talker.sent_before(t_kill - FLUSH_S - SLACK_S)
        n = check_recovered(bag, tmp_path, bound,
                            namespace='/early' if m == 'before_first' else '')
        assert n <= talker.sent_before(t_kill)
        if m == 'before_first':
            assert n == 0
        print(f'{s} {m}: {n} samples recovered, {talker.sent_before(t_kill)} sent before '
              f'the kill, {bound} before kill - flush period - slack')
    # The report reads a recovered (unfinished) bag directly.
    res = subprocess.run([os.path.join(BIN, 'workspace_limits_report'),
                          str(tmp_path / 'sqlite3_mid_run'), '--out', str(tmp_path / 'rep'),
                          '--no-figures', '--quiet'], env=ros_env, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert 'unfinished bag' in res.stderr and (tmp_path / 'rep' / 'summary.json').is_file()


def _can_mount_tmpfs() -> bool:
    if shutil.which('unshare') is None or os.geteuid() != 0:
        return False
    res = subprocess.run(['unshare', '-m', 'sh', '-c', 'mount -t tmpfs -o size=64k none /mnt'],
                         capture_output=True, timeout=30)
    return res.returncode == 0


@pytest.mark.skipif(not _can_mount_tmpfs(), reason='no private tmpfs (needs root, unshare)')
def test_full_disk_is_reported_once_and_the_written_part_kept(tmp_path, ros_env, ros_domain):
    talker = Talker(ros_domain)  # first: the recorders join its graph
    procs = {}
    for storage in ('mcap', 'sqlite3'):
        mnt = tmp_path / f'mnt_{storage}'
        mnt.mkdir()
        # A 96 kB filesystem of its own (private mount namespace); the bag is copied
        # out after the recorder exits, and the recorder's status is passed on.
        script = (f'mount -t tmpfs -o size=96k none {mnt} && "$@"; rc=$?; '
                  f'cp -r {mnt}/bag {tmp_path}/{storage}; exit $rc')
        procs[storage] = recorder(mnt / 'bag', storage, ros_env, flush_s=0.2,
                                  prefix=('unshare', '-m', 'sh', '-c', script, 'sh'))
    try:
        talker.wait_for(2, list(procs.values()))
        talker.run(lambda: all(p.poll() is not None for p in procs.values()), 15.0)
        for p in procs.values():
            if p.poll() is None:  # the disk did not fill: let the assertions say so
                os.killpg(p.pid, signal.SIGINT)
        outs = {s: p.communicate(timeout=30) for s, p in procs.items()}
    finally:
        for p in procs.values():
            kill_group(p)
        talker.close()
    for storage, p in procs.items():
        err = outs[storage][1]
        assert p.returncode == 1, err
        lines = [ln for ln in err.splitlines() if 'error' in ln.lower()]
        assert len(lines) == 1 and 'cannot write' in lines[0], err
        kept = int(lines[0].split('kept the ')[1].split()[0])
        # The flushed messages count both topics; each topic holds its samples in order.
        n = check_recovered(tmp_path / storage, tmp_path, 0)
        assert n >= kept // 2 - 1 and 0 < n < len(talker.sent_at)
        print(f'{storage}: disk full after {len(talker.sent_at)} samples; {kept} messages '
              f'reported kept, {n} samples per topic recovered')


def test_ctrl_c_stops_promptly_and_a_second_one_at_once(tmp_path, ros_env, ros_domain):
    talker = Talker(ros_domain)  # first: the recorders join its graph
    procs = {'once': recorder(tmp_path / 'once', 'mcap', ros_env),
             'twice': recorder(tmp_path / 'twice', 'sqlite3', ros_env)}
    stopped: dict[str, float] = {}
    try:
        talker.wait_for(2, list(procs.values()))
        t0 = time.monotonic()
        state = {'sent': None}

        def step() -> bool:
            now = time.monotonic()
            if state['sent'] is None and now - t0 > 1.5:
                state['sent'] = now
                procs['once'].send_signal(signal.SIGINT)
                procs['twice'].send_signal(signal.SIGINT)
            elif state['sent'] is not None and 'second' not in stopped \
                    and now - state['sent'] > 0.1:
                procs['twice'].send_signal(signal.SIGINT)
                stopped['second'] = now
            for name, p in procs.items():
                if name not in stopped and p.poll() is not None:
                    stopped[name] = now
            return all(n in stopped for n in procs)

        talker.run(step, 10.0)  # messages keep flowing until both have exited
        outs = {n: p.communicate(timeout=30) for n, p in procs.items()}
    finally:
        for p in procs.values():
            kill_group(p)
        talker.close()
    # Measured stop times (the goal, 1 s, is checked loosely: this VM stalls processes).
    took = {n: stopped[n] - state['sent'] for n in procs}
    print('stop after the first SIGINT:', took)
    assert took['once'] < 3.0
    assert procs['once'].returncode == 130, outs['once'][1]  # Ctrl-C: bag complete
    assert 'bag_recorder: stopped by Ctrl-C (SIGINT); the bag ' in outs['once'][1]
    assert procs['twice'].returncode == 130, outs['twice'][1]
    # One Ctrl-C: a complete bag, and the printed counts are what is in it.
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / 'once']) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    err = outs['once'][1]
    for topic, n in counts.items():
        assert f'  {topic}: {n}' in err, err
    assert sum(counts.values()) <= 2 * talker.sent_before(state['sent'] + took['once'])
    assert min(counts.values()) >= talker.sent_before(state['sent'] - 0.2) - 1
    # Two: exited at once; what was flushed is readable.
    assert 'exiting at once' in outs['twice'][1]
    check_recovered(tmp_path / 'twice', tmp_path,
                    talker.sent_before(state['sent'] - FLUSH_S - SLACK_S))
    assert unfinished_reason(tmp_path / 'twice')
