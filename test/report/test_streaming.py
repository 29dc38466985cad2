# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The report read in small chunks gives exactly the report read whole (issue 24)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case
from workspace_limits.compute import make_settings
from workspace_limits.io.load import load_bag
from workspace_limits.io.spill import spill_bag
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


def test_report_outputs_identical_in_chunks_and_whole(tmp_path, monkeypatch):
    from workspace_limits.report import pipeline as pipeline_module
    from workspace_limits.report import summary as summary_module

    bag, result = _full_bag(tmp_path)
    options = ReportOptions(make_settings(PARAMS), Thresholds(), figures=False)
    outputs = {}
    for name, chunk in (('whole', 10**9), ('tiny', 3), ('spilled', 3)):
        # read in chunks of 3 messages, evaluated in chunks of 5 samples; spilled to
        # disk and handed to the report in chunks of 7 samples
        monkeypatch.setattr(summary_module, 'EVAL_CHUNK', 10**9 if name == 'whole' else 5)
        monkeypatch.setattr(pipeline_module, 'CHUNK_SAMPLES',
                            10**9 if name == 'whole' else 7)
        if name == 'spilled':
            with spill_bag(bag, PARAMS.platform, chunk_messages=chunk) as source:
                build_report(source, PARAMS, options, tmp_path / name)
        else:
            recording = load_bag(bag, PARAMS.platform, chunk_messages=chunk)
            build_report(recording, PARAMS, options, tmp_path / name)
        outputs[name] = {f: (tmp_path / name / f).read_bytes()
                         for f in ('limits.csv', 'summary.json', 'perception.csv', 'report.md')}
    summary = json.loads(outputs['whole']['summary.json'])
    # summary.json: equal but for the summation order of the RMS differences
    for name in ('tiny', 'spilled'):
        _close(json.loads(outputs[name].pop('summary.json')), summary)
        assert outputs[name] == {k: v for k, v in outputs['whole'].items()
                                 if k != 'summary.json'}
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


def _close(a, b, path=''):
    """Assert nested findings equal, floats within 1e-9 relative (summation order)."""
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), path
        for k in a:
            _close(a[k], b[k], f'{path}/{k}')
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (u, v) in enumerate(zip(a, b)):
            _close(u, v, f'{path}[{i}]')
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-9, abs=0.0, nan_ok=True), path
    else:
        assert a == b, path


def _stressing_context():
    """Return a context whose near-limit, restricted, outside and tilt runs cross chunks."""
    from workspace_limits.criteria.context import EvaluationContext

    rng = np.random.default_rng(24)
    n = 3000
    t = np.arange(n) * 0.01 + 5.0 + rng.uniform(0.0, 2e-3, n)  # jittered time base
    pose = np.zeros((n, 6))
    for k in range(6):
        pose[:, k] = (0.2 + 0.05 * k) * np.sin(t * (0.3 + 0.1 * k) + k)
    pose[:, 3:5] *= 0.1  # tilts smaller than their targets
    room = 0.05 + 0.5 * (1.0 + np.sin(t[:, None] * np.arange(1, 7) * 0.7)) ** 2
    room[:, 3:5] += 0.2  # room for the tilt targets
    lower, upper = pose - room, pose + room * 0.8
    feasible = np.ones(n, dtype=bool)
    starts = np.r_[10:290:30, 910:1190:30, 2610:2990:30]  # away from the tilt holds
    for s in starts:  # 32 runs outside the stroke: more than 20 listed one by one
        feasible[s:s + 1 + s % 7] = False
    lower[~feasible] = upper[~feasible] = np.nan
    command = np.roll(pose, 9, axis=0) * 1.4
    command[:30] = np.nan  # not covered at the start
    tilt = np.zeros((n, 2))
    tilt[300:900, 0] = 0.08 * np.sin(np.linspace(0.0, np.pi, 600))
    tilt[1200:2600, 1] = -0.05
    tilt[1700:1720, 1] = -0.2  # a short peak: not sustained
    tilt[2990:, 0] = 0.1  # held to the end, too short to check
    clamped = rng.uniform(size=n) < 0.05
    return EvaluationContext(
        time_s=t, pose=pose, lower=lower, upper=upper, feasible=feasible,
        neutral_lower=np.full(6, -1.2), neutral_upper=np.full(6, 1.0),
        thresholds=Thresholds(near_limit_fraction=0.1, range_restricted_fraction=0.5),
        stroke_m=0.3, command=command, tilt_target=tilt, clamped=clamped)


def test_criteria_fed_in_chunks_give_the_findings_of_the_whole():
    from workspace_limits.criteria import run_criteria
    from workspace_limits.criteria.near_limit import NearLimit
    from workspace_limits.criteria.outside_stroke import OutsideStroke
    from workspace_limits.criteria.range_restricted import RangeRestricted
    from workspace_limits.criteria.tilt import tilt_findings, TiltSegments
    from workspace_limits.criteria.tracking import tracking_findings, TrackingStats

    ctx = _stressing_context()
    findings, _ = run_criteria(ctx)
    kinds = {f['kind'] for f in findings}
    assert {'near_limit', 'range_restricted', 'outside_stroke', 'tracking_error',
            'tilt_command_short'} <= kinds  # every accumulator is exercised
    assert sum(f['kind'] == 'outside_stroke' for f in findings) == 21  # 20 + the rest
    for size in (1, 7, 256, 1111):
        accs = (NearLimit(), RangeRestricted(), OutsideStroke(), TiltSegments(),
                TrackingStats())
        for start in range(0, ctx.n, size):
            part = ctx.rows(slice(start, start + size))
            for acc in accs:
                acc.add(part)
        near, restricted, stroke, tilt, tracking = accs
        th = ctx.thresholds
        by_kind = (tilt_findings(tilt.result(), th) + near.findings() + restricted.findings()
                   + tracking_findings(tracking.result(), th) + stroke.findings())
        order = list(dict.fromkeys(f['kind'] for f in findings))
        by_kind.sort(key=lambda f: (order.index(f['kind']), f['t_s']))
        _close(by_kind, findings, f'chunk {size}')
