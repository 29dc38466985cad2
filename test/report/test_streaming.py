# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The report read in small chunks gives exactly the report read whole (issue 24)."""

from __future__ import annotations

import json

import numpy as np

from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case
from workspace_limits.compute import make_settings
from workspace_limits.io.load import load_bag
from workspace_limits.io.writer import BagWriter, simulation_to_bag
from workspace_limits.report.pipeline import build_report, ReportOptions
from workspace_limits.report.summary import Thresholds

PARAMS = load_params(None)


def _full_bag(tmp_path):
    """Return a full recording (every node topic) of case 1B and its offline run."""
    result = run_case(PARAMS, '1B', duration_s=20.0)
    bag = simulation_to_bag(result, tmp_path / 'full', storage='sqlite3')
    return bag, result


def _odd_bag(tmp_path):
    """Return a bag whose pose stamps go backwards once, feedback with fewer samples."""
    n = 300
    poses = np.zeros((n, 6))
    poses[:, 0] = 0.3 * np.sin(np.linspace(0.0, 6.0, n))
    poses[:, 4] = 0.1 * np.sin(np.linspace(0.0, 4.0, n))
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**7
    t[150] = t[10]  # goes backwards once: dropped and counted
    w = BagWriter()
    w.add_pose('/motion/platform_pose', t, poses)
    w.add_joints('/motion/actuator_feedback', t[::3], np.zeros((t[::3].size, 6)))
    return w.write(tmp_path / 'odd')


def _compare(part, whole):
    np.testing.assert_array_equal(part.time_s, whole.time_s)
    np.testing.assert_array_equal(part.pose, whole.pose)
    assert part.skipped == whole.skipped and part.timeline == whole.timeline
    assert part.topics == whole.topics and sorted(part.signals) == sorted(whole.signals)
    for key, (t, v) in whole.signals.items():
        np.testing.assert_array_equal(part.signals[key][0], t)
        np.testing.assert_array_equal(part.signals[key][1], v)


def test_recording_read_in_chunks_equals_read_whole(tmp_path):
    for bag in (_full_bag(tmp_path)[0], _odd_bag(tmp_path)):
        whole = load_bag(bag, PARAMS.platform, chunk_messages=10**9, bulk=False)
        for chunk in (1, 7, 1000):
            part = load_bag(bag, PARAMS.platform, chunk_messages=chunk, bulk=False)
            np.testing.assert_array_equal(part.time_s, whole.time_s)
            np.testing.assert_array_equal(part.pose, whole.pose)
            assert part.skipped == whole.skipped and part.timeline == whole.timeline
            assert sorted(part.signals) == sorted(whole.signals)
            for key, (t, v) in whole.signals.items():
                np.testing.assert_array_equal(part.signals[key][0], t)
                np.testing.assert_array_equal(part.signals[key][1], v)


def test_mcap_read_in_bulk_equals_rosbags_message_by_message(tmp_path):
    result = run_case(PARAMS, '1A', duration_s=15.0)
    bags = [simulation_to_bag(result, tmp_path / 'full_mcap'), _odd_bag(tmp_path)]
    single = tmp_path / 'single.mcap'
    single.write_bytes(next(bags[0].glob('*.mcap')).read_bytes())  # a bare .mcap file
    for bag in (*bags, single):
        bulk = load_bag(bag, PARAMS.platform, bulk=True)
        _compare(bulk, load_bag(bag, PARAMS.platform, bulk=False))
        assert bulk.signals  # the optional topics came through too
    from workspace_limits.io import mcap_scan  # and the bulk reader really read them
    rows = []
    mcap_scan.read_topics(mcap_scan.storage_order(bags[0]), {'/aircraft/imu': 'Imu'},
                          lambda _topic, block, _log: rows.append(block.shape[0]))
    assert sum(rows) == result.time_s.size


def test_report_outputs_identical_in_chunks_and_whole(tmp_path):
    bag, result = _full_bag(tmp_path)
    options = ReportOptions(make_settings(PARAMS), Thresholds(), figures=False)
    outputs = {}
    for name, chunk in (('whole', 10**9), ('tiny', 3)):
        recording = load_bag(bag, PARAMS.platform, chunk_messages=chunk)
        build_report(recording, PARAMS, options, tmp_path / name)
        outputs[name] = {f: (tmp_path / name / f).read_bytes()
                         for f in ('limits.csv', 'summary.json', 'perception.csv', 'report.md')}
    assert outputs['tiny'] == outputs['whole']
    summary = json.loads(outputs['whole']['summary.json'])
    assert summary['samples_used'] == result.time_s.size
    assert summary['finding_counts']['tilt_target_not_reached'] == 1  # case 1B's diagnosis


def test_perception_csv_is_what_numpy_savetxt_writes(tmp_path):
    from types import SimpleNamespace

    from workspace_limits.report.perception import CSV_COLUMNS, write_perception_csv

    rng = np.random.default_rng(0)
    n = 20_000  # more than one block of rows
    pair = SimpleNamespace(time_s=np.arange(n) / 60.0,
                           airplane=rng.normal(size=(n, 6)) * np.logspace(-12, 5, 6),
                           simulator=rng.normal(size=(n, 6)))
    pair.airplane[5, 2], pair.simulator[7, 1], pair.simulator[8, 0] = np.nan, np.inf, -0.0
    write_perception_csv(tmp_path / 'ours.csv', pair)
    data = np.concatenate([pair.time_s[:, None], pair.airplane, pair.simulator], axis=1)
    np.savetxt(tmp_path / 'numpy.csv', data, delimiter=',', header=','.join(CSV_COLUMNS),
               comments='', fmt='%.10g')
    assert (tmp_path / 'ours.csv').read_bytes() == (tmp_path / 'numpy.csv').read_bytes()
