# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Objective Motion Cueing Test (OMCT): frequency response of the complete motion system.

The OMCT (Hosman & Advani; ICAO 9625 ed. 4) drives the motion cueing system with one
sine at a time at the pilot reference point (PRP) and measures what the simulator
pilot gets: ten tests (:data:`OMCT_TESTS`) at the twelve frequencies 10^(k/5) rad/s,
k = -5 .. 6. Here the system under test is the whole loop of
:mod:`motion_cueing.offline.simulation`: input transform, scaling, washout (adaptive or
classical, or the model-predictive cueing), actuator extension transformation and
clamp, actuator model (eq. 2-73)
and the inverse transformation; the output is computed from the *achieved* platform
pose (from the simulated actuator extensions), never from the command.

One run per test and frequency: a raised-cosine fade-in, a settling time, then an
integer number of periods (at least 3) analysed, all in whole periods so the
analysis window starts at phase zero. The specific force at the PRP on the cab
(:func:`motion_cueing.perception.cab_motion.cab_specific_force`) needs the pose's first and
second derivatives: the achieved pose over the window is fitted by least squares with
a Fourier series in the test frequency (up to :data:`MAX_HARMONICS` harmonics, below
0.9 of the Nyquist frequency) and differentiated exactly. Over a window of whole
periods this is the periodic (FFT) differentiation of the pose, but it does not need
the window to hold an integer number of samples (30 Hz samples do not divide most
periods); what does not repeat with the period (an unsettled transient) is the fit
residual and is reported (``nonperiodic_residual``: RMS residual over the
peak-to-peak motion, worst of translations and angles). The output's fundamental (gain,
phase against the input sine) comes from a least-squares sine fit over the window;
``distortion`` is the RMS of everything else in the output over its RMS (mean
removed): 0 for a linear system, growing with the adaptive filter's and the stroke
limits' nonlinearity.

Inputs (:func:`input_amplitude`): the amplitudes of ICAO 9625 were not available to
this project, so they are this project's choice, kept inside the platform's linear
range and usable stroke (docs/omct.md). Rotational tests rotate the aircraft about
the PRP with the consistent gravity component (f = R^T (0, 0, -g)); the cg input of
the cueing pipeline is obtained from the PRP input by inverting eq. 2-9 along the
lever arm, with the exact angular acceleration.

:func:`run_omct` is the library entry point (also used by the tuning tool); the CLI
is :mod:`motion_cueing.omct.cli`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.console.workers import WorkerPool
from motion_cueing.model.actuator_model import ActuatorModel
from motion_cueing.perception.cab_motion import (body_angular_acceleration,
                                                 body_rates_from_euler_rates, cab_specific_force)
from motion_cueing.model.cueing import CueingPipeline
from motion_cueing.model.input_transform import centroid_specific_force
from motion_cueing.model.kinematics import rotation_base_platform, solve_poses
from motion_cueing.model.params import CUEING_ALGORITHMS, MotionCueingParams

FloatArray = NDArray[np.float64]

#: The twelve OMCT frequencies, rad/s: 10^(k/5), k = -5 .. 6 (0.1 .. 15.85 rad/s).
FREQUENCIES_RADPS = 10.0 ** (np.arange(-5, 7) / 5.0)
#: Harmonics of the Fourier fit of the achieved pose (and of the distortion).
MAX_HARMONICS = 25
#: Minimum fade-in, settling and analysis times, s (each rounded up to whole periods;
#: at least 1, 1 and 3 periods).
MIN_FADE_S, MIN_SETTLE_S, MIN_ANALYSIS_S = 5.0, 20.0, 10.0
MIN_PERIODS_ANALYSED = 3
#: Tolerance of the inverse transformation of the achieved pose, m (actuator lengths).
FK_TOLERANCE_M = 1e-13
#: Rotational test amplitude: min(angle, rate / omega) (docs/omct.md).
ROTATION_AMPLITUDE_RAD = 0.05
ROTATION_RATE_AMPLITUDE_RADPS = 0.1
#: Specific-force test amplitude, m/s^2, at every frequency (docs/omct.md).
SPECIFIC_FORCE_AMPLITUDE_MPS2 = 1.0

