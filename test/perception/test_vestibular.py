# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Vestibular models, pose differentiation and the two pilots, against closed forms.

Every expectation is written out here from the transfer functions' partial fractions,
analytic trajectories or rigid-body kinematics, not taken from the module under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from motion_cueing.model.params import load_params
from motion_cueing.perception.vestibular import (airplane_pilot_signals, canal_tf,
                                                 CausalDifferentiator, differentiate,
                                                 filter_uniform, frequency_response, otolith_tf,
                                                 perceive, perceived_pair, simulator_pilot_signals,
                                                 uniform_grid, VestibularFilter)
from workspace_limits.criteria.perception import PerceptionComparison, tilts_perceived

PARAMS = load_params()
P = PARAMS.perception
G = PARAMS.gravity_mps2
K, TA, TL, TS = 0.4, 13.2, 5.33, 0.66  # otolith defaults (T&C 2005)
CANAL = ((5.73, 0.005, 80.0),) * 3  # roll, pitch, yaw defaults (T&C 2005)
# The Reid & Nahon (Zacharias) set, the documented option.
CANAL_REID_NAHON = ((6.1, 0.1, 30.0), (5.3, 0.1, 30.0), (10.2, 0.1, 30.0))


def otolith_step(t):
    """Return the unit step response of K (ta s + 1)/((tl s + 1)(ts s + 1)) (partial fractions)."""
    return K * (1.0 + (TA - TL) / (TL - TS) * np.exp(-t / TL)
                + (TA - TS) / (TS - TL) * np.exp(-t / TS))


def canal_step(t, tl, ts, ta):
    """Return the unit step response of tl ta s^2/((tl s+1)(ts s+1)(ta s+1)) (residues).

    Y(s) = tl ta s / (tl ts ta prod(s - p_i)) = s / (ts prod(s - p_i)), p_i = -1/tau_i.
    """
    poles = [-1.0 / tl, -1.0 / ts, -1.0 / ta]
    y = np.zeros_like(t)
    for i, p in enumerate(poles):
        others = np.prod([p - q for j, q in enumerate(poles) if j != i])
        y += p / (ts * others) * np.exp(p * t)
    return y


def canal_ramp_hold(t, t_ramp, tl, ts, ta):
    """Response to the ramp-and-hold input of the canal model, integrated in closed form.

    The unit step response is sum_i c_i e^(p_i t); its integral (the unit-slope ramp
    response) is sum_i c_i (e^(p_i t) - 1) / p_i, exact however fast a pole is.
    """
    poles = [-1.0 / tl, -1.0 / ts, -1.0 / ta]

    def ramp(x):
        y = np.zeros_like(x)
        for i, p in enumerate(poles):
            others = np.prod([p - q for j, q in enumerate(poles) if j != i])
            y += p / (ts * others) * np.expm1(p * x) / p
        return y
    return (ramp(t) - ramp(np.maximum(t - t_ramp, 0.0))) / t_ramp


def ramp_hold_response(step_fn, t, t_ramp):
    """Response to u = t / t_ramp for t < t_ramp, 1 after, from a step response.

    The ramp response is the integral of the step response (numerically exact here:
    closed-form step responses integrated on a fine grid with the trapezoid rule).
    """
    fine = np.linspace(0.0, t[-1], 400001)
    step = step_fn(fine)
    ramp = np.concatenate([[0.0], np.cumsum(0.5 * (step[1:] + step[:-1]) * np.diff(fine))])
    r = np.interp(t, fine, ramp)
    r_late = np.interp(np.maximum(t - t_ramp, 0.0), fine, ramp)
    return (r - r_late) / t_ramp


