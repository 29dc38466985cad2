# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Model-predictive cueing (motion_cueing.model.mpc): kernels, constraints, failures.

Its kernels against the project's exact functions, its constraints on random inputs,
its failure path and its fallbacks.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motion_cueing.model.cueing import (CueingPipeline, FALLBACK_SETTLE_ACCELERATION_MAX,
                                        FALLBACK_SETTLE_VELOCITY_MAX)
from motion_cueing.model.kinematics import actuator_extensions
from motion_cueing.model import linearisation as lz
from motion_cueing.model.mpc_problem import block_steps, MPCSetupError
from motion_cueing.model.params import params_from_flat, ParamsError
from motion_cueing.perception.cab_motion import body_rates_from_euler_rates, cab_specific_force

G = 9.80665


def _mpc_params(**overrides):
    return params_from_flat({'cueing.algorithm': 'mpc',
                             **{f'mpc.{k}': v for k, v in overrides.items()}})


def test_leg_kernel_equals_the_extension_transformation_and_its_derivative():
    geo = params_from_flat({}).platform
    rng = np.random.default_rng(3)
    poses = rng.uniform(-1, 1, (100, 6)) * [0.5, 0.5, 0.3, 0.25, 0.25, 0.3]
    ext, jac = np.empty((100, 6)), np.empty((100, 6, 6))
    lz.legs_and_jacobian(poses, np.array(geo.upper_joints_platform_m),
                         np.array(geo.lower_joints_base_m), geo.neutral_length_m, ext, jac)
    np.testing.assert_allclose(ext, actuator_extensions(poses, geo), rtol=0, atol=1e-14)
    eps = 1e-6  # central differences of eq. 2-69/2-70
    fd = np.stack([(actuator_extensions(poses + eps * np.eye(6)[k], geo)
                    - actuator_extensions(poses - eps * np.eye(6)[k], geo)) / (2 * eps)
                   for k in range(6)], axis=-1)
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-8)


def test_cab_signal_kernel_equals_the_perception_layers_cab_motion():
    rng = np.random.default_rng(4)
    kin = rng.standard_normal((200, 18)) * 0.3
    head = np.array([0.3, -0.2, -1.0])
    out = np.empty((200, 6))
    lz.cab_signals(kin, head, G, out)
    f = cab_specific_force(kin[:, :6], kin[:, 6:12], kin[:, 12:18], head, G)
    f[:, 2] += G  # the kernel returns the change from the 1 g rest
    w = body_rates_from_euler_rates(kin[:, 3:6], kin[:, 9:12])
    np.testing.assert_allclose(out, np.concatenate([f, w], axis=1), rtol=0, atol=1e-12)


def test_linear_signal_map_is_the_first_order_of_the_exact_one():
    """The MPC's L: pitch theta is felt as +g theta of surge, roll as -g phi of sway."""
    pipe = CueingPipeline(_mpc_params(), rate_hz=30.0)
    lin = pipe.mpc.problem.linear
    head = np.array([0.4, 0.1, -0.9])
    lin_head = lin.copy()
    lin_head[0:3, 15:18] = np.array([[0, head[2], -head[1]], [-head[2], 0, head[0]],
                                     [head[1], -head[0], 0]])
    rng = np.random.default_rng(5)
    for _ in range(20):
        k = rng.standard_normal(18) * 1e-5  # small motion: the rest is O(g |k|^2)
        exact = np.empty((1, 6))
        lz.cab_signals(k[None, :], head, G, exact)
        np.testing.assert_allclose(exact[0], lin_head @ k, rtol=0, atol=1e-8)


def test_block_lengths_fill_the_horizon():
    for n_steps, n_blocks, single in ((30, 12, 2), (60, 12, 2), (200, 12, 2), (12, 12, 2),
                                      (200, 8, 0)):
        steps = block_steps(n_steps, n_blocks, single)
        assert steps.sum() == n_steps and steps.size == n_blocks
        assert np.all(steps[:single] == 1) and np.all(np.diff(steps[single:]) >= 0)
    with pytest.raises(MPCSetupError, match='fewer than'):
        block_steps(10, 12, 2)