_ROT, _SF = 'rotation', 'specific_force'
_AXES = ('x', 'y', 'z')
_ANGLES = ('roll', 'pitch', 'yaw')


class OmctError(ValueError):
    """The OMCT cannot run with these arguments."""


@dataclass(frozen=True)
class OmctTest:
    """One OMCT test: input and output quantity and axis (0, 1, 2 = x/roll, y/pitch, z/yaw)."""

    number: int
    name: str
    input_kind: str
    input_axis: int
    output_kind: str
    output_axis: int

    def _label(self, kind: str, axis: int) -> str:
        if kind == _ROT:
            return f'{_ANGLES[axis]} angle (rotation about the pilot reference point), rad'
        quantity = 'f_z + g' if axis == 2 else f'f_{_AXES[axis]}'
        return f'specific force {quantity} at the pilot reference point (body FRD), m/s^2'

    @property
    def input_label(self) -> str:
        """Return the input quantity with its unit."""
        return ('aircraft ' + self._label(self.input_kind, self.input_axis)
                + (', with its gravity component in f' if self.input_kind == _ROT
                   and self.input_axis < 2 else ''))

    @property
    def output_label(self) -> str:
        """Return the output quantity with its unit (from the achieved motion)."""
        return 'simulator ' + self._label(self.output_kind, self.output_axis)

    @property
    def gain_units(self) -> str:
        """Return the gain's unit (output unit per input unit)."""
        unit = {_ROT: 'rad', _SF: '(m/s^2)'}
        return f'{unit[self.output_kind]}/{unit[self.input_kind]}'


#: Tests 1 .. 10 in the order of the OMCT.
OMCT_TESTS = (
    OmctTest(1, 'pitch', _ROT, 1, _ROT, 1),
    OmctTest(2, 'roll', _ROT, 0, _ROT, 0),
    OmctTest(3, 'yaw', _ROT, 2, _ROT, 2),
    OmctTest(4, 'surge', _SF, 0, _SF, 0),
    OmctTest(5, 'sway', _SF, 1, _SF, 1),
    OmctTest(6, 'heave', _SF, 2, _SF, 2),
    OmctTest(7, 'pitch_to_surge', _ROT, 1, _SF, 0),
    OmctTest(8, 'roll_to_sway', _ROT, 0, _SF, 1),
    OmctTest(9, 'surge_to_pitch', _SF, 0, _ROT, 1),
    OmctTest(10, 'sway_to_roll', _SF, 1, _ROT, 0),
)


def omct_test(number: int) -> OmctTest:
    """Return test ``number`` (1 .. 10); raise OmctError otherwise."""
    for test in OMCT_TESTS:
        if test.number == int(number):
            return test
    raise OmctError(f'unknown OMCT test {number}; tests are 1 .. 10')


def input_amplitude(test: OmctTest, omega_radps: float, amplitude_scale: float = 1.0) -> float:
    """Return the input amplitude of ``test`` at ``omega_radps`` (rad or m/s^2)."""
    if test.input_kind == _ROT:
        base = min(ROTATION_AMPLITUDE_RAD, ROTATION_RATE_AMPLITUDE_RADPS / omega_radps)
    else:
        base = SPECIFIC_FORCE_AMPLITUDE_MPS2
    return base * float(amplitude_scale)


