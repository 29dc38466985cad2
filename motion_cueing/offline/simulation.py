# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Offline closed loop of the motion system (seed Fig. 2.5 / 3.9), without ROS.

test signal -> :meth:`CueingPipeline.step` (input, cueing, actuator extension
transformation) -> :class:`ActuatorModel` (eq. 2-73) -> inverse transformation
(``kinematics.solve_poses``, seed 3.3.1, warm-started from the previous pose).

Timing: sample k is at ``t_k = k / rate_hz``; its output is ``step(u_k, 1 / rate_hz)``
(every step, the first included, integrates the new sample over one period), and
the actuators then move for one period under that command. A node stepping with
the same dt over the same inputs reproduces the commands exactly.

:func:`run_samples` runs given samples with given steps (also irregular ones).
With inputs known in advance the whole loop runs compiled when the cueing
algorithm has a kernel (:mod:`motion_cueing.model.cueing_kernels`): the same commands as
the step-by-step loop to the last bit, poses to round-off.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.model.actuator_model import ActuatorModel
from motion_cueing.model.cueing import (CueingInputError, CueingPipeline, CueingStateError,
                                        GAIN_NAMES, kernel_tilt_rate, MAX_DT_S)
from motion_cueing.model.kinematics import solve_poses
from motion_cueing.model.params import DOF_NAMES, MotionCueingParams
from motion_cueing.flight.signals import case_signal, SignalSource

FloatArray = NDArray[np.float64]


#: Inverse transformation settings of the closed loop (kinematics.solve_poses defaults).
FK_TOLERANCE_M = 1e-11
FK_MAX_ITERATIONS = 30


class SimulationError(ValueError):
    """The simulation cannot run with these arguments."""


@dataclass(frozen=True)
class SimulationResult:
    """
    Every signal of one offline run, one row per sample (N samples).

    time_s (N,); f_cg, f_centroid, f_scaled, a_inertial (N, 3) m/s^2 (body FRD, body
    FRD, body FRD, motion_base_ned); omega_body, omega_scaled, euler_rates_input
    (N, 3) rad/s; platform_acceleration (N, 3) [Xdd, Ydd, Zdd] m/s^2; pose_command,
    pose (N, 6) [x, y, z, roll, pitch, yaw] m, rad (pose: from the simulated
    actuators by the inverse transformation, NaN where it did not converge);
    extensions_command, extensions_feedback (N, 6) m; tilt_target (N, 2) [roll,
    pitch] rad; gains (N, 6) in ``GAIN_NAMES`` order; clamped (N, 6) bool;
    fk_converged (N,) bool; tilt_rate (N, 2) [roll, pitch] rad/s, the tilt
    coordination's part of the commanded attitude rate (``CueingOutput.tilt_rate_radps``).
    """

    name: str
    rate_hz: float
    command_stroke_m: float
    time_s: FloatArray
    f_cg: FloatArray
    omega_body: FloatArray
    f_centroid: FloatArray
    f_scaled: FloatArray
    omega_scaled: FloatArray
    a_inertial: FloatArray
    euler_rates_input: FloatArray
    platform_acceleration: FloatArray
    pose_command: FloatArray
    extensions_command: FloatArray
    extensions_feedback: FloatArray
    pose: FloatArray
    tilt_target: FloatArray
    gains: FloatArray
    clamped: NDArray[np.bool_]
    fk_converged: NDArray[np.bool_]
    #: (N, 3) specific force at the pilot's eye point, body FRD, m/s^2: from a flight
    #: model that has it (JSBSim a-pilot), else the cg specific force (a test signal
    #: is the specific force felt).
    f_pilot: FloatArray | None = None
    tilt_rate: FloatArray | None = None
    #: The algorithm's own counters at the end of the run
    #: (:meth:`CueingPipeline.diagnostics`: the MPC's mode and solver failures; {} for
    #: the filters).
    cueing_diagnostics: dict[str, Any] = field(default_factory=dict)