def test_mpc_parameters_are_validated():
    with pytest.raises(ParamsError, match='mpc.fallback'):
        _mpc_params(fallback='hover')
    with pytest.raises(ParamsError, match='acceleration_weight'):
        _mpc_params(acceleration_weight=[0.0] * 6)
    with pytest.raises(ParamsError, match='reference_scale'):
        _mpc_params(reference_scale=1.5)
    with pytest.raises(ParamsError, match='double'):
        params_from_flat({'mpc.horizon_s': 2})


def _random_input(rng, n, rate_hz):
    """Smooth random airplane motion (N, 3) f_cg and omega: sines, a step, a doublet."""
    t = np.arange(n) / rate_hz
    f = np.tile([0.0, 0.0, -G], (n, 1))
    w = np.zeros((n, 3))
    for ax, amp in enumerate((3.0, 2.0, 2.0)):
        for _ in range(3):
            f[:, ax] += rng.uniform(-1, 1) * amp / 3 * np.sin(
                2 * np.pi * rng.uniform(0.05, 0.8) * t + rng.uniform(0, 2 * np.pi))
        t0 = rng.uniform(0.5, 3.0)
        f[:, ax] += rng.uniform(-1, 1) * amp * np.clip((t - t0) / 0.5, 0.0, 1.0)
    for ax in range(3):  # rates slow enough for the platform to follow (rad/s^2 < 1)
        w[:, ax] = rng.uniform(-0.15, 0.15) * np.sin(2 * np.pi * rng.uniform(0.05, 0.5) * t)
    return f, w


def test_constraints_hold_on_random_inputs():
    """True extensions within the inner stroke, rates, accelerations and tilt rate bounded.

    Three seeded random inputs; the stroke and the tilt-rate bounds are reached (the
    constraints are active, not trivially met).
    """
    rate = 30.0
    params = _mpc_params()
    m = params.mpc
    thr = params.perception.rate_threshold_radps[:2]
    inner = params.platform.usable_stroke_m - m.stroke_margin_m
    peak_ext, peak_tilt = 0.0, np.zeros(2)
    for seed in range(3):
        pipe = CueingPipeline(params, rate_hz=rate)
        f, w = _random_input(np.random.default_rng(seed), 180, rate)
        poses, rates, accs, tilt = [], [], [], []
        for k in range(f.shape[0]):
            out = pipe.step(f[k], w[k], 1.0 / rate)
            assert not np.any(out.extensions_clamped)
            poses.append(out.pose_command)
            rates.append(pipe.mpc.command_rate)
            accs.append(pipe.mpc.u_prev.copy())
            tilt.append(out.tilt_rate_radps)
        # A solve may stop at the iteration cap (then the shifted plan goes on): the
        # constraints below hold all the same; never long enough for the fallback.
        assert pipe.mpc.failures <= 2 and pipe.mode == 'mpc'
        poses, rates, accs, tilt = map(np.array, (poses, rates, accs, tilt))
        ext = np.abs(actuator_extensions(poses, params.platform))  # the true, nonlinear legs
        assert np.max(ext) <= inner + 1e-3 < params.platform.usable_stroke_m
        assert np.all(np.abs(rates) <= m.velocity_max + 1e-12)
        assert np.all(np.abs(accs) <= m.acceleration_max + 1e-12)
        # rate = the integral of the applied acceleration (no jump in the command)
        np.testing.assert_allclose(np.diff(rates, axis=0), accs[1:] / rate, atol=1e-9)
        assert np.all(np.abs(tilt) <= thr - m.tilt_rate_margin_radps + 1e-12)
        peak_ext = max(peak_ext, float(np.max(ext)))
        peak_tilt = np.maximum(peak_tilt, np.max(np.abs(tilt), axis=0))
    assert peak_ext > inner - 2e-3
    np.testing.assert_allclose(peak_tilt, thr - m.tilt_rate_margin_radps, atol=1e-6)


