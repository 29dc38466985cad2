# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Perception metrics and findings on signals whose answer is known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workspace_limits.criteria.perception import (best_lag, channel_metrics, correlation, cue_lags,
                                                  cue_states, false_cues, fraction_over,
                                                  missing_cues, peak_error, perception_findings,
                                                  PerceptionComparison, rms_error, spurious_cues,
                                                  tilts_perceived)

G = 9.80665
REST = np.array([0.0, 0.0, -G, 0.0, 0.0, 0.0])
TH = np.array([0.17, 0.17, 0.28, 0.0524, 0.0628, 0.0454])


def _cmp(t, airplane_cue, simulator_cue, **kw):
    return PerceptionComparison(time_s=t, airplane=airplane_cue + REST,
                                simulator=simulator_cue + REST, rest=REST, threshold=TH, **kw)


def test_rms_peak_fraction_of_a_sine():
    t = np.linspace(0.0, 10.0, 10001)
    d = 2.0 * np.sin(2 * math.pi * t)  # ten whole periods
    assert rms_error(d) == pytest.approx(2.0 / math.sqrt(2.0), rel=1e-4)
    peak, i = peak_error(d)
    assert peak == pytest.approx(2.0, rel=1e-6) and abs(d[i]) == peak
    # |2 sin| > 1 for 2/3 of the time (arcsin(1/2) = pi/6 in each half period).
    assert fraction_over(d, 1.0) == pytest.approx(2.0 / 3.0, abs=1e-3)


def test_correlation_of_known_pairs():
    t = np.linspace(0.0, 2 * math.pi, 2001)[:-1]
    assert correlation(np.sin(t), 3.0 * np.sin(t) + 1.0) == pytest.approx(1.0)
    assert correlation(np.sin(t), -np.sin(t)) == pytest.approx(-1.0)
    assert correlation(np.sin(t), np.cos(t)) == pytest.approx(0.0, abs=1e-12)
    assert math.isnan(correlation(np.zeros(10), np.arange(10.0)))


@pytest.mark.parametrize('lag_s', [0.0, 0.4, -0.25, 0.43])
def test_a_known_lag_is_recovered(lag_s):
    dt = 0.05
    t = np.arange(0.0, 60.0, dt)

    def pulse(x):
        return np.exp(-((x - 20.0) / 1.5) ** 2) - 0.6 * np.exp(-((x - 35.0) / 2.0) ** 2)

    a, s = pulse(t), pulse(t - lag_s)
    assert best_lag(a, s, dt, 2.0) == pytest.approx(lag_s, abs=0.01)


def test_metrics_per_channel_with_a_delayed_scaled_copy():
    dt = 1.0 / 15.0
    t = np.arange(0.0, 40.0, dt)
    cue = np.zeros((t.size, 6))
    cue[:, 0] = np.exp(-((t - 10.0) / 2.0) ** 2)
    sim = np.zeros_like(cue)
    sim[:, 0] = 0.5 * np.exp(-((t - 10.6) / 2.0) ** 2)
    m = channel_metrics(_cmp(t, cue, sim))
    assert m['f_x']['lag_s'] == pytest.approx(0.6, abs=0.01)
    assert m['f_x']['correlation'] > 0.9
    d = sim[:, 0] - cue[:, 0]
    assert m['f_x']['rms_error'] == pytest.approx(math.sqrt(np.mean(d ** 2)))
    assert m['f_x']['fraction_over_threshold'] == pytest.approx(np.mean(np.abs(d) > 0.17))
    assert math.isnan(m['p']['correlation']) and math.isnan(m['p']['lag_s'])
    assert m['p']['rms_error'] == 0.0


