# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The report's perception computed row by row equals the whole-record computation.

The expectation is :func:`perceived_pair` on the whole record (the report's code); the
incremental rows are fed sample by sample, each signal as it would arrive, and must
give the same numbers for every airplane source (eq. 2-9 with the differentiated rates,
the recorded angular acceleration, the recorded pilot force), with the tilt rate, for
poses that start before the airplane's signals and a yaw through +-pi.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from motion_cueing.model.params import load_params
from motion_cueing.perception.incremental import IncrementalPerception, ROW_WIDTH
from motion_cueing.perception.vestibular import perceived_pair

PARAMS = load_params()
P = PARAMS.perception
G = PARAMS.gravity_mps2
RATE_HZ = 30.0


def _record(n=600, yaw_offset=0.0):
    t = np.arange(n) / RATE_HZ
    pose = np.stack([0.3 * np.sin(0.4 * t), 0.1 * np.sin(0.9 * t + 1.0), -0.05 * t / t[-1],
                     0.08 * np.sin(0.7 * t), 0.12 * (1 - np.cos(0.5 * t)),
                     yaw_offset + 0.4 * np.sin(0.3 * t)], axis=1)
    pose[:, 5] = np.angle(np.exp(1j * pose[:, 5]))  # wrapped into (-pi, pi]
    imu = np.stack([1.5 * np.sin(0.6 * t), 0.4 * np.cos(1.1 * t), -G + 0.5 * np.sin(2.0 * t),
                    0.05 * np.sin(1.3 * t), 0.08 * np.sin(0.8 * t), 0.02 * np.cos(0.5 * t)],
                   axis=1)
    pilot = imu[:, 0:3] + np.stack([0.1 * np.sin(3.0 * t), 0.0 * t, 0.05 * np.cos(t)], axis=1)
    acc = np.stack([0.065 * np.cos(1.3 * t), 0.064 * np.cos(0.8 * t),
                    -0.01 * np.sin(0.5 * t)], axis=1)
    tilt = np.stack([0.02 * np.sin(0.7 * t), 0.06 * np.sin(0.5 * t)], axis=1)
    return t, pose, imu, pilot, acc, tilt


def _incremental(t_pose, pose, signals, *, batch=1):
    inc = IncrementalPerception(P, gravity_mps2=G, lever_arm_m=PARAMS.input.lever_arm_m)
    adders = {'imu': inc.add_imu, 'pilot': inc.add_pilot_force,
              'acc': inc.add_angular_acceleration, 'tilt': inc.add_tilt_rate}
    stream = [(ts, 0, name, v) for name, (tt, vv) in signals.items()
              for ts, v in zip(tt, vv)]
    stream += [(ts, 1, 'pose', v) for ts, v in zip(t_pose, pose)]
    stream.sort(key=lambda e: (e[0], e[1]))
    times, rows, seen = [], [], 0
    for ts, is_pose, name, v in stream:
        if is_pose:
            inc.add_pose(int(round(ts * 1e9)), ts, v)
            seen += 1
            if seen % batch == 0:  # as a monitor would: every few poses
                _, tt, rr = inc.rows(ts)
                times.append(tt)
                rows.append(rr)
        else:
            adders[name](ts, v)
    _, tt, rr = inc.rows(math.inf, final=True)
    times.append(tt)
    rows.append(rr)
    return np.concatenate(times), np.concatenate(rows), inc


@pytest.mark.parametrize('source', ['eq_2_9', 'angular_acceleration', 'pilot_force'])
def test_rows_equal_the_whole_record_for_every_airplane_source(source):
    t, pose, imu, pilot, acc, tilt = _record()
    signals = {'imu': (t, imu), 'tilt': (t, tilt)}
    kw = {}
    if source == 'angular_acceleration':
        signals['acc'] = (t, acc)
        kw['angular_acceleration'] = (t, acc)
    if source == 'pilot_force':
        signals['pilot'] = (t, pilot)
        kw['pilot_specific_force'] = (t, pilot)
    pair = perceived_pair(t, pose, t, imu, p=P, lever_arm_m=PARAMS.input.lever_arm_m,
                          gravity_mps2=G, tilt_rate=(t, tilt), **kw)
    times, rows, inc = _incremental(t, pose, signals, batch=3)
    assert rows.shape == (t.size, ROW_WIDTH)
    np.testing.assert_array_equal(times, pair.time_s)
    np.testing.assert_allclose(rows[:, 0:6], pair.airplane, rtol=0, atol=1e-11)
    np.testing.assert_allclose(rows[:, 6:12], pair.simulator, rtol=0, atol=1e-11)
    np.testing.assert_allclose(rows[:, 12:15], pair.simulator_tilt, rtol=0, atol=1e-11)
    assert inc.sources == {'pilot': source == 'pilot_force',
                           'angular_acceleration': source == 'angular_acceleration',
                           'tilt': True}


def test_poses_before_the_airplane_signals_and_a_yaw_through_pi_without_tilt_rate():
    t, pose, imu, _, _, _ = _record(yaw_offset=math.pi - 0.2)
    assert np.max(np.abs(np.diff(pose[:, 5]))) > math.pi  # the stored yaw jumps
    late = t >= 1.0  # the airplane's signals start 1 s after the poses
    pair = perceived_pair(t, pose, t[late], imu[late], p=P,
                          lever_arm_m=PARAMS.input.lever_arm_m, gravity_mps2=G)
    times, rows, inc = _incremental(t, pose, {'imu': (t[late], imu[late])})
    np.testing.assert_array_equal(times, pair.time_s)
    assert times[0] == pytest.approx(1.0)
    np.testing.assert_allclose(rows[:, 0:12], np.concatenate([pair.airplane, pair.simulator],
                                                             axis=1), rtol=0, atol=1e-11)
    assert np.all(np.isnan(rows[:, 12:15])) and pair.simulator_tilt is None
    assert inc.sources['tilt'] is False


def test_a_row_waits_for_half_a_differentiation_window_and_for_the_signals():
    t, pose, imu, _, _, _ = _record(n=60)
    inc = IncrementalPerception(P, gravity_mps2=G, lever_arm_m=PARAMS.input.lever_arm_m)
    for k in range(20):
        inc.add_imu(t[k], imu[k])
        inc.add_pose(int(round(t[k] * 1e9)), t[k], pose[k])
    # window 0.3 s at 30 Hz: 9 samples, so row k needs pose k + 4
    _, times, _ = inc.rows(t[19])
    assert times[-1] == pytest.approx(t[15])
    _, times, _ = inc.rows(t[19])
    assert times.size == 0  # nothing new
    # The other signals have only reached t[17]: rows up to there, no further.
    for k in range(20, 30):
        inc.add_imu(t[k], imu[k])
        inc.add_pose(int(round(t[k] * 1e9)), t[k], pose[k])
    _, times, _ = inc.rows(t[17])
    assert times[0] == pytest.approx(t[16]) and times[-1] == pytest.approx(t[17])