class _FailingSolver:
    """An OSQP stand-in that reports 'maximum iterations reached' on chosen steps."""

    def __init__(self, solver, fail):
        self.solver, self.fail, self.calls = solver, fail, 0
        self.status = 7  # OSQP_MAX_ITER_REACHED

    def update(self, **kw):
        self.solver.update(**kw)

    def warm_start(self, **kw):
        self.solver.warm_start(**kw)

    def solve(self, raise_error=False):
        res = self.solver.solve(raise_error=False)
        self.calls += 1
        if self.calls in self.fail:
            info = dataclasses.replace(_Info(), iter=res.info.iter, status_val=self.status)
            return type(res)(x=res.x * np.nan, y=res.y, info=info)
        return res


@dataclasses.dataclass
class _Info:
    status_val: int = 7  # OSQP_MAX_ITER_REACHED
    iter: int = 0
    prim_res: float = 1.0


def _pulse(n, rate):
    t = np.arange(n) / rate
    f = np.tile([0.0, 0.0, -G], (n, 1))
    f[:, 0] += 3.0 * np.clip(t - 0.5, 0.0, 1.0)
    return f, np.zeros((n, 3))


def test_a_failed_solve_follows_the_previous_plan_shifted():
    rate = 15.0
    pipe = CueingPipeline(_mpc_params(), rate_hz=rate)
    mpc = pipe.mpc
    fail = set(range(20, 26))
    wrapped = _FailingSolver(mpc.solver, fail)
    mpc.solver = wrapped
    f, w = _pulse(40, rate)
    ref = CueingPipeline(_mpc_params(), rate_hz=rate)
    for k in range(40):
        plan_before = mpc.plan.copy()
        failures_before = mpc.failures
        out = pipe.step(f[k], w[k], 1.0 / rate)
        ref_out = ref.step(f[k], w[k], 1.0 / rate)
        if k + 1 in fail:
            assert mpc.failures == failures_before + 1
            nb = mpc.problem.nb
            later = np.arange(mpc.plan.size) % nb > 0
            expected = mpc.problem.shifted(plan_before)
            np.testing.assert_array_equal(mpc.plan[later], expected[later])
            # The applied (first) move: the shifted plan's, clipped to the bounds
            # (here the pitch rate's: a tilt no faster than the threshold).
            np.testing.assert_array_equal(mpc.u_prev, mpc.plan[::nb])
            np.testing.assert_allclose(mpc.u_prev[:4], expected[::nb][:4], atol=1e-12)
            assert abs(mpc.command_rate[4]) <= pipe.params.perception.rate_threshold_radps[1]
            assert pipe.diagnostics()['mpc_failure_streak'] == k + 1 - 19
        elif k + 1 < min(fail):
            np.testing.assert_array_equal(out.pose_command, ref_out.pose_command)
    assert mpc.failures == len(fail) and mpc.failure_streak == 0 and pipe.mode == 'mpc'
    d = pipe.diagnostics()
    assert d['mpc_failures'] == 6 and d['mpc_fallbacks'] == 0 and d['mpc_mode'] == 'mpc'


def test_a_ctrl_c_that_osqp_caught_reaches_the_process_handler():
    """OSQP stops on a SIGINT during its solve (status 10): the handler must still see it."""
    import signal

    pipe = CueingPipeline(_mpc_params(), rate_hz=15.0)
    solver = _FailingSolver(pipe.mpc.solver, {2})
    solver.status = 10  # OSQP_SIGINT
    pipe.mpc.solver = solver
    seen = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))
    try:
        f, w = _pulse(3, 15.0)
        pipe.step(f[0], w[0], 1 / 15)
        assert seen == []
        pipe.step(f[1], w[1], 1 / 15)
        assert seen == [signal.SIGINT]
    finally:
        signal.signal(signal.SIGINT, previous)
    assert pipe.mpc.failures == 1  # and the step itself followed the shifted plan