def test_false_and_missing_cues_with_their_times_and_sizes():
    dt = 0.1
    t = np.arange(0.0, 20.0, dt)
    a = np.zeros((t.size, 6))
    s = np.zeros_like(a)
    a[:, 0] = 0.5  # the airplane pilot feels 0.5 m/s^2 forward throughout
    s[:, 0] = 0.5
    wrong = (t >= 5.0) & (t < 7.0)
    s[wrong, 0] = -0.3  # opposite and above threshold: false cue 5.0 .. 6.9 s
    gone = (t >= 12.0) & (t < 15.0)
    s[gone, 0] = 0.1  # below threshold: missing cue 12.0 .. 14.9 s
    blip = (t >= 17.0) & (t < 17.1)
    s[blip, 0] = -0.3  # one sample: shorter than min_duration_s, not reported
    cmp = _cmp(t, a, s)
    (fc,) = false_cues(cmp)
    assert (fc['dof'], fc['t_s'], fc['t_end_s']) == ('f_x', pytest.approx(5.0),
                                                     pytest.approx(6.9))
    assert fc['size'] == pytest.approx(0.3) and fc['simulator_peak'] == pytest.approx(-0.3)
    (mc,) = missing_cues(cmp)
    assert (mc['t_s'], mc['t_end_s']) == (pytest.approx(12.0), pytest.approx(14.9))
    assert mc['size'] == pytest.approx(0.5)
    assert all('\n' not in f['message'] for f in (fc, mc))
    assert cue_states(a[55], s[55], TH)[0] == 'false_cue'
    assert cue_states(a[130], s[130], TH)[0] == 'missing_cue'
    assert cue_states(a[0], s[0], TH) == ['ok'] * 6


def test_tilt_perceived_only_on_roll_and_pitch():
    dt = 0.1
    t = np.arange(0.0, 10.0, dt)
    a = np.zeros((t.size, 6))
    s = np.zeros_like(a)
    felt = (t >= 2.0) & (t < 3.0)
    s[felt, 4] = 0.1  # pitch rate above 3.6 deg/s, airplane none
    s[felt, 5] = 0.1  # yaw too: not a tilt
    # All of it from the tilt coordination (the tilt rate through the canals).
    cmp = PerceptionComparison(time_s=t, airplane=a + REST, simulator=s + REST, rest=REST,
                               threshold=TH, simulator_tilt=s[:, 3:6].copy())
    found = tilts_perceived(cmp)
    assert [(f['dof'], f['t_s'], f['t_end_s']) for f in found] == [
        ('q', pytest.approx(2.0), pytest.approx(2.9))]
    assert [f['dof'] for f in spurious_cues(cmp)] == ['r']


def test_cue_lag_above_the_bound_only_when_correlated():
    dt = 1.0 / 15.0
    t = np.arange(0.0, 40.0, dt)
    a = np.zeros((t.size, 6))
    s = np.zeros_like(a)
    a[:, 0] = np.exp(-((t - 10.0) / 2.0) ** 2)
    s[:, 0] = np.exp(-((t - 10.5) / 2.0) ** 2)  # 0.5 s late
    a[:, 1] = np.exp(-((t - 10.0) / 2.0) ** 2)
    s[:, 1] = np.exp(-((t - 10.2) / 2.0) ** 2)  # 0.2 s late: within the 0.3 s bound
    found = cue_lags(_cmp(t, a, s))
    assert [f['dof'] for f in found] == ['f_x']
    assert found[0]['lag_s'] == pytest.approx(0.5, abs=0.01)
    above = t[np.abs(a[:, 0]) > TH[0]]
    assert found[0]['t_s'] == pytest.approx(above[0])
    assert found[0]['t_end_s'] == pytest.approx(above[-1])
    kinds = [f['kind'] for f in perception_findings(_cmp(t, a, s))]
    assert kinds == sorted(kinds, key=['false_cue', 'spurious_cue', 'missing_cue',
                                       'tilt_perceived', 'cue_lag'].index)


def test_no_lag_when_the_best_match_is_outside_the_search():
    dt = 0.1
    t = np.arange(0.0, 60.0, dt)
    a = np.exp(-((t - 20.0) / 1.0) ** 2)
    assert math.isnan(best_lag(a, np.exp(-((t - 25.0) / 1.0) ** 2), dt, 2.0))


# ----------------------------------------------------- findings on the right thing

@pytest.mark.parametrize('noise', [0.0, 1e-6, -1e-6])
def test_a_cue_the_airplane_pilot_does_not_feel_is_reported_whatever_the_noise(noise):
    """Simulator -0.8 m/s^2 of surge felt, the airplane pilot feels nothing (+-1e-6)."""
    dt = 0.1
    t = np.arange(0.0, 10.0, dt)
    a = np.zeros((t.size, 6))
    a[:, 0] = noise
    s = np.zeros_like(a)
    s[20:40, 0] = -0.8
    found = perception_findings(_cmp(t, a, s))
    assert [(f['kind'], f['dof'], f['t_s'], f['t_end_s']) for f in found] == [
        ('spurious_cue', 'f_x', pytest.approx(2.0), pytest.approx(3.9))]
    assert found[0]['size'] == pytest.approx(0.8)
    assert cue_states(a[30], s[30], TH)[0] == 'spurious_cue'