def run_signal(params: MotionCueingParams, signal: SignalSource, rate_hz: float,
               duration_s: float, command_stroke_m: float | None = None, *,
               name: str = 'signal', compiled: bool = True) -> SimulationResult:
    """
    Run the closed loop on ``signal`` for ``duration_s`` at ``rate_hz``.

    ``command_stroke_m``: half stroke of the command clamp (None: usable stroke).
    ``compiled``: the compiled closed loop if the algorithm has a kernel (False:
    the step-by-step numpy reference; both give the same numbers to 1e-12).
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise SimulationError(f'rate_hz must be > 0, got {rate_hz}')
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise SimulationError(f'duration_s must be > 0, got {duration_s}')
    n = int(round(duration_s * rate_hz))
    if n < 1:
        raise SimulationError('duration_s is shorter than one sample')
    t = np.arange(n) / rate_hz
    f_cg, omega = signal(t)
    pilot_source = getattr(signal, 'pilot_specific_force', None)
    f_pilot = (np.asarray(pilot_source(t), dtype=np.float64) if callable(pilot_source)
               else None)
    return run_samples(params, t, f_cg, omega, np.full(n, 1.0 / rate_hz),
                       command_stroke_m=command_stroke_m, name=name, rate_hz=rate_hz,
                       compiled=compiled, f_pilot_body_mps2=f_pilot)


def run_samples(params: MotionCueingParams, time_s: ArrayLike, f_cg_body_mps2: ArrayLike,
                omega_body_radps: ArrayLike, dt_s: ArrayLike,
                omega_dot_body_radps2: ArrayLike | None = None, *,
                command_stroke_m: float | None = None, name: str = 'samples',
                rate_hz: float | None = None, compiled: bool = True,
                f_pilot_body_mps2: ArrayLike | None = None) -> SimulationResult:
    """
    Run the closed loop over given input samples (N,) whose steps are known.

    Sample k is ``CueingPipeline.step(f_cg[k], omega[k], dt_s[k], omega_dot[k])``
    then the actuators move ``dt_s[k]`` (module docstring). ``time_s`` (N,) is
    recorded as given; ``f_cg_body_mps2``, ``omega_body_radps`` (N, 3);
    ``omega_dot_body_radps2`` (N, 3) or None, a row with a NaN meaning "not
    measured" (backward difference), as the node does for a stale one. ``rate_hz``
    is recorded (None: 1 / median dt) and is the nominal rate of the pipeline (the MPC's
    control period is 1 / rate_hz). With ``compiled`` and an algorithm that has
    a kernel the whole loop runs compiled (:mod:`motion_cueing.model.cueing_kernels`),
    else step by step; the commands are the same as the step's to the last bit and
    the solved poses to round-off. ``f_pilot_body_mps2`` (N, 3): the airplane's specific
    force at the pilot's eye point, recorded as given (None: the cg's).
    """
    t = np.asarray(time_s, dtype=np.float64).reshape(-1)
    n = t.size
    f_cg = np.ascontiguousarray(f_cg_body_mps2, dtype=np.float64)
    omega = np.ascontiguousarray(omega_body_radps, dtype=np.float64)
    dts = np.ascontiguousarray(dt_s, dtype=np.float64).reshape(-1)
    if n < 1 or f_cg.shape != (n, 3) or omega.shape != (n, 3) or dts.shape != (n,):
        raise SimulationError(f'need N >= 1 samples: time (N,), f_cg and omega (N, 3), dt '
                              f'(N,); got {t.shape}, {f_cg.shape}, {omega.shape}, '
                              f'{dts.shape}')
    if omega_dot_body_radps2 is None:
        omega_dot = np.full((n, 3), np.nan)
    else:
        omega_dot = np.ascontiguousarray(omega_dot_body_radps2, dtype=np.float64)
        if omega_dot.shape != (n, 3):
            raise SimulationError(f'omega_dot must be (N, 3), got {omega_dot.shape}')
    has_wd = np.all(np.isfinite(omega_dot), axis=1)
    rate = float(rate_hz) if rate_hz is not None else 1.0 / float(np.median(dts))
    pipeline = CueingPipeline(params, command_stroke_m=command_stroke_m, compiled=compiled,
                              rate_hz=rate)
    if pipeline.compiled:
        rec = _run_compiled(pipeline, f_cg, omega, omega_dot, has_wd, dts)
    else:
        rec = _run_steps(pipeline, f_cg, omega, omega_dot, has_wd, dts)
    f_pilot = (np.array(f_cg) if f_pilot_body_mps2 is None
               else np.asarray(f_pilot_body_mps2, dtype=np.float64).reshape(n, 3))
    return SimulationResult(name=name, rate_hz=rate, command_stroke_m=pipeline.command_stroke_m,
                            time_s=t, f_cg=f_cg, omega_body=omega, f_pilot=f_pilot,
                            cueing_diagnostics=pipeline.diagnostics(), **rec)


def _run_steps(pipeline: CueingPipeline, f_cg: FloatArray, omega: FloatArray,
               omega_dot: FloatArray, has_wd: NDArray[np.bool_], dts: FloatArray
               ) -> dict[str, Any]:
    """Run the closed loop one CueingPipeline.step at a time (the reference)."""
    n = dts.size
    geometry = pipeline.geometry
    ik = pipeline.params.inverse_kinematics
    actuators = ActuatorModel(geometry, pipeline.quiescent_extensions_m)

    def buf(width: int) -> FloatArray:
        return np.zeros((n, width))

    rec: dict[str, Any] = {k: buf(3) for k in ('f_centroid', 'f_scaled', 'omega_scaled',
                                               'a_inertial', 'euler_rates_input',
                                               'platform_acceleration')}
    rec.update({k: buf(6) for k in ('pose_command', 'extensions_command',
                                    'extensions_feedback', 'pose', 'gains')})
    tilt = buf(2)
    tilt_rate = buf(2)
    clamped = np.zeros((n, 6), dtype=bool)
    converged = np.zeros(n, dtype=bool)
    pose_prev = np.zeros(6)
    for k in range(n):
        out = pipeline.step(f_cg[k], omega[k], float(dts[k]),
                            omega_dot[k] if has_wd[k] else None)
        ext_fb = actuators.step(out.extensions_command_m, float(dts[k]))
        sol = solve_poses(ext_fb, geometry, initial_pose=pose_prev,
                          tolerance_m=FK_TOLERANCE_M, max_iterations=FK_MAX_ITERATIONS,
                          max_jump_m=ik.max_jump_m, max_jump_rad=ik.max_jump_rad)
        rec['f_centroid'][k] = out.f_centroid_mps2
        rec['f_scaled'][k] = out.f_scaled_mps2
        rec['omega_scaled'][k] = out.omega_scaled_radps
        rec['a_inertial'][k] = out.a_inertial_mps2
        rec['euler_rates_input'][k] = out.euler_rates_input_radps
        rec['platform_acceleration'][k] = out.platform_acceleration_mps2
        rec['pose_command'][k] = out.pose_command
        rec['extensions_command'][k] = out.extensions_command_m
        rec['extensions_feedback'][k] = ext_fb
        rec['pose'][k] = sol.pose
        rec['gains'][k] = out.gains
        tilt[k] = out.tilt_target_rad
        tilt_rate[k] = out.tilt_rate_radps
        clamped[k] = out.extensions_clamped
        converged[k] = bool(sol.converged)
        if converged[k]:
            pose_prev = sol.pose
    rec.update(tilt_target=tilt, tilt_rate=tilt_rate, clamped=clamped,
               fk_converged=converged)
    return rec


def _run_compiled(pipeline: CueingPipeline, f_cg: FloatArray, omega: FloatArray,
                  omega_dot: FloatArray, has_wd: NDArray[np.bool_], dts: FloatArray
                  ) -> dict[str, Any]:
    """Run the same closed loop as :func:`_run_steps` in one compiled call."""
    from motion_cueing.model import cueing_kernels as ck

    n = dts.size
    for k in range(n):  # the checks of CueingPipeline.step, before anything runs
        if not (math.isfinite(dts[k]) and 0.0 < dts[k] <= MAX_DT_S):
            raise CueingInputError(f'dt_s must be in (0, {MAX_DT_S}] s, got {dts[k]} '
                                   f'(sample {k})')
    kernel = pipeline._kernel
    out = np.zeros((n, ck.OUT_SIZE))
    clamped = np.zeros((n, 6), dtype=np.bool_)
    ext_fb = np.zeros((n, 6))
    pose = np.zeros((n, 6))
    converged = np.zeros(n, dtype=np.bool_)
    bad = kernel.run(f_cg, omega, np.where(has_wd[:, None], omega_dot, 0.0), has_wd, dts,
                     pipeline.state, kernel.algorithm_params, pipeline._pipeline_params,
                     out, clamped, ext_fb, pose, converged, FK_TOLERANCE_M,
                     FK_MAX_ITERATIONS)
    if bad >= 0:
        if not (np.all(np.isfinite(f_cg[bad])) and np.all(np.isfinite(omega[bad]))):
            raise CueingInputError(f'input of sample {bad} is not finite')
        raise CueingStateError(f'cueing state became non-finite at sample {bad}')

    def cols(at: int, width: int) -> FloatArray:
        return np.ascontiguousarray(out[:, at:at + width])

    return {'f_centroid': cols(ck.O_FC, 3), 'f_scaled': cols(ck.O_FS, 3),
            'omega_scaled': cols(ck.O_WS, 3), 'a_inertial': cols(ck.O_AI, 3),
            'euler_rates_input': cols(ck.O_RATES, 3),
            'platform_acceleration': cols(ck.O_ACC, 3),
            'pose_command': cols(ck.O_POSE, 6), 'extensions_command': cols(ck.O_EXT, 6),
            'extensions_feedback': ext_fb, 'pose': pose, 'gains': cols(ck.O_GAINS, 6),
            'tilt_target': cols(ck.O_TILT, 2), 'clamped': clamped,
            'fk_converged': converged,
            'tilt_rate': kernel_tilt_rate(pipeline.washout, cols(ck.O_AI, 3))}


def run_case(params: MotionCueingParams, case_name: str, *,
             duration_s: float | None = None) -> SimulationResult:
    """
    Run seed test case ``case_name`` ('1', '1A', '1B') at the case rate.

    ``duration_s`` overrides the case duration. Unknown names raise ``ParamsError``.
    """
    case = params.case(case_name)
    stroke = case.command_stroke_m if case.command_stroke_m > 0.0 else None
    return run_signal(params, case_signal(case, params), case.rate_hz,
                      case.duration_s if duration_s is None else float(duration_s),
                      stroke, name=case.name)


_AXES = ('x', 'y', 'z')
_POSE_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')


def csv_columns() -> list[str]:
    """Return the column names of :func:`write_csv`, units in the names."""
    cols = ['time_s']
    for field_name, unit in (('f_cg', 'mps2'), ('omega_body', 'radps'),
                             ('f_centroid', 'mps2'), ('f_scaled', 'mps2'),
                             ('omega_scaled', 'radps'), ('a_inertial', 'mps2')):
        cols += [f'{field_name}_{ax}_{unit}' for ax in _AXES]
    cols += [f'euler_rate_input_{d}_radps' for d in ('roll', 'pitch', 'yaw')]
    cols += [f'platform_acceleration_{ax}_mps2' for ax in _AXES]
    for field_name in ('pose_command', 'pose'):
        cols += [f'{field_name}_{d}_{u}' for d, u in zip(DOF_NAMES, _POSE_UNITS)]
    cols += ['tilt_target_roll_rad', 'tilt_target_pitch_rad']
    cols += [f'extension_command_{i}_m' for i in range(1, 7)]
    cols += [f'extension_feedback_{i}_m' for i in range(1, 7)]
    cols += [f'clamped_{i}' for i in range(1, 7)]
    cols += [f'gain_{g}' for g in GAIN_NAMES]
    cols += ['fk_converged']
    cols += [f'pilot_f_{ax}_mps2' for ax in _AXES]
    return cols


def result_table(result: SimulationResult) -> FloatArray:
    """Return every signal as one (N, len(csv_columns())) array (booleans as 0/1)."""
    parts = [result.time_s[:, None], result.f_cg, result.omega_body, result.f_centroid,
             result.f_scaled, result.omega_scaled, result.a_inertial,
             result.euler_rates_input, result.platform_acceleration, result.pose_command,
             result.pose, result.tilt_target, result.extensions_command,
             result.extensions_feedback, result.clamped.astype(np.float64), result.gains,
             result.fk_converged.astype(np.float64)[:, None],
             result.f_cg if result.f_pilot is None else result.f_pilot]
    return np.hstack(parts)


def write_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write every signal of ``result`` to ``path`` (one header row); return the path."""
    path = Path(path)
    table = result_table(result)
    cols = csv_columns()
    assert table.shape[1] == len(cols)
    bool_cols = {i for i, c in enumerate(cols) if c.startswith('clamped_')
                 or c == 'fk_converged'}
    with path.open('w', newline='') as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for row in table:
            writer.writerow([str(int(v)) if i in bool_cols else repr(float(v))
                             for i, v in enumerate(row)])
    return path


__all__ = ['SimulationError', 'SimulationResult', 'run_case', 'run_samples', 'run_signal',
           'write_csv', 'csv_columns', 'result_table']
