# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A bag spilled to disk and read back in chunks is the recording load_bag reads (issue 24)."""

from __future__ import annotations

import numpy as np
import pytest

from motion_cueing.model.kinematics import actuator_extensions
from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case
from workspace_limits.io import spill as spill_module
from workspace_limits.io.chunks import info_of, WholeSource
from workspace_limits.io.load import load_bag
from workspace_limits.io.reader import ReportInputError, StartOver
from workspace_limits.io.spill import _LogOrder, open_recording, spill_bag
from workspace_limits.io.writer import BagWriter, simulation_to_bag
from workspace_limits.running import RunningMedian

PARAMS = load_params(None)


def _same(a, b):
    np.testing.assert_array_equal(a.time_s, b.time_s)
    np.testing.assert_array_equal(a.pose, b.pose)
    assert (a.name, a.kind, a.source, a.t0_ns, a.total_samples) == \
        (b.name, b.kind, b.source, b.t0_ns, b.total_samples)
    assert a.skipped == b.skipped and a.timeline == b.timeline and a.topics == b.topics
    assert sorted(a.signals) == sorted(b.signals)
    for key, (t, v) in b.signals.items():
        np.testing.assert_array_equal(a.signals[key][0], t)
        np.testing.assert_array_equal(a.signals[key][1], v)


def _chunks_equal(spilled, whole, samples, margin_s):
    got = list(spilled.chunks(samples, margin_s))
    want = list(WholeSource(whole).chunks(samples, margin_s))
    assert len(got) == len(want)
    for a, b in zip(got, want):
        _same(a, b)
        assert a.span_s == b.span_s


def _jittered_bag(tmp_path, n=2000, seed=3):
    """Pose at jittered stamps (every step distinct), one going backwards, NaN poses, gaps."""
    rng = np.random.default_rng(seed)
    steps = (10_000_000 + rng.integers(-400_000, 400_000, n)).astype(np.int64)
    steps[700] = 90_000_000  # a gap
    steps[1500] = 120_000_000  # the largest gap
    t = 5 * 10**9 + np.cumsum(steps)
    t[900] = t[880]  # goes backwards: dropped and counted
    poses = np.zeros((n, 6))
    poses[:, 2] = 0.05 * np.sin(np.linspace(0.0, 30.0, n))
    poses[:, 5] = 0.2 * np.sin(np.linspace(0.0, 9.0, n))
    poses[[10, 11, 1200]] = np.nan
    w = BagWriter()
    w.add_pose('/motion/platform_pose', t, poses)
    w.add_joints('/motion/actuator_feedback', t[::4], np.zeros((t[::4].size, 6)))
    w.add_vector3('/motion/diagnostics/tilt_rate', t[100:1700:3],
                  rng.normal(size=(t[100:1700:3].size, 3)))
    w.add_imu('/aircraft/imu', t[::2] - 3_000_000, rng.normal(size=(t[::2].size, 3)),
              rng.normal(size=(t[::2].size, 3)))
    return w.write(tmp_path / 'jittered')


def test_spilled_bag_is_what_load_bag_reads(tmp_path):
    result = run_case(PARAMS, '1A', duration_s=12.0)
    bags = [simulation_to_bag(result, tmp_path / 'full_mcap'),
            simulation_to_bag(result, tmp_path / 'full_sqlite', storage='sqlite3'),
            _jittered_bag(tmp_path)]
    for bag in bags:
        for bulk in (True, False):
            whole = load_bag(bag, PARAMS.platform, bulk=bulk)
            for chunk_messages in (7, 20_000):
                with spill_bag(bag, PARAMS.platform, bulk=bulk,
                               chunk_messages=chunk_messages) as spilled:
                    _same(spilled.whole(), whole)
                    assert spilled.info == info_of(whole)
                    for samples in (1, 333):
                        _chunks_equal(spilled, whole, samples, 0.25)
    jittered = load_bag(bags[2], PARAMS.platform)
    assert jittered.timeline['gaps'] == 2
    assert jittered.timeline['backwards']['/motion/platform_pose'] == 1
    assert jittered.skipped['non_finite'] == 3


def test_exact_median_in_passes_when_the_steps_do_not_fit(tmp_path, monkeypatch):
    bag = _jittered_bag(tmp_path, n=3001, seed=5)
    whole = load_bag(bag, PARAMS.platform)
    monkeypatch.setattr(spill_module, 'RunningMedian',
                        lambda max_distinct=64: RunningMedian(max_distinct=min(max_distinct, 64)))
    passes = []
    blocks = spill_module._time_blocks

    def counted(*args):
        passes.append(1)
        return blocks(*args)

    monkeypatch.setattr(spill_module, '_time_blocks', counted)
    with spill_bag(bag, PARAMS.platform) as spilled:
        assert spilled.info.median_dt_s == float(np.median(np.diff(whole.time_s)))
        assert spilled.info.timeline == whole.timeline
    assert len(passes) >= 3  # histogram passes over the times, then the gaps' pass
    even = _jittered_bag(tmp_path / 'even', n=3002, seed=6)  # an even count of steps or not
    w = load_bag(even, PARAMS.platform)
    with spill_bag(even, PARAMS.platform) as spilled:
        assert spilled.info.median_dt_s == float(np.median(np.diff(w.time_s)))


