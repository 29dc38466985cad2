# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The compiled cueing step and closed loop against the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from motion_cueing.model import cueing_kernels
from motion_cueing.model.cueing import CueingInputError, CueingPipeline
from motion_cueing.model.params import load_params, params_from_flat
from motion_cueing.flight.signals import case_signal
from motion_cueing.offline.simulation import run_case, run_samples, run_signal
from motion_cueing.model.washout import AdaptiveWashout, GAIN_INDEX

FIELDS = ('pose_command', 'extensions_command_m', 'extensions_clamped', 'f_centroid_mps2',
          'f_scaled_mps2', 'omega_scaled_radps', 'a_inertial_mps2',
          'euler_rates_input_radps', 'platform_acceleration_mps2', 'tilt_target_rad',
          'gains', 'tilt_rate_radps')
SIM_FIELDS = ('f_centroid', 'f_scaled', 'omega_scaled', 'a_inertial', 'euler_rates_input',
              'platform_acceleration', 'pose_command', 'extensions_command',
              'extensions_feedback', 'pose', 'tilt_target', 'gains')


def random_smooth_input(n, rng, g):
    """Band-limited random input (sums of sines), strong enough to hit every bound."""
    t = np.arange(n) / 60.0
    f = np.zeros((n, 3))
    w = np.zeros((n, 3))
    for arr, amp in ((f, (6.0, 6.0, 5.0)), (w, (0.6, 0.5, 0.7))):
        for i in range(3):
            for _ in range(4):
                freq, phase = rng.uniform(0.05, 1.5), rng.uniform(0, 2 * np.pi)
                arr[:, i] += amp[i] / 2 * np.sin(2 * np.pi * freq * t + phase)
    f[:, 2] -= g
    return f, w


def irregular_steps(n, rng):
    """Jittered 60 Hz steps with a few gaps that are split into sub-steps."""
    dt = rng.uniform(0.5, 1.5, n) / 60.0
    dt[rng.choice(n, 6, replace=False)] = [0.25, 0.35, 0.5, 1.3, 0.15, 2.0]
    return dt


def step_both(params, f, w, dt, wd, stroke=None):
    """Step a compiled and a numpy pipeline side by side; return the max differences."""
    a = CueingPipeline(params, command_stroke_m=stroke)
    b = CueingPipeline(params, command_stroke_m=stroke, compiled=False)
    assert a.compiled and not b.compiled
    worst = dict.fromkeys(FIELDS + ('state',), 0.0)
    seen = {'clamped': 0, 'gain_rate_bound': 0, 'gain_lower_bound': 0}
    wp = params.washout
    lo = np.array([wp.longitudinal.lambda_min, wp.longitudinal.delta_min,
                   wp.lateral.lambda_min, wp.lateral.delta_min, wp.vertical.eta_min,
                   wp.directional.eta_min])
    rate_min = np.array([wp.longitudinal.lambda_rate_min, wp.longitudinal.delta_rate_min,
                         wp.lateral.lambda_rate_min, wp.lateral.delta_rate_min,
                         wp.vertical.eta_rate_min, wp.directional.eta_rate_min])
    gains = b.state[list(GAIN_INDEX)]
    for k in range(len(dt)):
        wdk = None if wd is None or not np.all(np.isfinite(wd[k])) else wd[k]
        oa, ob = a.step(f[k], w[k], dt[k], wdk), b.step(f[k], w[k], dt[k], wdk)
        for name in FIELDS:
            diff = np.abs(np.asarray(getattr(oa, name), float)
                          - np.asarray(getattr(ob, name), float))
            worst[name] = max(worst[name], float(np.max(diff)))
        worst['state'] = max(worst['state'], float(np.max(np.abs(a.state - b.state))))
        seen['clamped'] += int(np.any(ob.extensions_clamped))
        new_gains = b.state[list(GAIN_INDEX)]
        rate = (new_gains - gains) / dt[k]
        seen['gain_rate_bound'] += int(np.any((rate <= rate_min + 1e-9) & (new_gains > lo)))
        seen['gain_lower_bound'] += int(np.any(new_gains <= lo))
        gains = new_gains
    return worst, seen