def _rotation_case(tilt):
    """Pitch rate felt in the cab 2 .. 3 s (0.1 rad/s), the airplane pilot feels none."""
    dt = 0.1
    t = np.arange(0.0, 10.0, dt)
    a = np.zeros((t.size, 6))
    s = np.zeros_like(a)
    s[20:30, 4] = 0.1
    cmp = PerceptionComparison(time_s=t, airplane=a + REST, simulator=s + REST, rest=REST,
                               threshold=TH, simulator_tilt=tilt)
    return t, cmp


def test_tilt_perceived_only_when_the_rotation_comes_from_the_tilt_coordination():
    t, _ = _rotation_case(None)
    tilt = np.zeros((t.size, 3))
    tilt[20:30, 1] = 0.1  # the canals' answer to the tilt rate alone: the whole rotation
    _, cmp = _rotation_case(tilt)
    assert [(f['kind'], f['dof'], f['t_s']) for f in perception_findings(cmp)] == [
        ('tilt_perceived', 'q', pytest.approx(2.0))]
    assert cue_states(cmp.airplane_cue[25], cmp.simulator_cue[25], TH, tilt[25])[4] == \
        'tilt_perceived'
    # The rotational high-pass washing back: no tilt rate, the same felt rotation.
    _, cmp = _rotation_case(np.zeros((t.size, 3)))
    assert [(f['kind'], f['dof']) for f in perception_findings(cmp)] == [('spurious_cue', 'q')]
    # A tilt below threshold, or of the other sign, does not explain the felt rotation.
    for value in (0.05, -0.1):
        tilt = np.zeros((t.size, 3))
        tilt[20:30, 1] = value
        _, cmp = _rotation_case(tilt)
        assert [f['kind'] for f in perception_findings(cmp)] == ['spurious_cue']
    # Without the washout's tilt state nothing says it is a tilt.
    _, cmp = _rotation_case(None)
    assert [f['kind'] for f in perception_findings(cmp)] == ['spurious_cue']


def test_a_long_cue_lag_is_reported_although_the_zero_lag_correlation_is_low():
    dt = 1.0 / 15.0
    t = np.arange(0.0, 40.0, dt)
    a = np.zeros((t.size, 6))
    s = np.zeros_like(a)
    a[:, 0] = np.exp(-((t - 10.0) / 0.55) ** 2)
    s[:, 0] = np.exp(-((t - 11.0) / 0.55) ** 2)  # 1.0 s late
    m = channel_metrics(_cmp(t, a, s))['f_x']
    assert m['correlation'] < 0.2  # the old gate (zero-lag correlation >= 0.5) hid it
    assert m['lag_s'] == pytest.approx(1.0, abs=0.01)
    assert m['lag_correlation'] == pytest.approx(1.0, abs=1e-3)
    (found,) = cue_lags(_cmp(t, a, s))
    assert found['dof'] == 'f_x' and found['lag_s'] == pytest.approx(1.0, abs=0.01)
    assert found['correlation'] == pytest.approx(m['lag_correlation'])
    # Uncorrelated even at the best lag: no finding.
    rng = np.random.default_rng(3)
    s[:, 0] = 0.3 * rng.normal(size=t.size)
    assert channel_metrics(_cmp(t, a, s))['f_x']['lag_correlation'] < 0.5 or \
        not cue_lags(_cmp(t, a, s))


# ------------------------------------------------------------- at the thresholds

EPS = 1e-6
LEVELS = (('below', 1.0 - EPS), ('at', 1.0), ('above', 1.0 + EPS))


@pytest.mark.parametrize('k', range(6))
@pytest.mark.parametrize('level, factor', LEVELS)
def test_the_airplane_pilot_feels_a_cue_only_strictly_above_its_threshold(k, level, factor):
    a = np.zeros(6)
    a[k] = TH[k] * factor
    expected = 'missing_cue' if level == 'above' else 'ok'
    assert cue_states(a, np.zeros(6), TH)[k] == expected
    assert cue_states(-a, np.zeros(6), TH)[k] == expected
    # The simulator pilot at the same level feels it too: no missing cue.
    assert cue_states(a, a, TH)[k] == 'ok'