def test_poses_from_extensions_and_empty_pose_topic(tmp_path):
    n = 400
    poses = np.zeros((n, 6))
    poses[:, 0] = 0.2 * np.sin(np.linspace(0.0, 8.0, n))
    poses[:, 4] = 0.08 * np.sin(np.linspace(0.0, 5.0, n))
    ext = actuator_extensions(poses, PARAMS.platform)
    ext[50] = np.nan
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**7
    w = BagWriter()
    w.add_pose('/motion/platform_pose', t[:0], poses[:0])  # the IK node did not run
    w.add_joints('/motion/actuator_feedback', t, ext)
    bag = w.write(tmp_path / 'feedback')
    whole = load_bag(bag, PARAMS.platform)
    assert whole.source == '/motion/actuator_feedback'
    with spill_bag(bag, PARAMS.platform, chunk_messages=64, bulk=False) as spilled:
        got = spilled.whole()
        # the inverse transformation restarts per block of parsed messages: same poses
        # within the solver's tolerance, the rest exactly
        np.testing.assert_allclose(got.pose, whole.pose, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(got.time_s, whole.time_s)
        assert got.skipped == whole.skipped and got.timeline == whole.timeline
        np.testing.assert_array_equal(got.signals['extensions'][1],
                                      whole.signals['extensions'][1])
    empty = BagWriter()
    empty.add_pose('/motion/platform_pose', t[:0], poses[:0])
    with pytest.raises(ReportInputError, match='has no messages'):
        spill_bag(empty.write(tmp_path / 'empty'), PARAMS.platform)


def test_log_order_restored_as_a_stable_sort_or_start_over():
    rng = np.random.default_rng(1)
    for _ in range(50):
        log = np.sort(rng.integers(0, 40, 60))
        t = np.arange(60, dtype=np.int64)
        # handed over in groups (as per chunk and message length): each group's rows in
        # order, groups of one chunk interleaved in time, chunks after one another
        cuts = np.sort(rng.choice(np.arange(1, 60), 5, replace=False))
        pieces = []
        for part in np.split(np.arange(60), cuts):
            odd = rng.random(part.size) < 0.5
            pieces += [part[odd], part[~odd]]
        order, got = _LogOrder(), []
        for idx in pieces:
            got.append(order.add(log[idx], t[idx], t[idx, None].astype(float))[0])
        rest = order.rest()
        got.append(rest[0] if rest is not None else t[:0])
        handed = np.concatenate(pieces)
        want = handed[np.argsort(log[handed], kind='stable')]
        np.testing.assert_array_equal(np.concatenate(got), want)
    order = _LogOrder()
    order.add(np.array([5, 6]), np.array([1, 2]), np.zeros((2, 1)))
    order.add(np.array([9]), np.array([3]), np.zeros((1, 1)))  # hands on 5 and 6
    with pytest.raises(StartOver):
        order.add(np.array([4]), np.array([4]), np.zeros((1, 1)))


def test_open_recording_reads_whole_when_it_must(tmp_path, monkeypatch):
    bag = _jittered_bag(tmp_path)

    def refuse(*_args, **_kwargs):
        raise StartOver('test')

    monkeypatch.setattr(spill_module, 'spill_bag', refuse)
    source = open_recording(bag, PARAMS.platform)
    assert isinstance(source, WholeSource)
    _same(source.recording, load_bag(bag, PARAMS.platform))


def test_perception_grid_from_the_files_is_that_of_the_whole(tmp_path, monkeypatch):
    from workspace_limits.report.perception import perception_grid

    rng = np.random.default_rng(8)
    n = 1500
    t = 10**9 + np.cumsum(10_000_000 + rng.integers(-300_000, 300_000, n)).astype(np.int64)
    poses = np.zeros((n, 6))
    cases = {'partial': t[300:1100:2] + 1, 'whole': t[::3] - 2_000_000,
             'one': t[500:501], 'outside': t[-1] + 10**9 + np.arange(5) * 10**7}
    monkeypatch.setattr(spill_module, 'RunningMedian',  # and through the exact passes
                        lambda max_distinct=64: RunningMedian(max_distinct=min(max_distinct, 64)))
    for name, imu_t in cases.items():
        w = BagWriter()
        w.add_pose('/motion/platform_pose', t, poses)
        imu = rng.normal(size=(imu_t.size, 3))
        if imu_t.size > 10:
            imu[[0, 1, -1]] = np.nan  # the span is that of the finite samples
        w.add_imu('/aircraft/imu', imu_t, imu, imu)
        bag = w.write(tmp_path / name)
        want = perception_grid(load_bag(bag, PARAMS.platform))
        with spill_bag(bag, PARAMS.platform) as spilled:
            got = spilled.perception_grid()
        if isinstance(want, Exception):
            assert type(got) is type(want) and str(got) == str(want), name
        else:
            assert got == want, name
            assert want.resampled