@dataclass(frozen=True)
class RunTiming:
    """Whole periods of one run: fade-in, settling, analysis; and the sample rate."""

    omega_radps: float
    fade_periods: int
    settle_periods: int
    analysis_periods: int
    rate_hz: float

    @property
    def period_s(self) -> float:
        """One period, s."""
        return 2.0 * math.pi / self.omega_radps

    @property
    def fade_s(self) -> float:
        """Fade-in time, s."""
        return self.fade_periods * self.period_s

    @property
    def window_start_s(self) -> float:
        """Start of the analysis window, s (phase zero of the input sine)."""
        return (self.fade_periods + self.settle_periods) * self.period_s

    @property
    def duration_s(self) -> float:
        """Length of the run, s."""
        return (self.fade_periods + self.settle_periods + self.analysis_periods) * self.period_s

    def time_s(self) -> FloatArray:
        """Sample times k / rate_hz up to the end of the window, (N,)."""
        n = int(math.floor(self.duration_s * self.rate_hz + 1e-9)) + 1
        return np.arange(n) / self.rate_hz

    def window(self, t_s: FloatArray) -> NDArray[np.bool_]:
        """Which samples lie in the analysis window."""
        return t_s >= self.window_start_s - 1e-9


def run_timing(omega_radps: float, rate_hz: float) -> RunTiming:
    """Return the whole-period timing of a run at ``omega_radps``."""
    period = 2.0 * math.pi / omega_radps

    def periods(min_s: float, at_least: int) -> int:
        return max(at_least, math.ceil(min_s / period - 1e-9))

    return RunTiming(omega_radps, periods(MIN_FADE_S, 1), periods(MIN_SETTLE_S, 1),
                     periods(MIN_ANALYSIS_S, MIN_PERIODS_ANALYSED), float(rate_hz))