@pytest.mark.parametrize('k', range(6))
@pytest.mark.parametrize('level, factor', LEVELS)
def test_the_simulator_pilot_feels_a_cue_only_strictly_above_its_threshold(k, level, factor):
    s = np.zeros(6)
    s[k] = -TH[k] * factor
    tilt = np.zeros(3)
    tilt[k - 3 if k >= 3 else 0] = s[k] if k in (3, 4) else 0.0
    expected = 'spurious_cue' if level == 'above' else 'ok'
    assert cue_states(np.zeros(6), s, TH)[k] == expected
    assert cue_states(np.zeros(6), s, TH, np.zeros(3))[k] == expected
    if k in (3, 4):  # explained by the tilt coordination: its own kind
        assert cue_states(np.zeros(6), s, TH, tilt)[k] == (
            'tilt_perceived' if level == 'above' else 'ok')
    # Against an airplane cue felt the other way: a false cue only above the threshold.
    a = np.zeros(6)
    a[k] = 2.0 * TH[k]
    assert cue_states(a, s, TH)[k] == ('false_cue' if level == 'above' else 'missing_cue')


@pytest.mark.parametrize('k', range(6))
def test_findings_start_at_the_first_sample_above_the_threshold_for_both_pilots(k):
    """Runs in the findings begin exactly where a cue first exceeds its threshold."""
    dt = 0.05
    t = np.arange(0.0, 4.0, dt)
    ramp = np.clip((t - 1.0) / 2.0, 0.0, 1.0) * 2.0 * TH[k]  # 0 -> 2 th over 1 .. 3 s
    first = int(np.flatnonzero(ramp > TH[k])[0])
    a = np.zeros((t.size, 6))
    a[:, k] = ramp
    (found,) = missing_cues(_cmp(t, a, np.zeros_like(a)))
    assert found['dof'] == ['f_x', 'f_y', 'f_z', 'p', 'q', 'r'][k]
    assert found['t_s'] == pytest.approx(t[first])
    kinds = [f['kind'] for f in perception_findings(_cmp(t, np.zeros_like(a), -a))]
    assert kinds == ['spurious_cue']
    (sp,) = [f for f in perception_findings(_cmp(t, np.zeros_like(a), -a))]
    assert sp['t_s'] == pytest.approx(t[first])


def _split_rotation(tilt_samples):
    """Felt q for 0.3 s (dt 0.05, six samples), the first ``tilt_samples`` from the tilt.

    The airplane pilot feels nothing; the felt run is 0.3 s, longer than min_duration_s
    (0.2 s), while either part alone may be shorter. Seen in the 737 V1 cut's p at 29.1 s:
    0.17 s explained by the tilt coordination, then 0.10 s of wash-back, no finding at all.
    """
    dt = 0.05
    t = np.arange(0.0, 5.0, dt)
    a = np.zeros((t.size, 6))
    s = np.zeros_like(a)
    s[40:46, 4] = 0.1
    tilt = np.zeros((t.size, 3))
    tilt[40:40 + tilt_samples, 1] = 0.1
    return PerceptionComparison(time_s=t, airplane=a + REST, simulator=s + REST, rest=REST,
                                threshold=TH, simulator_tilt=tilt)


@pytest.mark.parametrize('tilt_samples, kind', [(3, 'tilt_perceived'), (2, 'tilt_perceived'),
                                                (1, 'spurious_cue'), (5, 'tilt_perceived')])
def test_a_felt_run_split_between_tilt_and_wash_back_is_one_finding(tilt_samples, kind):
    # The kind is decided by the run's first min_duration_s (four samples here): the
    # tilt coordination explaining at least half of them makes it tilt_perceived.
    cmp = _split_rotation(tilt_samples)
    found = perception_findings(cmp)
    assert [(f['kind'], f['dof'], f['t_s'], f['duration_s']) for f in found] == [
        (kind, 'q', pytest.approx(2.0), pytest.approx(0.3))]


def test_a_lag_just_over_the_bound_does_not_read_as_equal_to_it():
    dt = 0.01
    t = np.arange(0.0, 30.0, dt)
    a = np.zeros((t.size, 6))
    a[:, 0] = np.exp(-((t - 10.0) / 1.0) ** 2)
    s = np.zeros_like(a)
    s[:, 0] = np.exp(-((t - 10.0 - 0.303) / 1.0) ** 2)
    (f,) = cue_lags(_cmp(t, a, s))
    assert f['lag_s'] == pytest.approx(0.303, abs=0.002)
    assert 'by 0.30 s (bound 0.30 s' not in f['message']
    assert f'by {f["lag_s"]:.3f} s (bound 0.300 s' in f['message']