@pytest.mark.parametrize('hold', ['first_order', 'zero_order'])
def test_compiled_step_equals_numpy_on_random_input_with_bounds_active(hold):
    params = params_from_flat({'input_hold': hold})
    rng = np.random.default_rng(8)
    n = 1500
    f, w = random_smooth_input(n, rng, params.gravity_mps2)
    wd = np.where(rng.random((n, 1)) < 0.5, np.gradient(w, 1.0 / 60.0, axis=0), np.nan)
    worst, seen = step_both(params, f, w, irregular_steps(n, rng), wd, stroke=0.3)
    assert all(v <= 1e-12 for v in worst.values()), worst
    # The stroke clamp, the gain-rate lower bounds and a gain bound all acted.
    assert min(seen.values()) > 5, seen


@pytest.mark.parametrize('case', ['1', '1A', '1B'])
def test_compiled_step_equals_numpy_on_the_seed_cases(case):
    params = load_params()
    c = params.case(case)
    t = np.arange(int(c.duration_s * c.rate_hz)) / c.rate_hz
    f, w = case_signal(c, params)(t)
    worst, seen = step_both(params, f, w, np.full(t.size, 1.0 / c.rate_hz), None,
                            stroke=c.command_stroke_m or None)
    assert all(v <= 1e-12 for v in worst.values()), worst
    assert (seen['clamped'] > 0) == (case == '1B')


def test_compiled_closed_loop_equals_step_by_step_reference():
    params = load_params()
    rng = np.random.default_rng(3)
    n = 2000
    f, w = random_smooth_input(n, rng, params.gravity_mps2)
    dt = irregular_steps(n, rng)
    wd = np.where(rng.random((n, 1)) < 0.3, np.gradient(w, 1.0 / 60.0, axis=0), np.nan)
    t = np.cumsum(dt)
    fast = run_samples(params, t, f, w, dt, wd, command_stroke_m=0.3)
    ref = run_samples(params, t, f, w, dt, wd, command_stroke_m=0.3, compiled=False)
    for name in SIM_FIELDS:
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0,
                                   atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(fast.clamped, ref.clamped)
    np.testing.assert_array_equal(fast.fk_converged, ref.fk_converged)
    assert fast.clamped.any() and fast.fk_converged.all()
    # The node steps CueingPipeline.step: the closed loop's commands are those, bit for bit.
    pipe = CueingPipeline(params, command_stroke_m=0.3)
    cmds = np.array([pipe.step(f[k], w[k], dt[k],
                               wd[k] if np.all(np.isfinite(wd[k])) else None
                               ).extensions_command_m for k in range(n)])
    np.testing.assert_array_equal(cmds, fast.extensions_command)


def test_compiled_case_1b_equals_reference_and_reaches_the_same_findings():
    params = load_params()
    fast = run_case(params, '1B')
    c = params.case('1B')
    ref = run_signal(params, case_signal(c, params), c.rate_hz, c.duration_s,
                     c.command_stroke_m, compiled=False)
    for name in SIM_FIELDS:
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0,
                                   atol=1e-12, err_msg=name)


def test_algorithm_without_a_kernel_falls_back_to_numpy(monkeypatch):
    class OtherWashout(AdaptiveWashout):
        pass

    params = load_params()
    assert cueing_kernels.kernel_for(OtherWashout(params.washout, 9.8)) is None
    monkeypatch.delitem(cueing_kernels.KERNELS, AdaptiveWashout)
    pipe = CueingPipeline(params)
    assert not pipe.compiled
    res = run_signal(params, case_signal(params.case('1A'), params), 15.0, 3.0)
    monkeypatch.undo()
    ref = run_signal(params, case_signal(params.case('1A'), params), 15.0, 3.0)
    np.testing.assert_allclose(res.pose, ref.pose, rtol=0, atol=1e-12)


