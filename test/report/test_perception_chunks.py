# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The perception section fed chunk by chunk against the whole-array computation.

The reference is :func:`add_perception_whole`: ``perceived_pair``, ``comparison_of``,
``channel_metrics``, ``perception_findings`` over the whole recording at once. The
chunked :class:`PerceptionSection` must add the same summary entries and write the same
``perception.csv`` (within 1e-9 relative, 1e-12 absolute) for chunks of 3, 7, 256 and
1000 poses, on recordings built to put every stage's state across chunk borders.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case
from motion_cueing.perception.chunked import (grid_basis, grid_basis_of_steps, PARTIAL_SPAN)
from motion_cueing.perception.vestibular import uniform_grid
from workspace_limits.criteria.perception import PERCEPTION_FINDING_KINDS
from workspace_limits.io.chunks import WholeSource
from workspace_limits.io.load import load_bag, Recording
from workspace_limits.io.writer import simulation_to_bag
from workspace_limits.report.perception import (add_perception, add_perception_whole,
                                                perception_grid, PerceptionSection)

PARAMS = load_params()
G = PARAMS.gravity_mps2
RATE_HZ = 60.0
CHUNKS = (3, 7, 256, 1000)


def _recording(*, duration_s=50.0, jitter=False, pilot_force=False, angular_acceleration=False,
               tilt=True, partial=False, nan_rows=False, gap=False, seed=3) -> Recording:
    """Poses and aircraft signals that give every finding kind, in runs across borders.

    f_x: the cab's surge is the airplane's 0.5 s late; f_y: opposite signs
    (false cues, more than ten runs); f_z: airplane bursts the cab does not follow
    (missing cues); p: the cab rolls while the airplane does not, the tilt rate covers
    part of it (tilt perceived and spurious cues); q: the airplane pitches, the cab
    hardly (missing); yaw swings through +-pi (the unwrap), 0.5 s after the airplane's
    (cue lag).
    """
    rng = np.random.default_rng(seed)
    n = int(duration_s * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    if jitter:
        t = t + rng.uniform(-0.3, 0.3, n) / RATE_HZ
    if gap:  # 3.5 s without poses after row 1197 = 57 x 21: a border of chunks of 3, 7
        t = np.concatenate([t[:1197], t[1197 + 210:]])
        n = t.size
    pose = np.zeros((n, 6))
    pose[:, 0] = 0.25 * np.sin(2.0 * (t - 0.5))
    pose[:, 1] = -0.15 * np.sin(1.7 * t)
    pose[:, 3] = 0.15 * np.sin(0.8 * t)
    pose[:, 4] = 0.02 * np.sin(0.5 * t)
    pose[:, 5] = np.angle(np.exp(1j * (3.3 * np.sin(0.08 * t) + 0.1 * np.sin(1.5 * t))))
    lo, hi = (1.3, duration_s - 2.1) if partial else (-0.5, duration_s + 0.5)
    it = np.arange(lo, hi, 0.01)
    imu = np.zeros((it.size, 6))
    imu[:, 0] = -1.0 * np.sin(2.0 * it)
    imu[:, 1] = -0.6 * np.sin(1.7 * it)
    imu[:, 2] = -G + 0.8 * (np.sin(0.9 * it) > 0.5)
    imu[:, 4] = 0.1 * np.sin(1.3 * it)
    imu[:, 5] = 0.264 * np.cos(0.08 * (it + 0.5)) + 0.15 * np.cos(1.5 * (it + 0.5))
    signals = {'imu': (it, imu)}
    if pilot_force:
        signals['pilot_specific_force'] = (it, imu[:, 0:3] + 0.05 * np.cos(it)[:, None])
    if nan_rows:  # left out of the aircraft samples, interpolated across
        imu[1500:1503, 2] = np.nan
    if angular_acceleration:
        acc = np.zeros((it.size, 3))
        acc[:, 1] = 0.13 * np.cos(1.3 * it)
        acc[:, 2] = (-0.264 * 0.08 * np.sin(0.08 * (it + 0.5))
                     - 0.225 * np.sin(1.5 * (it + 0.5)))
        signals['angular_acceleration'] = (it, acc)
    if tilt:
        gate = (np.sin(0.2 * t) > -0.3).astype(float)
        signals['tilt_rate'] = (t, np.stack([0.12 * np.cos(0.8 * t) * gate, np.zeros(n)], 1))
    return Recording(name='synthetic', kind='bag', source='motion/platform_pose', time_s=t,
                     pose=pose, t0_ns=0, total_samples=n, skipped={}, topics={},
                     signals=signals, timeline={}, span_s=(-math.inf, math.inf))


def _close(got, want, path='summary'):
    """Assert equal structure, numbers within 1e-9 relative / 1e-12 absolute."""
    if isinstance(want, dict):
        assert list(got) == list(want), path
        for key in want:
            _close(got[key], want[key], f'{path}.{key}')
    elif isinstance(want, list):
        assert len(got) == len(want), (path, len(got), len(want))
        for i, (a, b) in enumerate(zip(got, want)):
            _close(a, b, f'{path}[{i}]')
    elif isinstance(want, float) and not isinstance(got, bool):
        assert isinstance(got, float), (path, got, want)
        assert abs(got - want) <= 1e-9 * abs(want) + 1e-12, (path, got, want)
    else:
        assert got == want, (path, got, want)


def _csv(path):
    lines = path.read_text().splitlines()
    return lines[0], np.loadtxt(lines[1:], delimiter=',', ndmin=2)


def _reference(rec, out):
    out.mkdir(parents=True)
    summary = {'findings': [], 'finding_counts': {}}
    add_perception_whole(rec, PARAMS, out, summary, figures=False)
    return summary


def _chunked(rec, out, samples, grid='arrays'):
    out.mkdir(parents=True)
    summary = {'findings': [], 'finding_counts': {}}
    source = WholeSource(rec)
    section = PerceptionSection(source.info, PARAMS, out, figures=False,
                                grid=perception_grid(rec) if grid == 'arrays' else None)
    for chunk in source.chunks(samples=samples):
        section.add(chunk)
    section.finish(summary)
    return summary


def _assert_same(rec, tmp_path, grid='arrays', chunks=CHUNKS):
    want = _reference(rec, tmp_path / 'whole')
    header, data = _csv(tmp_path / 'whole' / 'perception.csv')
    for k in chunks:
        got = _chunked(rec, tmp_path / f'chunks_{k}', k, grid)
        _close(got, want)
        got_header, got_data = _csv(tmp_path / f'chunks_{k}' / 'perception.csv')
        assert got_header == header
        assert got_data.shape == data.shape
        np.testing.assert_allclose(got_data, data, rtol=1e-9, atol=1e-12)
        assert not (tmp_path / f'chunks_{k}' / 'perception.csv.partial').exists()
    return want


@pytest.mark.parametrize('jitter, pilot_force, angular_acceleration, tilt, partial, gap', [
    (True, False, False, True, True, False),  # resampled, rates differentiated, imu inside
    (False, True, False, True, True, False),  # recorded pilot force
    (False, False, True, False, False, False),  # recorded angular acceleration, no tilt
    (True, True, False, False, False, True),  # a gap in the poses
])
def test_chunks_give_the_whole_arrays_summary_and_csv(tmp_path, jitter, pilot_force,
                                                      angular_acceleration, tilt, partial,
                                                      gap):
    rec = _recording(jitter=jitter, pilot_force=pilot_force,
                     angular_acceleration=angular_acceleration, tilt=tilt, partial=partial,
                     nan_rows=jitter, gap=gap)
    want = _assert_same(rec, tmp_path)
    details = want['perception_details']
    assert details['resampled'] == jitter
    assert (details['tilt_source'] is not None) == tilt
    counts = want['finding_counts']
    # The recording exercises what it is built for (else the equality proves little).
    for kind in ('false_cue', 'missing_cue', 'cue_lag'):
        assert counts[kind] >= 1, kind
    assert counts['tilt_perceived' if tilt else 'spurious_cue'] >= 1
    assert any('runs' in f for f in want['findings']), 'a channel with more than ten runs'
    assert want['perception']['r']['lag_s'] == pytest.approx(0.5, abs=0.05)


def test_the_grid_from_the_steps_is_uniform_grids(tmp_path):
    for jitter in (False, True):
        rec = _recording(jitter=jitter, duration_s=20.0)
        info = WholeSource(rec).info
        basis = grid_basis_of_steps(info.first_time_s, info.last_time_s, info.median_dt_s,
                                    info.min_dt_s, info.max_dt_s)
        grid, resampled = uniform_grid(rec.time_s)
        assert basis.resampled == resampled == jitter
        from_arrays = grid_basis(rec.time_s, *rec.signals['imu'])
        assert (from_arrays.resampled, from_arrays.first_s, from_arrays.last_s) == (
            basis.resampled, basis.first_s, basis.last_s)
        if resampled:
            assert basis.dt_s == from_arrays.dt_s == float(np.median(np.diff(rec.time_s)))
            n = int(np.floor((basis.last_s - basis.first_s) / basis.dt_s + 1e-9)) + 1
            np.testing.assert_array_equal(basis.first_s + basis.dt_s * np.arange(n), grid)


def test_without_the_grid_the_steps_suffice_where_they_decide_it(tmp_path):
    # Aircraft over every pose on a jittered base; or over part on an even one: exact.
    _assert_same(_recording(jitter=True, duration_s=25.0), tmp_path / 'a', grid=None,
                 chunks=(7, 1000))
    _assert_same(_recording(partial=True, duration_s=25.0), tmp_path / 'b', grid=None,
                 chunks=(7, 1000))
    # Over part of a jittered base: the median of the covered steps is unknown: said so.
    rec = _recording(jitter=True, partial=True, duration_s=25.0)
    got = _chunked(rec, tmp_path / 'c', 256, grid=None)
    assert got['perception_skipped'] == PARTIAL_SPAN
    assert 'perception' not in got
    assert not any((tmp_path / 'c').iterdir())


def test_errors_are_the_whole_arrays_errors_and_leave_no_csv(tmp_path):
    rec = _recording(duration_s=10.0)
    it, imu = rec.signals['imu']
    late = Recording(**{**rec.__dict__, 'signals': {'imu': (it + 100.0, imu)}})
    bad = imu.copy()
    bad[:] = np.nan
    bad[:1] = 0.0
    none = Recording(**{**rec.__dict__, 'signals': {'imu': (it, bad)}})
    inf = imu.copy()
    inf[400, 4] = np.inf  # a single aircraft sample: left out; a recorded force: kept
    force = Recording(**{**rec.__dict__, 'signals': {'imu': (it, imu),
                                                     'pilot_specific_force': (it, inf[:, 3:6])}})
    for i, case in enumerate((late, none, force)):
        want = _reference(case, tmp_path / f'w{i}')
        for k in (7, 1000):
            out = tmp_path / f'c{i}_{k}'
            got = _chunked(case, out, k)
            assert got == want and 'perception_skipped' in got
            assert not any(out.iterdir())


def test_a_simulated_recording_reads_the_same_in_chunks(tmp_path):
    result = run_case(PARAMS, '1A', duration_s=30.0)
    bag = simulation_to_bag(result, tmp_path / 'case_1A')
    rec = load_bag(bag, PARAMS.platform)
    assert 'imu' in rec.signals
    want = _assert_same(rec, tmp_path, chunks=(3, 256))
    assert set(want['finding_counts']) >= set(PERCEPTION_FINDING_KINDS)
    assert want['perception_details']['samples'] >= 400
    assert want['finding_counts']['tilt_perceived'] >= 1


def test_add_perception_is_the_chunked_section(tmp_path):
    rec = _recording(jitter=True, duration_s=20.0)
    want = _reference(rec, tmp_path / 'whole')
    (tmp_path / 'one').mkdir()
    got = {'findings': [], 'finding_counts': {}}
    assert add_perception(rec, PARAMS, tmp_path / 'one', got, figures=True) == {
        'perception': 'perception.png'}
    _close(got, want)
    assert (tmp_path / 'one' / 'perception.png').stat().st_size > 10_000
