# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
OMCT: the analysis against known systems, classical against its transfer functions.

Also the adaptive filter's amplitude dependence and the CLI.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from motion_cueing.omct import analysis as omct
from motion_cueing.model.classical_washout import linear_responses
from motion_cueing.model.params import load_params


@pytest.fixture(scope='module')
def params():
    return load_params()


def _pose_system(gain, delay_s):
    """Known system: the output is exactly gain * input delayed by delay_s."""

    def system(params, run):
        u, _, _ = run.signal(run.time_s - delay_s)
        pose = np.zeros((run.time_s.size, 6))
        test = run.test
        if test.output_kind == 'rotation':
            pose[:, 3 + test.output_axis] = gain * u
        else:  # in the window u = A sin(w t): the position whose acceleration is gain * u
            pose[:, test.output_axis] = -gain * u / run.omega_radps ** 2
        return omct.SystemResponse(pose=pose)

    return system


@pytest.mark.parametrize('gain, delay_s', [(1.0, 0.0), (0.37, 0.2)])
def test_pure_gain_and_delay_give_gain_and_minus_omega_tau(params, gain, delay_s):
    omegas = [0.1, 1.0, 15.85]
    for number in (1, 4, 6, 7, 9):  # one at a time: tests sharing an input share a run
        entry = omct.run_omct(params, 'adaptive', tests=[number], frequencies_radps=omegas,
                              system=_pose_system(gain, delay_s))['adaptive'][str(number)]
        np.testing.assert_allclose(entry['gain'], gain, rtol=1e-9, err_msg=number)
        want = -np.degrees(np.array(omegas) * delay_s)
        np.testing.assert_allclose(entry['phase_deg'], want, atol=1e-7, err_msg=number)
        assert max(entry['distortion']) < 1e-9


def test_first_order_system_gives_its_analytic_response(params):
    tau, k = 0.5, 0.8
    omegas = [0.25, 1.0, 4.0]

    def system(p, run):
        sol = solve_ivp(lambda t, y: (k * run.signal(np.array([t]))[0] - y) / tau,
                        (0.0, run.time_s[-1]), [0.0], t_eval=run.time_s, rtol=1e-11,
                        atol=1e-13, method='DOP853')
        pose = np.zeros((run.time_s.size, 6))
        pose[:, 3] = sol.y[0]
        return omct.SystemResponse(pose=pose)

    entry = omct.run_omct(params, 'adaptive', tests=[2], frequencies_radps=omegas,
                          system=system)['adaptive']['2']
    h = k / (1.0 + 1j * np.array(omegas) * tau)
    np.testing.assert_allclose(entry['gain'], np.abs(h), rtol=1e-6)
    np.testing.assert_allclose(entry['phase_deg'], np.degrees(np.angle(h)), atol=1e-4)


def test_classical_measured_response_equals_its_transfer_functions(params):
    # Small inputs: the tilt stays below its rate limit and everything is linear.
    omegas = np.array([0.25, 1.0, 2.5])
    res = omct.run_omct(params, 'classical', tests=[1, 4, 7, 9], amplitude_scale=0.1,
                        frequencies_radps=omegas)['classical']
    lin = linear_responses(params.classical, params.scaling.scale, params.gravity_mps2,
                           omegas)
    # The actuator model (eq. 2-73) is driven by each command held over its sample
    # (exact discretisation): (1 - a) z^-1 / (1 - a z^-1), a = exp(-b dt). The cueing
    # itself, with the first-order input hold, is continuous to O(dt^2).
    dt = 1.0 / params.rate_hz
    a = np.exp(-params.platform.actuator_bandwidth_radps * dt)
    z_inv = np.exp(-1j * omegas * dt)
    actuator = (1.0 - a) * z_inv / (1.0 - a * z_inv)
    for number, entry in res.items():
        want = lin[entry['name']] * actuator
        got = np.array(entry['gain']) * np.exp(1j * np.radians(entry['phase_deg']))
        err = np.abs(got - want) / np.abs(want)
        assert np.all(err < 0.01), (number, entry['name'], err)


def test_adaptive_small_signal_response_is_reproducible_and_amplitude_dependent(params):
    def surge(scale):
        return omct.run_omct(params, 'adaptive', tests=[4], amplitude_scale=scale,
                             frequencies_radps=[1.0])['adaptive']['4']

    small, smaller, large = surge(0.02), surge(0.01), surge(3.0)
    # The small-signal response is well defined: halving a small input changes nothing.
    assert abs(small['gain'][0] / smaller['gain'][0] - 1.0) < 0.01
    assert abs(small['phase_deg'][0] - smaller['phase_deg'][0]) < 0.5
    # The adaptive gains react to a large input: the response depends on the amplitude
    # (measured: 0.310 at 0.2 deg small, 0.332 at -13.1 deg for 3 m/s^2).

    def h(e):
        return e['gain'][0] * np.exp(1j * np.radians(e['phase_deg'][0]))

    assert abs(h(large) - h(small)) / abs(h(small)) > 0.1
    assert large['distortion'][0] > 5 * small['distortion'][0]