def test_otolith_ramp_hold_response_matches_partial_fractions_on_any_steps():
    t_ramp = 0.5
    rng = np.random.default_rng(4)
    # Irregular sample times with a sample at the kink: first-order hold is exact.
    t = np.sort(np.concatenate([[0.0, t_ramp, 40.0], rng.uniform(0.0, 40.0, 900)]))
    u = np.clip(t / t_ramp, 0.0, 1.0)
    expected = ramp_hold_response(otolith_step, t, t_ramp)
    flt = VestibularFilter(P, G)
    got = []
    for k in range(t.size):
        dt = t[k] - t[k - 1] if k else 0.0
        got.append(flt.step(dt, [u[k], 0.0, -G, 0.0, 0.0, 0.0])[0])
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-7)
    # A held step is felt at K: the otolith adapts to the low-frequency gain.
    assert got[-1] == pytest.approx(K, abs=1e-3)


@pytest.mark.parametrize('axis', [0, 1, 2])
def test_canal_ramp_hold_response_matches_partial_fractions(axis):
    tl, ts, ta = CANAL[axis]
    t_ramp = 0.3
    dt = 0.01
    t = np.arange(0.0, 60.0 + dt / 2, dt)
    u = np.clip(t / t_ramp, 0.0, 1.0)
    signals = np.zeros((t.size, 6))
    signals[:, 2] = -G
    signals[:, 3 + axis] = u
    got = perceive(dt, signals, P, G)[:, 3 + axis]
    expected = canal_ramp_hold(t, t_ramp, tl, ts, ta)
    # The closed-form integral agrees with the trapezoid integral of the step response.
    coarse = ramp_hold_response(lambda x: canal_step(x, tl, ts, ta), t, t_ramp)
    np.testing.assert_allclose(coarse, expected, rtol=0, atol=5e-6)
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-7)
    # A constant rate is felt at first (about 1), then fades and reverses (adaptation).
    assert np.max(got) > 0.9 and np.min(got[t > 20.0]) < 0.0 and abs(got[-1]) < 0.1


def _sine_gain_phase(num, den, omega, dt):
    """Simulate a sine through the filter, fit the last two periods: (gain, phase)."""
    period = 2 * math.pi / omega
    t = np.arange(0.0, max(300.0, 12 * period), dt)
    y = filter_uniform(num, den, dt, np.sin(omega * t))
    tail = t > t[-1] - 2 * period
    basis = np.stack([np.sin(omega * t[tail]), np.cos(omega * t[tail])], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, y[tail], rcond=None)
    return math.hypot(a, b), math.atan2(b, a)


@pytest.mark.parametrize('omega', [0.1, 1.0, 10.0])
def test_canal_sine_response_matches_the_transfer_function(omega):
    num, den = canal_tf(*CANAL[0])
    gain, phase = _sine_gain_phase(num, den, omega, 0.005)
    h = complex(frequency_response(num, den, omega))
    assert gain == pytest.approx(abs(h), rel=2e-3)
    assert phase == pytest.approx(np.angle(h), abs=3e-3)


@pytest.mark.parametrize('omega', [0.01, 1.0])
def test_otolith_sine_response_matches_the_transfer_function(omega):
    num, den = otolith_tf(K, TA, TL, TS)
    gain, phase = _sine_gain_phase(num, den, omega, 0.01)
    # Closed form of |H(j omega)| and its phase, written out.
    w = omega
    h = K * complex(1, TA * w) / (complex(1, TL * w) * complex(1, TS * w))
    assert gain == pytest.approx(abs(h), rel=2e-3)
    assert phase == pytest.approx(np.angle(h), abs=3e-3)


def test_passbands_canal_about_one_otolith_about_k_at_low_frequency():
    for tl, ts, ta in CANAL + CANAL_REID_NAHON:
        num, den = canal_tf(tl, ts, ta)
        band = np.geomspace(1.0 / tl, 1.0 / ts, 50)
        g = np.abs(frequency_response(num, den, band))
        # About 1 between the corners 1/tau_L and 1/tau_s (-3.5 dB at worst), never above.
        assert np.all(g >= 0.66) and np.all(g <= 1.0)
        mid = np.abs(frequency_response(num, den, np.geomspace(5.0 / tl, 0.2 / ts, 20)))
        assert np.all(mid > 0.96)
        # Below the band the canals do not sense a sustained rate.
        assert abs(frequency_response(num, den, 0.001)) < 0.01
    num, den = otolith_tf(K, TA, TL, TS)
    assert abs(frequency_response(num, den, 1e-4)) == pytest.approx(K, rel=1e-3)
    # Mid band (between 1/tau_a and 1/tau_s) the asymptote is K tau_a / tau_L = 0.99;
    # the corners are close, so the gain peaks near 0.5 rad/s at 0.89.
    mid = np.abs(frequency_response(num, den, np.geomspace(0.1, 2.0, 200)))
    assert 0.85 < np.max(mid) < K * TA / TL