def test_kernel_is_ready_at_construction_and_bad_input_leaves_state():
    params = load_params()
    pipe = CueingPipeline(params)
    assert pipe.compiled and pipe._kernel.step.signatures  # compiled or loaded already
    np.testing.assert_array_equal(pipe.state, pipe.washout.initial_state())
    g = params.gravity_mps2
    pipe.step(np.array([1.0, 0.0, -g]), np.zeros(3), 0.01)
    before = pipe.state
    for f in (np.array([np.nan, 0.0, -g]), np.array([np.inf, 0.0, -g])):
        with pytest.raises(CueingInputError):
            pipe.step(f, np.zeros(3), 0.01)
    with pytest.raises(CueingInputError):
        pipe.step(np.array([0.0, 0.0, -g]), np.zeros(3), 0.01, np.array([0.0, np.nan, 0.0]))
    np.testing.assert_array_equal(pipe.state, before)
    out = pipe.step([1.0, 0.0, -g], (0.0, 0.0, 0.0), 0.01, [0, 0, 0])  # lists work too
    assert out.pose_command.flags.writeable is False


_FRESH_NODE = """
import rclpy
from motion_cueing.model import cueing_kernels as ck
from motion_cueing.nodes.cueing_node import CueingNode
before = len(ck._adaptive_step.signatures)
rclpy.init()
node = CueingNode()
print(before, len(ck._adaptive_step.signatures), node.pipeline.compiled,
      len(list(node.subscriptions)))
node.destroy_node()
rclpy.shutdown()
"""


def test_node_has_its_kernel_compiled_or_loaded_when_it_starts_listening(ros_env):
    # A fresh process: nothing compiled before the node is built, the kernel ready after.
    import subprocess
    import sys

    res = subprocess.run([sys.executable, '-c', _FRESH_NODE], env=ros_env, timeout=300,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    before, after, compiled, n_subs = res.stdout.strip().splitlines()[-1].split()
    assert (before, compiled) == ('0', 'True') and int(after) >= 1 and int(n_subs) >= 1


@pytest.mark.parametrize('compiled', [True, False], ids=['compiled', 'numpy'])
def test_run_samples_rejects_bad_input_like_the_step(compiled):
    from motion_cueing.offline.simulation import SimulationError

    params = load_params()
    n = 5
    t, dt = np.arange(n) * 0.1, np.full(n, 0.1)
    f, w = np.tile([0.0, 0.0, -params.gravity_mps2], (n, 1)), np.zeros((n, 3))
    with pytest.raises(SimulationError):
        run_samples(params, t, f[:, :2], w, dt, compiled=compiled)
    with pytest.raises(CueingInputError):
        run_samples(params, t, f, w, np.array([0.1, 0.1, -0.1, 0.1, 0.1]), compiled=compiled)
    bad = f.copy()
    bad[3, 0] = np.nan
    with pytest.raises(CueingInputError):
        run_samples(params, t, bad, w, dt, compiled=compiled)
    res = run_samples(params, t, f, w, dt, compiled=compiled)  # level flight: quiescent
    np.testing.assert_array_equal(res.pose_command, np.zeros((n, 6)))
    assert res.rate_hz == pytest.approx(10.0)


def test_state_set_from_outside_is_used_without_a_new_compilation():
    # Re-engaging from a pose sets the state; any float array layout must work and must
    # not trigger a new (seconds-long) specialisation of the kernel on a live node.
    params = load_params()
    fast, ref = CueingPipeline(params), CueingPipeline(params, compiled=False)
    g = params.gravity_mps2
    for pipe in (fast, ref):
        pipe.step(np.array([1.5, 0.3, -g]), np.array([0.0, 0.05, 0.0]), 0.02)
    state = fast.state
    state[[0, 2, 4]] = [0.1, -0.05, 0.04]  # x, theta, ... moved
    wide = np.zeros((2, state.size))
    wide[0] = state
    outside = wide[:, :][0, ::1]
    outside.setflags(write=False)
    n_signatures = len(fast._kernel.step.signatures)
    fast._state, ref._state = outside, state.copy()
    for k in range(20):
        oa = fast.step([1.0, 0.0, -g], [0.0, 0.02, 0.0], 0.02)
        ob = ref.step([1.0, 0.0, -g], [0.0, 0.02, 0.0], 0.02)
        np.testing.assert_allclose(oa.pose_command, ob.pose_command, rtol=0, atol=1e-12)
    assert len(fast._kernel.step.signatures) == n_signatures
    assert abs(oa.pose_command[0]) > 0.05