def test_input_timing_and_amplitudes(params):
    for omega in omct.FREQUENCIES_RADPS:
        timing = omct.run_timing(float(omega), params.rate_hz)
        assert timing.analysis_periods >= 3
        t = timing.time_s()
        assert t[timing.window(t)].size >= 3 * timing.period_s * params.rate_hz - 1
    np.testing.assert_allclose(omct.FREQUENCIES_RADPS[[0, -1]], [0.1, 10 ** 1.2])
    pitch = omct.omct_test(1)
    assert omct.input_amplitude(pitch, 0.1) == omct.ROTATION_AMPLITUDE_RAD
    assert math.isclose(omct.input_amplitude(pitch, 10.0) * 10.0,
                        omct.ROTATION_RATE_AMPLITUDE_RADPS)
    # a rotational input carries its gravity component, and the cg input reproduces the
    # prescribed specific force at the reference point (= centroid) through eq. 2-9
    run = omct.make_run(params, pitch, 1.0, 0.05)
    theta = run.u
    np.testing.assert_allclose(run.f_prp_mps2[:, 0], params.gravity_mps2 * np.sin(theta),
                               atol=1e-12)
    from motion_cueing.model.input_transform import centroid_specific_force
    back = centroid_specific_force(run.f_cg_mps2, run.omega_body_radps,
                                   run.omega_dot_body_radps2, params.input.lever_arm_m)
    np.testing.assert_allclose(back, run.f_prp_mps2, atol=1e-12)


def test_cli_writes_contract_files_and_rejects_bad_arguments(tmp_path):
    out = tmp_path / 'o'
    cmd = [sys.executable, '-m', 'motion_cueing.omct.cli', '--out', str(out),
           '--algorithm', 'both', '--tests', '6', '--frequencies', '15.85', '--workers', '1']
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    data = json.loads((out / 'omct.json').read_text())
    assert set(data) == {'adaptive', 'classical'}
    entry = data['classical']['6']
    for key in ('name', 'frequencies_radps', 'input_amplitude', 'gain', 'phase_deg',
                'distortion', 'input', 'output'):
        assert key in entry
    assert entry['name'] == 'heave' and len(entry['gain']) == 1
    rows = (out / 'omct.csv').read_text().splitlines()
    assert rows[0].startswith('algorithm,test,name,frequency_radps') and len(rows) == 3
    assert (out / 'omct.png').stat().st_size > 10000
    for bad in (['--tests', '11'], ['--tests', 'x'], ['--amplitude-scale', '-1'],
                ['--algorithm', 'nope']):
        done = subprocess.run([sys.executable, '-m', 'motion_cueing.omct.cli', '--out',
                               str(tmp_path / 'b')] + bad, capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 2, bad
        assert len(done.stderr.strip().splitlines()) == 1 and 'Traceback' not in done.stderr


def test_rotation_to_specific_force_tests_are_shown_relative_to_g(params):
    """Tests 7 and 8 are given relative to g, the aircraft's own (m/s^2)/rad.

    The input rotation carries the tilted gravity, so the aircraft itself feels g per rad
    at the PRP; the sheet and omct.json give the cross-coupling relative to it. Classical
    washout: about 1.0 g at 2.5 rad/s (a near 1:1 cue, not a false one) and about 0.5 g
    at low frequency (the shortfall: half the tilt), as its transfer functions say.
    """
    from motion_cueing.omct.sheet import sheet_gain

    g = params.gravity_mps2
    w = np.array([0.1, 2.512])
    lin = linear_responses(params.classical, params.scaling.scale, g, w)
    rel = np.abs(lin['pitch_to_surge']) / g
    assert rel[0] == pytest.approx(0.5, abs=0.02) and rel[1] == pytest.approx(1.0, abs=0.06)
    res = omct.run_omct(params, 'classical', [4, 7, 8], frequencies_radps=[0.251, 2.512])
    for number in ('7', '8'):
        entry = res['classical'][number]
        np.testing.assert_allclose(entry['gain_relative_to_g'],
                                   np.array(entry['gain']) / g, rtol=1e-12)
        assert entry['aircraft_gain'] == pytest.approx(g)
        values, label = sheet_gain(entry)
        assert values == entry['gain_relative_to_g'] and 'g' in label
    assert 'gain_relative_to_g' not in res['classical']['4']
    values, label = sheet_gain(res['classical']['4'])
    assert values == res['classical']['4']['gain'] and label == '(m/s^2)/(m/s^2)'