def test_batch_and_step_by_step_give_the_same_numbers():
    rng = np.random.default_rng(1)
    dt = 1.0 / 15.0
    u = np.cumsum(rng.normal(size=(400, 6)), axis=0) * 0.05
    u[:, 2] -= G
    batch = perceive(dt, u, P, G)
    flt = VestibularFilter(P, G)
    steps = np.array([flt.step(dt, row) for row in u])
    np.testing.assert_allclose(steps, batch, rtol=0, atol=1e-9)
    # At rest the pilot perceives the rest exactly (1 g passed through).
    rest = perceive(dt, np.tile([0.0, 0.0, -G, 0.0, 0.0, 0.0], (50, 1)), P, G)
    np.testing.assert_allclose(rest[:, 2], -G, atol=1e-12)


# ------------------------------------------------------------------ differentiation

def test_savitzky_golay_is_exact_for_cubics_and_close_for_sines():
    dt = 1.0 / 15.0
    t = np.arange(0.0, 10.0, dt)
    x = 0.3 - 0.2 * t + 0.05 * t ** 2 - 0.004 * t ** 3
    d1, d2 = differentiate(x[:, None], dt, 0.3, 3)
    np.testing.assert_allclose(d1[:, 0], -0.2 + 0.1 * t - 0.012 * t ** 2, atol=1e-9)
    np.testing.assert_allclose(d2[:, 0], 0.1 - 0.024 * t, atol=1e-9)
    w = 2.0  # rad/s, inside the vestibular band
    d1, d2 = differentiate(np.sin(w * t)[:, None], dt, 0.3, 3)
    inner = slice(10, -10)
    np.testing.assert_allclose(d1[inner, 0], w * np.cos(w * t[inner]), atol=2e-3 * w)
    np.testing.assert_allclose(d2[inner, 0], -w * w * np.sin(w * t[inner]), atol=2e-2 * w * w)


def test_causal_differentiator_is_exact_for_quadratics_on_uneven_steps():
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.02, 0.1, 40))
    cd = CausalDifferentiator(0.35, 2, 1)
    for ti in t:
        d1, d2 = cd.push(ti, [1.0 + 0.5 * ti - 0.25 * ti ** 2])
    assert d1[0] == pytest.approx(0.5 - 0.5 * t[-1], abs=1e-9)
    assert d2[0] == pytest.approx(-0.5, abs=1e-9)


def test_yaw_across_pi_is_unwrapped():
    dt = 0.05
    t = np.arange(0.0, 4.0, dt)
    yaw = 3.0 + 0.2 * t  # crosses pi at t = 0.7 s
    pose = np.zeros((t.size, 6))
    pose[:, 5] = np.angle(np.exp(1j * yaw))  # wrapped, as quaternions give it back
    sim = simulator_pilot_signals(t, pose, P, G)
    np.testing.assert_allclose(sim[:, 5], 0.2, atol=1e-9)  # r = d yaw / dt


# ------------------------------------------------------------------------- pilots

def _tilt(duration_s, theta_max_rad, dt=1.0 / 30.0, hold_s=10.0):
    """Pitch from 0 to theta_max along (1 - cos) / 2 over duration_s, then held."""
    t = np.arange(0.0, duration_s + hold_s, dt)
    s = np.clip(t / duration_s, 0.0, 1.0)
    theta = theta_max_rad * 0.5 * (1.0 - np.cos(math.pi * s))
    theta_dot = np.where(t < duration_s, theta_max_rad * 0.5 * math.pi / duration_s
                         * np.sin(math.pi * s), 0.0)
    pose = np.zeros((t.size, 6))
    pose[:, 4] = theta
    return t, pose, theta, theta_dot


