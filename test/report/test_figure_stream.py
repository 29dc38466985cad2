# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The report's figures and animation fed chunk by chunk (issue 24, the memory goal).

What the figures draw, fed in chunks of 1, 3, 7, 256 and 1000 pose rows, is the same
for every chunking and equals a brute-force min/max per bucket of consecutive
samples of the whole arrays (so every series' global extreme is drawn, in its
bucket); the display low-pass of the limits equals ``compute.low_pass`` of the whole
at those points; each raw signal sample is fed once; the running accumulators equal
the whole-array values; what is held after the last chunk does not grow with the
recording. Every figure file is written for a bag-like recording, a pose CSV-like
one and a static pose; the animation keeps today's frames.
"""

from __future__ import annotations

import tracemalloc
import warnings

import numpy as np
from PIL import Image
import pytest

from motion_cueing.model.params import load_params
from workspace_limits.compute import compute_limits, low_pass, make_settings, TrajectoryLimits
from workspace_limits.io.chunks import WholeSource
from workspace_limits.io.load import Recording, static_pose
from workspace_limits.report.animation import AnimationFrames, frame_indices
from workspace_limits.report.figures import (all_figures, ENVELOPE_COLUMNS, FigureSet,
                                             POSE_SERIES, SIGNAL_COLUMNS)

PARAMS = load_params(None)
SETTINGS = make_settings(PARAMS)
TAU_S = 0.5
NEUTRAL_LOWER = np.array([-0.6, -0.5, -0.4, -0.3, -0.3, -0.5])
NEUTRAL_UPPER = np.array([0.6, 0.5, 0.3, 0.3, 0.3, 0.5])
WIDTHS = {'pose_command': 6, 'tilt_target': 2, 'tilt_rate': 2, 'extensions': 6,
          'extensions_command': 6, 'imu': 6, 'centroid_specific_force': 3,
          'scaled_input': 6, 'platform_acceleration': 3}


def _synthetic(n, *, seed=0, kind='bag', signals=True):
    """Return (recording, limits): uneven pose times, spikes, infeasible rows, signals.

    The signals have their own time axes, from 1 s before the first pose sample to
    1 s after the last (inside the chunks' 2 s margin, so every sample is fed).
    """
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.005, 0.015, n - 1))])
    pose = 0.1 * np.sin(np.outer(t, [0.3, 0.5, 0.7, 1.1, 1.3, 1.7])) + rng.normal(0, 0.01, (n, 6))
    for k in range(6):  # one isolated spike each way per DOF
        pose[rng.integers(n), k] += 0.2
        pose[rng.integers(n), k] -= 0.2
    lower = -0.5 + 0.1 * np.sin(np.outer(t, [0.2, 0.4, 0.6, 0.8, 1.0, 1.2])) + pose
    upper = 0.5 + 0.1 * np.cos(np.outer(t, [0.2, 0.4, 0.6, 0.8, 1.0, 1.2])) + pose
    feasible = np.ones(n, dtype=bool)
    feasible[n // 3:n // 3 + 40] = False  # outside the stroke: NaN limits, the filter restarts
    lower[~feasible] = np.nan
    upper[~feasible] = np.nan
    rec = Recording(name='synthetic', kind=kind, source='test', time_s=t, pose=pose,
                    total_samples=n)
    if signals:
        for i, (key, width) in enumerate(WIDTHS.items()):
            step = 0.004 + 0.003 * i
            ts = np.arange(-1.0, t[-1] + 1.0, step)
            vs = (np.sin(np.outer(ts, np.arange(1, width + 1) * 0.37))
                  + rng.normal(0, 0.1, (ts.size, width)))
            vs[rng.integers(ts.size), rng.integers(width)] = 5.0 + i
            vs[rng.integers(ts.size), rng.integers(width)] = -5.0 - i
            rec.signals[key] = (ts, vs)
    return rec, TrajectoryLimits(lower, upper, feasible, NEUTRAL_LOWER, NEUTRAL_UPPER, SETTINGS)


def _feed(rec, limits, chunk_samples, collector):
    row = 0
    for chunk in WholeSource(rec).chunks(chunk_samples):
        rows = slice(row, row + chunk.samples_used)
        collector.add(chunk, TrajectoryLimits(limits.lower[rows], limits.upper[rows],
                                              limits.feasible[rows], limits.neutral_lower,
                                              limits.neutral_upper, limits.settings))
        row = rows.stop
    return collector


def _figure_set(rec, limits, chunk_samples):
    figs = FigureSet(WholeSource(rec).info, NEUTRAL_LOWER, NEUTRAL_UPPER, SETTINGS,
                     filter_tau_s=TAU_S, stroke_m=PARAMS.platform.stroke_m,
                     usable_stroke_m=PARAMS.platform.usable_stroke_m, near_limit_fraction=0.1,
                     gravity_mps2=PARAMS.gravity_mps2)
    return _feed(rec, limits, chunk_samples, figs)


def _whole_series(rec, limits):
    """Return {name: (t, v)} of the undecimated series, computed on the whole arrays."""
    t, pose, lo, up = rec.time_s, rec.pose, limits.lower, limits.upper
    lim = np.concatenate([lo, up], axis=1)
    filtered = low_pass(t, lim, TAU_S)
    neutral = NEUTRAL_UPPER - NEUTRAL_LOWER
    head = np.fmin(pose - lo, up - pose) / neutral
    values = [pose, lo, up, filtered[:, :6], filtered[:, 6:], (up - lo) / neutral * 100.0,
              head * 100.0]
    out = {name: (t, v) for name, v in zip(POSE_SERIES, values)}
    for key, (ts, vs) in rec.signals.items():
        if key in SIGNAL_COLUMNS:
            out[key] = (ts, vs[:, :SIGNAL_COLUMNS[key]])
    return out


def _buckets(t, v, size):
    """Brute force: min and max of each run of ``size`` samples from the first, at its centre."""
    if size == 1:
        return t, v
    n, width = v.shape
    nb = -(-n // size)
    padded = np.concatenate([v, np.full((nb * size - n, width), np.nan)]).reshape(nb, size, width)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)  # an all-NaN bucket: NaN
        lo, hi = np.nanmin(padded, axis=1), np.nanmax(padded, axis=1)
    first = np.arange(nb) * size
    centre = 0.5 * (t[first] + t[np.minimum(first + size - 1, n - 1)])
    out = np.empty((2 * nb, width))
    out[0::2], out[1::2] = lo, hi
    return np.repeat(centre, 2), out


def _sizes(figs):
    sizes = {name: figs.pose_envelope.size for name in POSE_SERIES}
    sizes.update({key: env.size for key, env in figs.signals.envelopes.items()})
    return sizes


@pytest.fixture(scope='module')
def long_recording():
    return _synthetic(20_000, seed=1)


@pytest.mark.parametrize('chunk_samples', [3, 7, 256, 1000])
def test_series_are_the_buckets_of_the_whole_for_any_chunking(long_recording, chunk_samples):
    rec, limits = long_recording
    figs = _figure_set(rec, limits, chunk_samples)
    series, sizes = figs.series(), _sizes(figs)
    whole = _whole_series(rec, limits)
    assert sorted(series) == sorted(whole)  # tilt_rate is not plotted, so not kept
    for name, (t, v) in whole.items():
        size = sizes[name]
        assert size > 1 and ENVELOPE_COLUMNS <= -(-t.size // size) <= 2 * ENVELOPE_COLUMNS
        te, ve = series[name]
        bt, bv = _buckets(t, v, size)
        np.testing.assert_array_equal(te, bt, err_msg=name)
        np.testing.assert_array_equal(ve, bv, err_msg=name)  # incl. the low-pass, exactly
        # Every column's global extreme is drawn, at most a bucket away from where it is.
        span = size * np.max(np.diff(t))
        for k in range(v.shape[1]):
            for pick, arg in ((np.nanmax, np.nanargmax), (np.nanmin, np.nanargmin)):
                assert pick(ve[:, k]) == pick(v[:, k])
                assert abs(te[arg(ve[:, k])] - t[arg(v[:, k])]) <= span, (name, k)
    for key, env in figs.signals.envelopes.items():
        assert env.n == rec.signals[key][0].size  # each raw sample fed exactly once
    neutral = NEUTRAL_UPPER - NEUTRAL_LOWER
    assert figs.max_available_pct == np.nanmax((limits.upper - limits.lower) / neutral * 100.0,
                                               initial=0.0)
    assert figs.rows == rec.samples_used


def test_short_recordings_are_drawn_sample_by_sample_in_chunks_of_one():
    rec, limits = _synthetic(1200, seed=2)
    figs = _figure_set(rec, limits, 1)
    series, sizes = figs.series(), _sizes(figs)
    assert figs.pose_envelope.size == 1  # 1200 pose samples: drawn as they are
    for name, (t, v) in _whole_series(rec, limits).items():
        bt, bv = _buckets(t, v, sizes[name])  # the signals have their own lengths
        np.testing.assert_array_equal(series[name][0], bt, err_msg=name)
        np.testing.assert_array_equal(series[name][1], bv, err_msg=name)
    # ... and past 2 columns of samples, in buckets of two, the same in chunks of one.
    rec, limits = _synthetic(2 * ENVELOPE_COLUMNS + 1001, seed=3)
    figs = _figure_set(rec, limits, 1)
    one, big, sizes = figs.series(), _figure_set(rec, limits, 4096).series(), _sizes(figs)
    assert figs.pose_envelope.size == 2
    for name, whole in _whole_series(rec, limits).items():
        np.testing.assert_array_equal(one[name][1], big[name][1], err_msg=name)
        np.testing.assert_array_equal(one[name][1], _buckets(*whole, sizes[name])[1],
                                      err_msg=name)


def test_what_is_held_does_not_grow_with_the_recording():
    held = []
    for n in (60_000, 240_000):
        rec, limits = _synthetic(n, seed=4)
        tracemalloc.start()
        figs = _figure_set(rec, limits, 32768)
        held.append(tracemalloc.get_traced_memory()[0])
        tracemalloc.stop()
        assert figs.series()['pose'][0].size <= 4 * ENVELOPE_COLUMNS
    assert held[1] < 10e6 and abs(held[1] - held[0]) < 0.05 * held[0], held


def _png_size(path):
    with Image.open(path) as img:
        return img.size


def test_every_figure_file_of_a_bag_a_pose_csv_and_a_static_pose(tmp_path):
    kw = dict(filter_tau_s=TAU_S, stroke_m=PARAMS.platform.stroke_m,
              usable_stroke_m=PARAMS.platform.usable_stroke_m, near_limit_fraction=0.1,
              gravity_mps2=PARAMS.gravity_mps2)
    bag, _ = _synthetic(700, seed=5)
    csv, _ = _synthetic(700, seed=6, kind='poses_csv', signals=False)
    cases = {'bag': (bag, ['trajectory_limits', 'workspace_use', 'command_vs_achieved',
                           'actuator_extensions', 'inputs']),
             'csv': (csv, ['trajectory_limits', 'workspace_use']),
             'pose': (static_pose([0.1, -0.05, -0.1, 0.05, 0.0, 0.1]), ['trajectory_limits'])}
    for name, (rec, keys) in cases.items():
        rec.pose[:, :3] *= 0.5  # inside the stroke: real limits
        limits = compute_limits(rec, PARAMS, SETTINGS)
        out = tmp_path / name
        out.mkdir()
        written = all_figures(rec, limits, out, **kw)
        assert list(written) == keys, name
        assert sorted(p.name for p in out.iterdir()) == sorted(f'{k}.png' for k in keys)
        for file in written.values():
            assert min(_png_size(out / file)) >= 400
        if name == 'pose':  # the static pose's figure: its one row is held
            figs = _figure_set(rec, limits, 1)
            pose, lower, upper, feasible = figs.static_row
            np.testing.assert_array_equal(lower, limits.lower[0])
            assert feasible and figs.series()['pose'][0].size == 0


def _latest_brute(ts, vs, t):
    before = [j for j in range(ts.size) if ts[j] <= t]
    return vs[before[-1]] if before else None


@pytest.mark.parametrize('chunk_samples', [7, 1000])
def test_animation_keeps_the_frames_of_the_whole(chunk_samples):
    rec, limits = _synthetic(4000, seed=7)
    ts, vs = rec.signals['pose_command']
    keep = ts >= rec.time_s[700]  # the first frames have no command yet
    rec.signals['pose_command'] = (ts[keep][::5], vs[keep][::5])
    info = WholeSource(rec).info
    frames = _feed(rec, limits, chunk_samples,
                   AnimationFrames(info, NEUTRAL_LOWER, NEUTRAL_UPPER, max_frames=37))
    picked = frame_indices(rec.samples_used, 37)
    assert picked.size == 37 and frames.rows == rec.samples_used
    np.testing.assert_array_equal(frames.time_s, rec.time_s[picked])
    np.testing.assert_array_equal(frames.pose, rec.pose[picked])
    np.testing.assert_array_equal(frames.lower, limits.lower[picked])
    np.testing.assert_array_equal(frames.upper, limits.upper[picked])
    cs, cv = rec.signals['pose_command']
    for j, k in enumerate(picked):
        expected = _latest_brute(cs, cv, rec.time_s[k])
        if expected is None:
            assert frames.command[j] is None
        else:
            np.testing.assert_array_equal(frames.command[j], expected)
    assert any(c is None for c in frames.command) and any(c is not None for c in frames.command)