@pytest.mark.parametrize('fallback', ['settle', 'adaptive'])
def test_repeated_failures_fall_back_without_a_jump(fallback):
    """mpc.max_iterations 1: every solve fails; after failure_limit_s the fallback."""
    rate = 15.0
    params = _mpc_params(max_iterations=1, fallback=fallback, failure_limit_s=0.5)
    good = CueingPipeline(_mpc_params(), rate_hz=rate)
    f, w = _pulse(300, rate)
    for k in range(30):  # a pose and velocity away from the null pose to hand over from
        good.step(f[k], w[k], 1.0 / rate)
    pipe = CueingPipeline(params, rate_hz=rate)
    pipe.engage_from_pose(good.mpc.command_pose, good.mpc.command_rate)
    limit = pipe.mpc.failure_limit_steps
    assert limit == 8  # ceil(0.5 s * 15 Hz)
    poses, modes = [good.mpc.command_pose], []
    for k in range(30, 300):
        out = pipe.step(f[k], w[k], 1.0 / rate)
        assert not np.any(out.extensions_clamped)
        poses.append(out.pose_command)
        modes.append(pipe.mode)
    poses = np.array(poses)
    assert pipe.mpc.failures == limit and pipe.diagnostics()['mpc_fallbacks'] == 1
    assert modes[:limit - 1] == ['mpc'] * (limit - 1)
    if fallback == 'settle':
        assert modes[limit - 1] == 'settle' and modes[-1] == 'adaptive'
        end = modes.index('adaptive')  # the step that ended the settle
        out = poses[1:]  # aligned with modes
        np.testing.assert_array_equal(out[end], np.zeros(6))  # exactly at the null pose
        v = np.diff(out[limit - 1:end + 1], axis=0) * rate
        assert np.all(np.abs(v) <= np.array(FALLBACK_SETTLE_VELOCITY_MAX) + np.abs(
            good.mpc.command_rate) + 1e-9)
    else:
        assert modes[limit - 1:] == ['adaptive'] * (len(modes) - limit + 1)
    # No jump anywhere: per step at most what the bounds allow (plus the adaptive
    # washout's own motion, which starts from the handed-over pose and velocity).
    step = np.max(np.abs(np.diff(poses, axis=0)), axis=0)
    assert np.all(step <= 1.2 * params.mpc.velocity_max / rate), step
    assert np.all(np.abs(actuator_extensions(poses, params.platform))
                  <= params.platform.usable_stroke_m)
    assert FALLBACK_SETTLE_ACCELERATION_MAX[0] > 0
    pipe.reset()
    assert pipe.mode == 'mpc' and pipe.mpc.failure_streak == 0


def test_uneven_and_long_steps_are_taken_in_whole_periods():
    rate = 30.0
    f, w = _pulse(60, rate)
    whole = CueingPipeline(_mpc_params(), rate_hz=rate)
    split = CueingPipeline(_mpc_params(), rate_hz=rate)
    for k in range(0, 60, 3):  # every third sample with a step of three periods
        for j in range(k, k + 3):
            ref = whole.step(f[j], w[j], 1.0 / rate)
        got = split.step(f[k + 2], w[k + 2], 3.0 / rate)
    # first-order hold: the long step interpolates the input linearly in between,
    # the pulse's ramp is linear, so the two agree closely (not exactly: the ramp's
    # corners fall inside the long steps)
    np.testing.assert_allclose(got.pose_command, ref.pose_command, atol=5e-3)
    assert split.mpc.steps == whole.mpc.steps
    odd = CueingPipeline(_mpc_params(), rate_hz=rate)
    for k in range(60):  # jittered steps: the internal model runs over the real length
        out = odd.step(f[k], w[k], (1.0 + 0.2 * np.sin(k)) / rate)
        assert np.all(np.isfinite(out.pose_command))
    assert len(odd.mpc._cache) > 1 and odd.mpc.failures == 0
    # A burst (a publisher catching up: steps of 50 us) plans nothing, the move goes on.
    before = odd.mpc.steps, odd.mpc.command_pose, odd.mpc.command_rate, odd.mpc.u_prev.copy()
    for _ in range(4):
        odd.step(f[-1], w[-1], 5e-5)
    assert odd.mpc.steps == before[0] and odd.mpc.held_steps == 4
    np.testing.assert_allclose(odd.mpc.command_rate, before[2] + 2e-4 * before[3], atol=1e-12)
    np.testing.assert_allclose(odd.mpc.command_pose, before[1] + 2e-4 * before[2]
                               + 0.5 * (2e-4) ** 2 * before[3], atol=1e-12)
    odd.step(f[-1], w[-1], 1.0 / rate)
    assert odd.mpc.steps == before[0] + 1 and odd.mpc.failures == 0