def test_a_slow_pure_tilt_is_felt_as_g_sin_theta_of_surge():
    t, pose, theta, theta_dot = _tilt(20.0, 0.15)
    p = PARAMS.perception
    sim = simulator_pilot_signals(t, pose, p, G)
    # At the centroid: f = R^T (0, 0, -g): g sin(theta) forward, -g cos(theta) down.
    np.testing.assert_allclose(sim[:, 0], G * np.sin(theta), atol=2e-4)
    np.testing.assert_allclose(sim[:, 2], -G * np.cos(theta), atol=2e-4)
    np.testing.assert_allclose(sim[:, 4], theta_dot, atol=1e-4)  # q = theta dot
    # The otoliths feel that surge as they would feel a sustained forward specific force.
    perceived = perceive(t[1] - t[0], sim, p, G)
    expected = filter_uniform(*otolith_tf(K, TA, TL, TS), t[1] - t[0], G * np.sin(theta))
    np.testing.assert_allclose(perceived[:, 0], expected, atol=1e-3)
    assert perceived[-1, 0] > 0.4 * G * math.sin(0.15) * 0.95  # held tilt: still felt
    # Slow enough for the canals: 0.15 rad in 20 s peaks at 0.68 deg/s (< 3.6 deg/s).
    cmp = PerceptionComparison(time_s=t, airplane=np.tile(perceived[:1], (t.size, 1)),
                               simulator=perceived, rest=np.array([0, 0, -G, 0, 0, 0.0]),
                               threshold=np.concatenate([p.specific_force_threshold_mps2,
                                                         p.rate_threshold_radps]))
    assert tilts_perceived(cmp) == []


def test_a_fast_tilt_is_noticed_by_the_canals():
    t, pose, theta, theta_dot = _tilt(1.0, 0.15)  # peak 13.5 deg/s
    p = PARAMS.perception
    perceived = perceive(t[1] - t[0], simulator_pilot_signals(t, pose, p, G), p, G)
    rest = np.array([0, 0, -G, 0, 0, 0.0])
    # A pure tilt: the cab's whole rotation is the tilt coordination's.
    cmp = PerceptionComparison(time_s=t, airplane=np.tile(rest, (t.size, 1)),
                               simulator=perceived, rest=rest,
                               threshold=np.concatenate([p.specific_force_threshold_mps2,
                                                         p.rate_threshold_radps]),
                               simulator_tilt=perceived[:, 3:6].copy())
    found = tilts_perceived(cmp)
    assert [f['dof'] for f in found] == ['q']
    above = t[np.abs(perceived[:, 4]) > p.rate_threshold_radps[1]]
    assert found[0]['t_s'] == pytest.approx(above[0]) and found[0]['t_end_s'] == \
        pytest.approx(above[-1])
    assert found[0]['size'] == pytest.approx(np.max(np.abs(perceived[:, 4])))


def test_head_offset_adds_the_rigid_body_terms():
    # Constant pitch acceleration alpha from rest: at a head 1 m above the centroid
    # (r = (0, 0, -1) in FRD) the tangential term alpha x r = (-alpha, 0, 0) at t = 0.
    import dataclasses

    p = dataclasses.replace(PARAMS.perception, head_position_m=np.array([0.0, 0.0, -1.0]))
    dt = 0.01
    t = np.arange(0.0, 1.0, dt)
    alpha = 0.2
    pose = np.zeros((t.size, 6))
    pose[:, 4] = 0.5 * alpha * t ** 2
    sim = simulator_pilot_signals(t, pose, p, G)
    theta, q = pose[:, 4], alpha * t
    # f = R^T(-g_base) + alpha x r + omega x (omega x r), with r = (0, 0, -1):
    fx = G * np.sin(theta) - alpha
    fz = -G * np.cos(theta) + q ** 2
    np.testing.assert_allclose(sim[:, 0], fx, atol=1e-9)
    np.testing.assert_allclose(sim[:, 2], fz, atol=1e-9)