def sine_signal(t_s: ArrayLike, amplitude: float, omega_radps: float, fade_s: float
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """
    Return u, du/dt, d2u/dt2 of ``A e(t) sin(omega t)``, each (N,).

    e(t) = (1 - cos(pi t / fade_s)) / 2 for t < fade_s, then 1: the raised-cosine fade-in.
    """
    t = np.asarray(t_s, dtype=np.float64)
    fading = t < fade_s
    c = math.pi / fade_s
    e = np.where(fading, 0.5 * (1.0 - np.cos(c * t)), 1.0)
    de = np.where(fading, 0.5 * c * np.sin(c * t), 0.0)
    dde = np.where(fading, 0.5 * c * c * np.cos(c * t), 0.0)
    sn, cs = np.sin(omega_radps * t), np.cos(omega_radps * t)
    w = omega_radps
    u = amplitude * e * sn
    du = amplitude * (de * sn + e * w * cs)
    ddu = amplitude * (dde * sn + 2.0 * de * w * cs - e * w * w * sn)
    return u, du, ddu


@dataclass(frozen=True)
class OmctRun:
    """
    One run's input: the aircraft motion at the PRP and the cueing input at the cg.

    ``time_s`` (N,); ``u`` (N,) the test input (rad or m/s^2); ``f_cg_mps2``,
    ``omega_body_radps``, ``omega_dot_body_radps2`` (N, 3): the cueing pipeline's
    input; ``f_prp_mps2`` (N, 3) the specific force at the PRP; ``window`` (N,) bool.
    ``signal(t)`` returns (u, du, ddu) at any times (for systems under test that are
    defined on the input itself).
    """

    test: OmctTest
    omega_radps: float
    amplitude: float
    timing: RunTiming
    time_s: FloatArray
    u: FloatArray
    f_prp_mps2: FloatArray
    f_cg_mps2: FloatArray
    omega_body_radps: FloatArray
    omega_dot_body_radps2: FloatArray
    window: NDArray[np.bool_]
    signal: Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


def make_run(params: MotionCueingParams, test: OmctTest, omega_radps: float, amplitude: float,
             reference_point_m: ArrayLike = (0.0, 0.0, 0.0)) -> OmctRun:
    """Build the input of one run (aircraft motion at the PRP -> cueing input at the cg)."""
    timing = run_timing(omega_radps, params.rate_hz)
    t = timing.time_s()
    fade = timing.fade_s

    def signal(tt: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return sine_signal(tt, amplitude, omega_radps, fade)

    u, du, ddu = signal(t)
    g = params.gravity_mps2
    n = t.size
    euler, euler_rate, euler_acc = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    f_prp = np.zeros((n, 3))
    f_prp[:, 2] = -g
    if test.input_kind == _ROT:
        euler[:, test.input_axis] = u
        euler_rate[:, test.input_axis] = du
        euler_acc[:, test.input_axis] = ddu
        r_bp = rotation_base_platform(euler[:, 0], euler[:, 1], euler[:, 2])
        # pure rotation about the PRP: f = R^T (0, 0, -g), the consistent gravity component
        f_prp = np.einsum('nji,j->ni', r_bp, np.array([0.0, 0.0, -g]))
    else:
        f_prp[:, test.input_axis] += u
    omega = body_rates_from_euler_rates(euler, euler_rate)
    omega_dot = body_angular_acceleration(euler, euler_rate, euler_acc)
    # eq. 2-9 inverted along cg -> PRP (lever arm to the centroid plus the PRP offset)
    lever = np.asarray(params.input.lever_arm_m) + np.asarray(reference_point_m, dtype=float)
    f_cg = 2.0 * f_prp - centroid_specific_force(f_prp, omega, omega_dot, lever)
    return OmctRun(test=test, omega_radps=float(omega_radps), amplitude=float(amplitude),
                   timing=timing, time_s=t, u=u, f_prp_mps2=f_prp, f_cg_mps2=f_cg,
                   omega_body_radps=omega, omega_dot_body_radps2=omega_dot,
                   window=timing.window(t), signal=signal)


@dataclass(frozen=True)
class SystemResponse:
    """What a motion system did in one run: achieved pose (N, 6) and stroke use."""

    pose: FloatArray
    max_extension_m: float = 0.0
    clamped: bool = False


MotionSystem = Callable[[MotionCueingParams, OmctRun], SystemResponse]


def closed_loop_response(params: MotionCueingParams, run: OmctRun) -> SystemResponse:
    """
    Run the offline closed loop of :mod:`motion_cueing.offline.simulation` on ``run``.

    Same timing as the simulation and the nodes: sample k at k / rate_hz, one
    ``CueingPipeline.step`` of 1 / rate_hz with the exact angular acceleration, the
    actuators then move under that command; the pose of sample k is solved from the
    actuator extensions measured at t_k, to FK_TOLERANCE_M (NaN where it does not
    converge). Only the window's poses are solved (the others are NaN).
    """
    pipeline = CueingPipeline(params)
    geometry = params.platform
    actuators = ActuatorModel(geometry, pipeline.quiescent_extensions_m)
    dt = 1.0 / params.rate_hz
    n = run.time_s.size
    feedback = np.empty((n, 6))
    command_pose = np.zeros((n, 6))
    max_ext, clamped = 0.0, False
    for k in range(n):
        out = pipeline.step(run.f_cg_mps2[k], run.omega_body_radps[k], dt,
                            run.omega_dot_body_radps2[k])
        feedback[k] = actuators.step(out.extensions_command_m, dt)
        command_pose[k] = out.pose_command
        max_ext = max(max_ext, float(np.max(np.abs(out.extensions_command_m))))
        clamped = clamped or bool(np.any(out.extensions_clamped))
    # All window samples in one vectorised solve (a per-sample solve costs 3-5 times the
    # cueing step), each started from the command it answers, converged to
    # FK_TOLERANCE_M: so tight that the start does not matter (the node path, which
    # warm-starts from the previous pose, agrees to round-off).
    pose = np.full((n, 6), np.nan)
    idx = np.flatnonzero(run.window)
    sol = solve_poses(feedback[idx], geometry, initial_pose=command_pose[np.maximum(idx - 1, 0)],
                      tolerance_m=FK_TOLERANCE_M)
    pose[idx] = sol.pose
    return SystemResponse(pose=pose, max_extension_m=max_ext, clamped=clamped)


# ------------------------------------------------------------------------ analysis

def _basis(t_s: FloatArray, omega: float, harmonics: int) -> FloatArray:
    """Columns [1, cos(k w t), sin(k w t) for k = 1..K], (N, 2K + 1)."""
    k = np.arange(1, harmonics + 1)
    arg = np.outer(t_s, k * omega)
    return np.hstack([np.ones((t_s.size, 1)), np.cos(arg), np.sin(arg)])


def harmonics_for(omega_radps: float, rate_hz: float, n_samples: int) -> int:
    """Return the pose fit's harmonics: <= MAX_HARMONICS, below 0.9 Nyquist, < N / 4."""
    nyquist = math.pi * rate_hz
    return int(max(1, min(MAX_HARMONICS, math.floor(0.9 * nyquist / omega_radps),
                          (n_samples - 1) // 4)))


def fourier_fit(t_s: FloatArray, y: FloatArray, omega: float, harmonics: int
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """
    Least-squares Fourier fit of y (N, M) over t (N,); return (fit, d/dt, d2/dt2, residual).

    Exact derivatives of the fitted series; the residual is y - fit.
    """
    basis = _basis(t_s, omega, harmonics)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    k = np.arange(1, harmonics + 1) * omega
    arg = np.outer(t_s, k)
    cos, sin = np.cos(arg), np.sin(arg)
    a, b = coef[1:harmonics + 1], coef[harmonics + 1:]
    fit = basis @ coef
    d1 = (-sin * k) @ a + (cos * k) @ b
    d2 = (-cos * k * k) @ a + (-sin * k * k) @ b
    return fit, d1, d2, y - fit


def sine_fit(t_s: FloatArray, y: FloatArray, omega: float) -> tuple[complex, float]:
    """
    Return (complex amplitude Y, distortion) of y (N,) at omega.

    y ~ c + |Y| sin(omega t + arg Y) by least squares; distortion = RMS of y minus
    its mean and fundamental, over the RMS of y minus its mean.
    """
    basis = _basis(t_s, omega, 1)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    c0, a, b = coef
    ac = y - np.mean(y)
    rest = y - basis @ coef
    total = float(np.sqrt(np.mean(ac * ac)))
    distortion = float(np.sqrt(np.mean(rest * rest)) / total) if total > 0.0 else 0.0
    return complex(b, a), distortion  # b sin + a cos = |Y| sin(wt + atan2(a, b))


def analyse(params: MotionCueingParams, run: OmctRun, response: SystemResponse,
            reference_point_m: ArrayLike = (0.0, 0.0, 0.0)) -> dict[str, Any]:
    """Return gain, phase (deg), distortion and diagnostics of one run."""
    t = run.time_s[run.window]
    pose = response.pose[run.window]
    if not np.all(np.isfinite(pose)):
        raise OmctError(f'test {run.test.number} at {run.omega_radps:.3g} rad/s: the '
                        'achieved pose could not be solved in the analysis window')
    test = run.test
    n_harm = harmonics_for(run.omega_radps, run.timing.rate_hz, t.size)
    fit, d1, d2, resid = fourier_fit(t, pose, run.omega_radps, n_harm)
    # RMS residual over the peak-to-peak motion, translations and angles apart, each
    # over at least 1e-9 (m or rad): DOF that only move by round-off must not count
    rms, ptp = np.sqrt(np.mean(resid * resid, axis=0)), np.ptp(fit, axis=0)
    nonperiodic = max(float(np.max(rms[g]) / max(float(np.max(ptp[g])), 1e-9))
                      for g in (slice(0, 3), slice(3, 6)))
    if test.output_kind == _ROT:
        y = pose[:, 3 + test.output_axis]
    else:
        f = cab_specific_force(fit, d1, d2, reference_point_m, params.gravity_mps2)
        y = f[:, test.output_axis] + (params.gravity_mps2 if test.output_axis == 2 else 0.0)
    amp, distortion = sine_fit(t, y, run.omega_radps)
    ratio = amp / run.amplitude  # the input is amplitude * sin(omega t) in the window
    return {'gain': abs(ratio), 'phase_rad': math.atan2(ratio.imag, ratio.real),
            'distortion': distortion, 'nonperiodic_residual': nonperiodic,
            'max_extension_m': response.max_extension_m, 'clamped': response.clamped,
            'complex_response': ratio}


# ------------------------------------------------------------------------ driver

def phase_branch(phase_deg: ArrayLike) -> FloatArray:
    """
    Return an unwrapped phase curve (deg) moved by whole turns so its mean is in [-180, 180].

    Unwrapping fixes a curve only up to whole turns; this picks the turn that keeps the
    curve nearest zero on average (a third-order high-pass then starts near +270 deg,
    a curve that is nearly the same at two amplitudes is drawn on the same branch).
    """
    ph = np.asarray(phase_deg, dtype=np.float64)
    return ph - 360.0 * np.round(np.mean(ph) / 360.0)


def with_algorithm(params: MotionCueingParams, algorithm: str) -> MotionCueingParams:
    """Return ``params`` with ``cueing.algorithm`` set to ``algorithm``."""
    if algorithm not in CUEING_ALGORITHMS:
        raise OmctError(f'algorithm must be one of {", ".join(CUEING_ALGORITHMS)}, '
                        f'got {algorithm!r}')
    return replace(params, cueing=replace(params.cueing, algorithm=algorithm))


def _one(job: tuple[MotionCueingParams, tuple[int, ...], float, float, tuple[float, ...]]
         ) -> list[dict[str, Any]]:
    """Run one input through the closed loop; analyse it for every test sharing it."""
    params, numbers, omega, amplitude, ref = job
    run = make_run(params, omct_test(numbers[0]), omega, amplitude, ref)
    response = closed_loop_response(params, run)
    return [analyse(params, replace(run, test=omct_test(n)), response, ref) for n in numbers]


def _parse_tests(tests: Iterable[int] | None) -> list[OmctTest]:
    numbers = list(range(1, 11)) if tests is None else [int(n) for n in tests]
    if not numbers:
        raise OmctError('no OMCT test selected')
    return [omct_test(n) for n in dict.fromkeys(numbers)]


def run_omct(params: MotionCueingParams, algorithm: str = 'adaptive',
             tests: Iterable[int] | None = None, amplitude_scale: float = 1.0, *,
             frequencies_radps: Sequence[float] | None = None, workers: int = 1,
             system: MotionSystem | None = None,
             reference_point_m: ArrayLike = (0.0, 0.0, 0.0),
             scheduler: str | None = None) -> dict[str, Any]:
    """
    Run the OMCT; return ``{algorithm: {"<test>": {...}}}`` (the omct.json content).

    ``algorithm``: 'adaptive', 'classical', 'mpc', 'both' (adaptive and classical) or
    'all' (the three). ``tests``: test numbers 1 .. 10
    (default all). ``amplitude_scale`` multiplies every input amplitude.
    ``frequencies_radps``: default the twelve OMCT frequencies. ``workers``: processes
    for the offline closed loop. ``system``: a motion system to test instead of the
    closed loop (``(params, run) -> SystemResponse``, like :func:`closed_loop_response`; runs
    in this process). ``scheduler``: a Dask scheduler address; the offline runs go to
    its workers instead of local processes (the same numbers). Each test entry
    holds name, frequencies_radps, input_amplitude, gain, phase_deg (unwrapped over
    frequency, :func:`phase_branch`), distortion, input, output, gain_units,
    nonperiodic_residual, max_extension_m, clamped; tests 7 and 8 (rotation -> specific
    force) also ``aircraft_gain`` (g: the aircraft's own response, the tilted gravity
    of its rotation at the PRP) and ``gain_relative_to_g`` (gain / g, 1 = a 1:1 cue).
    """
    algorithms = (['adaptive', 'classical'] if algorithm == 'both'
                  else list(CUEING_ALGORITHMS) if algorithm == 'all' else [algorithm])
    selected = _parse_tests(tests)
    scale = float(amplitude_scale)
    if not (math.isfinite(scale) and scale > 0.0):
        raise OmctError(f'amplitude_scale must be > 0, got {amplitude_scale}')
    omegas = FREQUENCIES_RADPS if frequencies_radps is None else np.asarray(
        frequencies_radps, dtype=np.float64)
    if omegas.ndim != 1 or omegas.size == 0 or not np.all(np.isfinite(omegas) & (omegas > 0)):
        raise OmctError('frequencies must be positive numbers')
    ref = tuple(float(v) for v in np.asarray(reference_point_m, dtype=float).reshape(3))
    out: dict[str, Any] = {}
    for alg in algorithms:
        p = with_algorithm(params, alg)
        # Tests with the same input (1 and 7, 2 and 8, 4 and 9, 5 and 10) share one run.
        groups: dict[tuple[str, int], list[int]] = {}
        for test in selected:
            groups.setdefault((test.input_kind, test.input_axis), []).append(test.number)
        jobs = [(p, tuple(numbers), float(w), input_amplitude(omct_test(numbers[0]),
                                                              float(w), scale), ref)
                for numbers in groups.values() for w in omegas]
        if system is not None:
            done = []
            for job in jobs:
                run = make_run(p, omct_test(job[1][0]), job[2], job[3], ref)
                response = system(p, run)
                done.append([analyse(p, replace(run, test=omct_test(n)), response, ref)
                             for n in job[1]])
        elif scheduler is not None:
            from motion_cueing.cluster import run_ordered

            done = run_ordered(scheduler, _one, jobs)
        elif workers > 1 and len(jobs) > 1:
            # Workers that leave Ctrl-C to this process (no traceback from each of them).
            with WorkerPool(max_workers=int(workers)) as pool:
                done = list(pool.map(_one, jobs))
        else:
            done = [_one(job) for job in jobs]
        by_test: dict[int, list[dict[str, Any]]] = {}
        for job, analysed in zip(jobs, done):
            for number, one in zip(job[1], analysed):
                one['input_amplitude'] = job[3]
                by_test.setdefault(number, []).append(one)
        per_test: dict[str, Any] = {}
        for test in selected:
            res = by_test[test.number]
            phase = phase_branch(np.degrees(np.unwrap([r['phase_rad'] for r in res])))
            per_test[str(test.number)] = {
                'name': test.name,
                'frequencies_radps': [float(w) for w in omegas],
                'input_amplitude': [float(r['input_amplitude']) for r in res],
                'gain': [float(r['gain']) for r in res],
                'phase_deg': [float(v) for v in phase],
                'distortion': [float(r['distortion']) for r in res],
                'input': test.input_label,
                'output': test.output_label,
                'gain_units': test.gain_units,
                'nonperiodic_residual': [float(r['nonperiodic_residual']) for r in res],
                'max_extension_m': [float(r['max_extension_m']) for r in res],
                'clamped': [bool(r['clamped']) for r in res],
            }
            if test.input_kind == _ROT and test.output_kind == _SF:
                # The input rotation carries its gravity component: the aircraft itself
                # feels g (m/s^2) per rad at the PRP (small angles), so this is the
                # simulator's cue relative to the airplane's.
                g = float(p.gravity_mps2)
                per_test[str(test.number)]['aircraft_gain'] = g
                per_test[str(test.number)]['gain_relative_to_g'] = [
                    float(r['gain']) / g for r in res]
        out[alg] = per_test
    return out


__all__ = ['FREQUENCIES_RADPS', 'OMCT_TESTS', 'OmctError', 'OmctRun', 'OmctTest',
           'SystemResponse', 'analyse', 'closed_loop_response', 'input_amplitude',
           'make_run', 'omct_test', 'phase_branch', 'run_omct', 'run_timing', 'sine_fit',
           'with_algorithm']