def test_airplane_pilot_eq_2_9_or_the_recorded_pilot_force():
    dt = 0.02
    t = np.arange(0.0, 5.0, dt)
    r_rate = 0.3  # steady yaw rate: centripetal -r^2 R_x at the pilot, rad/s
    imu = np.zeros((t.size, 6))
    imu[:, 2] = -G
    imu[:, 5] = r_rate
    arm = np.array([12.0, 0.0, 1.0])
    a = airplane_pilot_signals(t, t, imu, lever_arm_m=arm, p=P)
    np.testing.assert_allclose(a[:, 0], -r_rate ** 2 * 12.0, atol=1e-9)
    np.testing.assert_allclose(a[:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(a[:, 5], r_rate)
    recorded = (t, np.tile([0.1, 0.2, -9.0], (t.size, 1)))
    b = airplane_pilot_signals(t, t, imu, lever_arm_m=arm, p=P, pilot_specific_force=recorded)
    np.testing.assert_allclose(b[:, 0:3], recorded[1])


def test_irregular_poses_are_resampled_and_the_pilots_aligned():
    rng = np.random.default_rng(8)
    t = np.cumsum(rng.uniform(0.03, 0.1, 200))
    grid, resampled = uniform_grid(t)
    assert resampled and np.allclose(np.diff(grid), np.median(np.diff(t)))
    pose = np.zeros((t.size, 6))
    imu = np.tile([0.0, 0.0, -G, 0.0, 0.0, 0.0], (t.size, 1))
    pair = perceived_pair(t, pose, t, imu, p=P, lever_arm_m=[1.0, 0.0, 0.0],
                          gravity_mps2=G)
    assert pair.resampled and pair.time_s.size == grid.size
    np.testing.assert_allclose(pair.airplane, pair.simulator, atol=1e-9)  # both at rest


def test_perception_parameters_are_checked():
    from motion_cueing.model.params import params_from_flat, ParamsError

    assert PARAMS.perception.canal_tau_l_s.tolist() == [5.73, 5.73, 5.73]
    with pytest.raises(ParamsError, match='must differ'):
        params_from_flat({'perception.otolith_tau_l_s': [0.66, 0.66, 0.66]})
    with pytest.raises(ParamsError, match='otolith_gain'):
        params_from_flat({'perception.otolith_gain': [0.4, -0.4, 0.4]})
    with pytest.raises(ParamsError, match='polyorder'):
        params_from_flat({'perception.differentiation_polyorder': 1})


def test_repeated_poles_take_the_matrix_exponential_path_with_the_same_numbers():
    import dataclasses

    # A user's canal model with tau_a = tau_L: a repeated pole, no partial fractions.
    p = dataclasses.replace(P, canal_tau_a_s=P.canal_tau_l_s.copy())
    flt = VestibularFilter(p, G)
    assert flt._modal is None
    rng = np.random.default_rng(6)
    dt = 0.05
    u = np.cumsum(rng.normal(size=(200, 6)), axis=0) * 0.05
    u[:, 2] -= G
    steps = np.array([flt.step(dt, row) for row in u])
    np.testing.assert_allclose(steps, perceive(dt, u, p, G), rtol=0, atol=1e-9)


# ------------------------------------------------- the cited source's constants (item 1)

def test_canal_defaults_are_the_cited_telban_cardullo_values():
    """T&C 2005 canal model: tau_L 5.73 s, tau_s 0.005 s, tau_a 80 s on every axis.

    Closed form at 5 rad/s: |H| = 0.9991 at +0.71 deg (the Reid & Nahon set, tau_s 0.1 s,
    gives 0.894 at -24 deg there), and the band above 0.707 reaches 199 rad/s (1/tau_s).
    """
    assert P.canal_tau_l_s.tolist() == [5.73, 5.73, 5.73]
    assert P.canal_tau_s_s.tolist() == [0.005, 0.005, 0.005]
    assert P.canal_tau_a_s.tolist() == [80.0, 80.0, 80.0]
    from motion_cueing.perception.vestibular import channel_tfs

    for num, den in channel_tfs(P)[3:]:
        h = complex(frequency_response(num, den, 5.0))
        s = 5.0j
        closed = 5.73 * 80.0 * s * s / ((5.73 * s + 1) * (0.005 * s + 1) * (80.0 * s + 1))
        assert h == pytest.approx(closed, rel=1e-12)
        assert abs(h) == pytest.approx(0.99908, abs=1e-5)
        assert math.degrees(np.angle(h)) == pytest.approx(0.710, abs=1e-3)


def test_every_perception_constant_names_its_source_in_the_config():
    """Each model constant and threshold line of config/motion_cueing.yaml cites its source."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / 'config' / 'motion_cueing.yaml').read_text()
    block = text.split('\n    perception:\n', 1)[1]
    keys = ('otolith_gain', 'otolith_tau_a_s', 'otolith_tau_l_s', 'otolith_tau_s_s',
            'canal_tau_l_s', 'canal_tau_s_s', 'canal_tau_a_s',
            'specific_force_threshold_mps2', 'rate_threshold_radps')
    for key in keys:
        line = next(ln for ln in block.splitlines() if ln.strip().startswith(key + ':'))
        assert '#' in line, f'{key} has no source comment'
        comment = line.split('#', 1)[1]
        assert 'T&C' in comment or 'Telban' in comment, (key, comment)
    assert 'Reid & Nahon' in block  # the other canal set is documented as an option


def test_a_sustained_shortfall_below_threshold_over_the_otolith_gain_is_never_missed():
    """The otolith's steady gain is K = 0.4: a sustained specific force is felt at 40 %.

    So an airplane cue held without onset (a slow ramp) is a ``missing_cue`` only above
    0.17 / 0.4 = 0.425 m/s^2: 0.40 m/s^2 never is, 0.45 m/s^2 is (docs/perception.md).
    """
    from workspace_limits.criteria.perception import missing_cues

    dt = 0.1
    t = np.arange(0.0, 300.0, dt)
    rest = np.array([0.0, 0.0, -G, 0.0, 0.0, 0.0])
    th = np.concatenate([P.specific_force_threshold_mps2, P.rate_threshold_radps])
    assert th[0] / K == pytest.approx(0.425)
    found = {}
    for level in (0.40, 0.45):
        u = np.tile(rest, (t.size, 1))
        u[:, 0] = level * np.clip(t / 150.0, 0.0, 1.0)  # no onset: 150 s of ramp, then held
        air = perceive(dt, u, P, G)
        assert air[-1, 0] == pytest.approx(K * level, rel=1e-3)
        cmp = PerceptionComparison(time_s=t, airplane=air, simulator=np.tile(rest, (t.size, 1)),
                                   rest=rest, threshold=th)
        found[level] = missing_cues(cmp)
    assert found[0.40] == []
    assert [f['dof'] for f in found[0.45]] == ['f_x']


def test_the_state_space_form_has_the_channels_transfer_functions():
    """state_space(p) (for a prediction model) is C (jw - A)^-1 B + D of channel_tfs."""
    from motion_cueing.perception.vestibular import channel_tfs, state_space

    a, b, c, d = state_space(P)
    assert a.shape == (15, 15) and b.shape == (15, 6) and c.shape == (6, 15)
    for w in (0.05, 0.5, 5.0, 50.0):
        h = c @ np.linalg.solve(1j * w * np.eye(15) - a, b) + d
        expected = np.diag([complex(frequency_response(num, den, w))
                            for num, den in channel_tfs(P)])
        np.testing.assert_allclose(h, expected, rtol=1e-10, atol=1e-12)
