# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The motion cueing component as one object with one step function (seed 2.2.1 .. 2.2.3).

:meth:`CueingPipeline.step` chains: the input transform (eq. 2-9/2-10), the input
clamps and scaling (2.2.2.1, eq. 2-13/2-14), the frame transformations
(2-15 .. 2-27), the four adaptive washout channels (2-28 .. 2-66) integrated by one
second-order Adams-Bashforth-Moulton step (2.2.2.4), and the actuator extension
transformation (2-69/2-70) clamped to the command stroke. The offline simulation
and the ROS cueing node both call this same function, so the same input sequence
gives the same commands to the last bit.

Input inside a step (``input_hold``): ``first_order`` reconstructs the input
linearly from the previous sample to the new one (f_cg, omega and the angular
acceleration; without a measured one, the angular acceleration over the step is
the slope of the reconstructed rates, the backward difference), so the predictor
sees the input at the start of the step and the corrector at its end, and the
pose is second order in the step size. ``zero_order`` holds the new sample over
the step, as the seed does (first order). A step without a previous sample (the
first, or after :meth:`CueingPipeline.reset`) holds. A gap split into sub-steps
interpolates at every sub-step boundary.

Two implementations of the step give the same numbers (to 1e-12, tested): the
compiled kernel of the algorithm (:mod:`motion_cueing.model.cueing_kernels`, numba),
used when the algorithm has one, and the numpy modules, which are the reference
and the path of an algorithm without a kernel (``compiled=False`` forces it).

``cueing.algorithm: mpc`` (:mod:`motion_cueing.model.mpc`) replaces the clamps,
scaling, frame transformations and washout by the model-predictive controller, fed
with the airplane pilot's specific force (eq. 2-9 from the cg along
``input.lever_arm_m + perception.head_position_m``, the evaluation's airplane pilot)
and the body rates; the extension transformation and its clamp stay. After
``mpc.failure_limit_s`` of solver failures in a row it falls back (``mpc.fallback``):
``settle`` commands the bounded return to the null pose of
:mod:`motion_cueing.model.settle` and then runs the adaptive washout from there;
``adaptive`` runs the adaptive washout at once from the current pose and velocity.
:meth:`CueingPipeline.reset` and :meth:`CueingPipeline.engage_from_pose` return to the
MPC. :meth:`CueingPipeline.diagnostics` reports the mode and the solver's counters.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.model.input_transform import (angular_acceleration_backward,
                                                 centroid_specific_force)
from motion_cueing.model.integrator import ABM2History, abm2_step
from motion_cueing.model.kinematics import (actuator_extensions, quiescent_extension,
                                            rotation_base_platform)
from motion_cueing.model.params import MotionCueingParams
from motion_cueing.model.scaling import scale_inputs
from motion_cueing.model.classical_washout import ClassicalWashout
from motion_cueing.model.washout import AdaptiveWashout, STATE_SIZE

if TYPE_CHECKING:
    from motion_cueing.model.mpc import MPCCueing
    from motion_cueing.model.settle import SettleTrajectory

FloatArray = NDArray[np.float64]

GAIN_NAMES = ('lambda_x', 'delta_x', 'lambda_y', 'delta_y', 'eta_z', 'eta_psi')

#: Longest integration step, s. A longer dt (a gap between messages) is split into
#: equal sub-steps (the input held or interpolated as ``input_hold`` says), so a late
#: message cannot make the explicit predictor unstable. 15 Hz and 30 Hz steps are
#: never split.
MAX_SUBSTEP_S = 0.1
#: Longest dt accepted by :meth:`CueingPipeline.step`, s.
MAX_DT_S = 10.0


#: Bounds of the settle that ``mpc.fallback: settle`` commands, per DOF (m/s, rad/s;
#: m/s^2, rad/s^2): the cueing node's default settle bounds.
FALLBACK_SETTLE_VELOCITY_MAX = (0.5, 0.5, 0.5, 0.25, 0.25, 0.25)
FALLBACK_SETTLE_ACCELERATION_MAX = (0.6, 0.6, 0.6, 0.3, 0.3, 0.3)
#: Modes of the ``mpc`` algorithm (:meth:`CueingPipeline.diagnostics`).
MPC_MODES = ('mpc', 'settle', 'adaptive')

_ZERO3 = np.zeros(3)
_ZERO_STATE = np.zeros(STATE_SIZE)
_ZERO_LAST = np.zeros(9)


class CueingInputError(ValueError):
    """Input to the cueing pipeline is unusable (non-finite, wrong shape, bad dt)."""


class CueingStateError(RuntimeError):
    """The filter state would become non-finite; the step was not taken."""


@dataclass(frozen=True)
class CueingOutput:
    """
    Result of one cueing iteration; all arrays are read-only copies.

    pose_command (6,): [x, y, z, roll, pitch, yaw], m and rad, motion_base_ned.
    extensions_command_m (6,): actuator extension commands, clamped to
    +-command_stroke_m, never NaN. extensions_clamped (6,) bool: which were clamped.
    f_centroid_mps2 (3,): f_c,o, body FRD (eq. 2-10). f_scaled_mps2 (3,): f_c' after
    clamps and scaling. omega_scaled_radps (3,): omega'. a_inertial_mps2 (3,): a_i
    (eq. 2-20). euler_rates_input_radps (3,): [roll, pitch, yaw] rate commands
    (eq. 2-26). platform_acceleration_mps2 (3,): [Xdd, Ydd, Zdd].
    tilt_target_rad (2,): [roll, pitch] at which a_i,y / a_i,x vanish.
    gains (6,): in the order of ``GAIN_NAMES``.
    tilt_rate_radps (2,): [roll, pitch] rate of the commanded attitude that the tilt
    coordination makes (the washout's ``tilt_rate``: the rest of the attitude rate is
    the aircraft's scaled rotation), rad/s; what tells a perceived tilt from a
    rotational cue. With ``mpc``: the part of the commanded roll and pitch rate outside
    [0, the airplane's rate] (a rotation the airplane does not make).
    """

    pose_command: FloatArray
    extensions_command_m: FloatArray
    extensions_clamped: NDArray[np.bool_]
    f_centroid_mps2: FloatArray
    f_scaled_mps2: FloatArray
    omega_scaled_radps: FloatArray
    a_inertial_mps2: FloatArray
    euler_rates_input_radps: FloatArray
    platform_acceleration_mps2: FloatArray
    tilt_target_rad: FloatArray
    gains: FloatArray
    tilt_rate_radps: FloatArray


def _vector3(name: str, value: ArrayLike) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CueingInputError(f'{name} must be 3 numbers') from None
    if arr.shape != (3,):
        raise CueingInputError(f'{name} must have shape (3,), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise CueingInputError(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _fast3(value: object) -> FloatArray | None:
    """Return ``value`` if it is already a float64 (3,) array (checked in the kernel).

    Only contiguous, aligned, writeable arrays: the array type the kernel was compiled
    for (another one would compile a new specialisation, seconds, on a live node).
    """
    if (type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (3,)
            and value.flags.carray):
        return value
    return None


def _kernel_array(value: FloatArray) -> FloatArray:
    """Return ``value`` as the float64 C-contiguous writeable array kernels take."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.flags.carray:
        return value
    return np.array(value, dtype=np.float64)


_T = TypeVar('_T')


def _frozen(cls: type[_T], **fields: Any) -> _T:
    """
    Return the frozen dataclass ``cls`` with ``fields``, without its __init__.

    Only for classes without __post_init__ whose fields are all given: the same
    object as ``cls(**fields)``, at a fifth of the cost (the frozen __init__ sets
    every field through object.__setattr__; at 1 kHz that is a tenth of the step).
    """
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


def _readonly(arr: ArrayLike) -> FloatArray:
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


def tilt_target(f_scaled_mps2: ArrayLike) -> FloatArray:
    """
    Return [roll, pitch] tilt targets (..., 2), rad, for f_c' (..., 3).

    roll = atan2(-f_y,c', -f_z,c'), pitch = atan2(f_x,c', -f_z,c'): the attitudes at
    which a_i,y and a_i,x vanish (eq. 3-18) for a level, unyawed platform. The seed's
    adaptive washout tilts towards this target (Fig. 3.13) and keeps it; the classical
    washout tilts instead to asin(f_low / g), the tilt whose g sin(tilt) is the
    low-passed specific force (:mod:`motion_cueing.model.classical_washout`), which for
    f_z' = -g is larger by asin(x) - atan(x) (0.0018 rad at 1.5 m/s^2). Recorded for both
    as ``motion/diagnostics/tilt_target``.
    """
    f = np.asarray(f_scaled_mps2, dtype=np.float64)
    return np.stack([np.arctan2(-f[..., 1], -f[..., 2]),
                     np.arctan2(f[..., 0], -f[..., 2])], axis=-1)


def kernel_tilt_rate(washout: object, a_inertial_mps2: ArrayLike) -> FloatArray:
    """Return the tilt-coordination rates (..., 2) of a compiled step's a_i (..., 3).

    Only the adaptive washout has a kernel; its tilt rate is a function of a_i alone.
    """
    if isinstance(washout, AdaptiveWashout):
        return washout.tilt_rate_of_inertial(a_inertial_mps2)
    raise TypeError(f'no compiled tilt rate for {type(washout).__name__}')


def make_washout(params: MotionCueingParams) -> AdaptiveWashout | ClassicalWashout:
    """Return the washout object ``cueing.algorithm`` selects (adaptive or classical).

    For ``mpc``: the adaptive washout, its fallback.
    """
    if params.cueing.algorithm == 'classical':
        if params.classical is None:
            raise CueingInputError('cueing.algorithm is classical but classical.* is missing')
        return ClassicalWashout(params.classical, params.gravity_mps2)
    return AdaptiveWashout(params.washout, params.gravity_mps2)


class CueingPipeline:
    """Stateful motion cueing: one :meth:`step` per input sample."""

    def __init__(self, params: MotionCueingParams, *,
                 command_stroke_m: float | None = None, compiled: bool = True,
                 rate_hz: float | None = None) -> None:
        """
        Set up from ``params``; clamp extensions to ``command_stroke_m`` (half stroke).

        ``None`` means ``params.platform.usable_stroke_m``; case 1B passes its fault
        value. It must lie in (|quiescent extension|, stroke_m]. ``compiled``: use the
        algorithm's compiled kernel if it has one (loaded or compiled here, so the
        first step costs no more than the others); False: the numpy reference.
        ``rate_hz``: the nominal step rate (None: ``params.rate_hz``); the MPC builds
        its prediction model for steps of 1 / rate_hz, the filters ignore it.
        """
        self.params = params
        self.geometry = params.platform
        stroke = (params.platform.usable_stroke_m if command_stroke_m is None
                  else float(command_stroke_m))
        self.quiescent_extensions_m = _readonly(quiescent_extension(self.geometry))
        q_max = float(np.max(np.abs(self.quiescent_extensions_m)))
        if not (math.isfinite(stroke) and q_max < stroke <= params.platform.stroke_m):
            raise CueingInputError(
                f'command_stroke_m must be in ({q_max:.4f}, {params.platform.stroke_m}] m '
                f'(beyond the quiescent extension, within the stroke), got {stroke}')
        self.command_stroke_m = stroke
        self.washout = make_washout(params)
        self._first_order = params.input_hold == 'first_order'
        self._mpc: MPCCueing | None = None
        if params.cueing.algorithm == 'mpc':
            from motion_cueing.model.mpc import MPCCueing

            rate = params.rate_hz if rate_hz is None else float(rate_hz)
            if not (math.isfinite(rate) and rate > 0.0):
                raise CueingInputError(f'rate_hz must be > 0, got {rate_hz}')
            self._mpc = MPCCueing(params, 1.0 / rate)
            arm = np.asarray(params.input.lever_arm_m, dtype=np.float64)
            self._arms_m = np.stack([arm, arm + params.perception.head_position_m])
            self.mpc_fallbacks = 0
        self._kernel: Any = None
        if compiled:
            from motion_cueing.model import cueing_kernels as ck

            self._ck = ck
            self._kernel = ck.kernel_for(self.washout)
            if isinstance(self.washout, AdaptiveWashout):  # kernel_tilt_rate's washout
                w = self.washout.params
                # its tilt-rate gains as plain floats: the same products, no numpy call
                self._tilt_gains = (-w.lateral.gamma, w.longitudinal.gamma)
            self._pipeline_params = ck.pack_pipeline(params, stroke,
                                                     self.quiescent_extensions_m,
                                                     MAX_SUBSTEP_S)
        self.reset()
        if self._kernel is not None:
            self._warm_up()

    @property
    def compiled(self) -> bool:
        """Whether steps run on the algorithm's compiled kernel (else numpy or the MPC)."""
        return self._kernel is not None and self._mpc is None

    @property
    def mpc(self) -> MPCCueing | None:
        """Return the model-predictive controller (``cueing.algorithm: mpc``), or None."""
        return self._mpc

    def reset(self) -> None:
        """Return to the quiescent state with the gains at their initial values."""
        self._state = self.washout.initial_state()
        self._history = ABM2History()
        # The previous sample [f_cg, omega, omega_dot as used] (9,); None: none yet.
        self._last_input: FloatArray | None = None
        if self._mpc is not None:
            self._mpc.reset()
            self._enter_mpc_mode()

    def _enter_mpc_mode(self) -> None:
        self.mode = 'mpc'
        self._settle: SettleTrajectory | None = None
        self._settle_t_s = 0.0
        self._rate_out = np.zeros(6)

    def _warm_up(self) -> None:
        """Run the kernel once on a scratch copy: compile or load it now, not later."""
        saved = self._state, self._history, self._last_input
        level = np.array([0.0, 0.0, -self.params.gravity_mps2])
        self._step_compiled(level, np.zeros(3), 0.01, None)
        self._step_compiled(level, np.zeros(3), 0.01, np.zeros(3))
        self._state, self._history, self._last_input = saved

    def engage_from_pose(self, pose: ArrayLike, velocity: ArrayLike | None = None) -> None:
        """
        Restart the filters from where the platform is (re-engaging after a settle).

        ``pose`` (6,) [x, y, z, roll, pitch, yaw] (m, rad) becomes the filter's
        position states, ``velocity`` (6,) (m/s, rad/s; only x, y, z have velocity
        states) its velocity states; sensitivities start at zero, the adaptive gains
        keep their values. Like :meth:`reset` otherwise (no integration history), so
        the next step continues from this pose without a jump.
        """
        previous = self._state.copy()
        pose_arr = np.asarray(pose, dtype=np.float64).reshape(6)
        vel = np.zeros(6) if velocity is None else np.asarray(velocity,
                                                              dtype=np.float64).reshape(6)
        if not (np.all(np.isfinite(pose_arr)) and np.all(np.isfinite(vel))):
            raise CueingInputError('engage_from_pose needs a finite pose and velocity')
        self.reset()
        self._state = self.washout.state_from_pose(pose_arr, vel, previous)
        if self._mpc is not None:
            self._mpc.engage(pose_arr, vel)
            self._rate_out = vel.copy()

    @property
    def state(self) -> FloatArray:
        """Copy of the filter state vector (see :mod:`motion_cueing.model.washout`)."""
        return self._state.copy()

    @property
    def state_is_finite(self) -> bool:
        """Whether every filter state is finite (always, unless something is broken)."""
        return bool(np.all(np.isfinite(self._state))) and (
            self._mpc is None or bool(np.all(np.isfinite(self._mpc.x))))

    def diagnostics(self) -> dict[str, Any]:
        """Return the algorithm's own counters ({} for the filters).

        ``mpc``: ``mpc_mode`` (``MPC_MODES``), ``mpc_fallbacks`` and the controller's
        ``mpc_steps``, ``mpc_failures``, ``mpc_failure_streak``, ``mpc_last_iterations``,
        ``mpc_last_status``, ``mpc_last_solve_ms`` (:meth:`MPCCueing.diagnostics`).
        """
        if self._mpc is None:
            return {}
        return {'mpc_mode': self.mode, 'mpc_fallbacks': self.mpc_fallbacks,
                **self._mpc.diagnostics()}

    def step(self, f_cg_body_mps2: ArrayLike, omega_body_radps: ArrayLike, dt_s: float,
             omega_dot_body_radps2: ArrayLike | None = None) -> CueingOutput:
        """
        Run one cueing iteration of ``dt_s`` seconds and return its output.

        ``f_cg_body_mps2`` (3,): specific force at the cg, body FRD, m/s^2;
        ``omega_body_radps`` (3,): body rates P, Q, R; ``omega_dot_body_radps2`` (3,):
        body angular acceleration, or ``None`` to take the backward difference of the
        rates (zero on the first step). The input inside the step follows
        ``params.input_hold`` (module docstring). Raises
        :class:`CueingInputError` for non-finite or misshapen input or dt_s outside
        (0, MAX_DT_S]; the state is unchanged then.
        """
        try:
            dt = float(dt_s)
        except (TypeError, ValueError):
            raise CueingInputError(f'dt_s must be a number, got {dt_s!r}') from None
        if not (math.isfinite(dt) and 0.0 < dt <= MAX_DT_S):
            raise CueingInputError(f'dt_s must be in (0, {MAX_DT_S}] s, got {dt}')
        if self._mpc is not None and self.mode != 'adaptive':
            return self._step_mpc(
                _vector3('f_cg_body_mps2', f_cg_body_mps2),
                _vector3('omega_body_radps', omega_body_radps), dt,
                None if omega_dot_body_radps2 is None
                else _vector3('omega_dot_body_radps2', omega_dot_body_radps2))
        if self._kernel is not None:
            f_fast, w_fast = _fast3(f_cg_body_mps2), _fast3(omega_body_radps)
            wd_fast = (None if omega_dot_body_radps2 is None
                       else _fast3(omega_dot_body_radps2))
            if (f_fast is not None and w_fast is not None
                    and (wd_fast is not None or omega_dot_body_radps2 is None)):
                out = self._step_compiled(f_fast, w_fast, dt, wd_fast)
                if out is not None:
                    return out
        f_cg = _vector3('f_cg_body_mps2', f_cg_body_mps2)
        omega = _vector3('omega_body_radps', omega_body_radps)
        omega_dot_given = (None if omega_dot_body_radps2 is None
                           else _vector3('omega_dot_body_radps2', omega_dot_body_radps2))
        if self._kernel is not None:
            out = self._step_compiled(f_cg, omega, dt, omega_dot_given)
            assert out is not None  # validated input
            return out
        return self._step_numpy(f_cg, omega, dt, omega_dot_given)

    def _guard_extensions(self, ext: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Return (extensions within the command stroke, which were clamped (read-only)).

        A non-finite extension becomes the quiescent one, then every extension is
        clipped to +-``command_stroke_m``; ``clamped`` marks those that were not within it.
        """
        s = self.command_stroke_m
        clamped = ~(np.abs(ext) <= s)
        clamped.setflags(write=False)
        guarded = np.clip(np.where(np.isfinite(ext), ext, self.quiescent_extensions_m), -s, s)
        return guarded, clamped

    def _step_compiled(self, f_cg: FloatArray, omega: FloatArray, dt: float,
                       omega_dot: FloatArray | None) -> CueingOutput | None:
        """Step on the algorithm's kernel; return None for non-finite input (not taken)."""
        ck = self._ck
        kernel = self._kernel
        hist = self._history
        has_hist = hist.derivative is not None and hist.dt_s is not None
        hist_d = _ZERO_STATE if hist.derivative is None else _kernel_array(hist.derivative)
        hist_dt = 0.0 if hist.dt_s is None else float(hist.dt_s)
        last = self._last_input
        # State and memory may have been set from outside (re-engaging from a pose).
        state = _kernel_array(self._state)
        if state.shape != (STATE_SIZE,):
            raise CueingStateError(f'state must have shape ({STATE_SIZE},), got {state.shape}')
        state_out, hist_out = np.empty(STATE_SIZE), np.empty(STATE_SIZE)
        last_out, out = np.empty(ck.LAST_SIZE), np.empty(ck.OUT_SIZE)
        clamped = np.empty(6, dtype=np.bool_)
        status = kernel.step(
            f_cg, omega, _ZERO3 if omega_dot is None else omega_dot, omega_dot is not None,
            dt, state, hist_d, hist_dt, has_hist,
            _ZERO_LAST if last is None else _kernel_array(last), last is not None,
            kernel.algorithm_params, self._pipeline_params, state_out, hist_out, last_out, out,
            clamped)
        if status == ck.BAD_INPUT:
            return None
        if status == ck.BAD_STATE:
            raise CueingStateError('cueing state became non-finite; step not taken')
        self._state, self._last_input = state_out, last_out
        self._history = _frozen(ABM2History, derivative=hist_out, dt_s=float(out[ck.O_H]))
        out.setflags(write=False)
        clamped.setflags(write=False)
        return _frozen(
            CueingOutput,
            pose_command=out[ck.O_POSE:ck.O_POSE + 6],
            extensions_command_m=out[ck.O_EXT:ck.O_EXT + 6],
            extensions_clamped=clamped,
            f_centroid_mps2=out[ck.O_FC:ck.O_FC + 3],
            f_scaled_mps2=out[ck.O_FS:ck.O_FS + 3],
            omega_scaled_radps=out[ck.O_WS:ck.O_WS + 3],
            a_inertial_mps2=out[ck.O_AI:ck.O_AI + 3],
            euler_rates_input_radps=out[ck.O_RATES:ck.O_RATES + 3],
            platform_acceleration_mps2=out[ck.O_ACC:ck.O_ACC + 3],
            tilt_target_rad=out[ck.O_TILT:ck.O_TILT + 2],
            gains=out[ck.O_GAINS:ck.O_GAINS + 6],
            tilt_rate_radps=_readonly((self._tilt_gains[0] * float(out[ck.O_AI + 1]),
                                       self._tilt_gains[1] * float(out[ck.O_AI]))),
        )

    def _step_mpc(self, f_cg: FloatArray, omega: FloatArray, dt: float,
                  omega_dot_given: FloatArray | None) -> CueingOutput:
        """Step the model-predictive controller (or its settle fallback)."""
        mpc = self._mpc
        assert mpc is not None
        p = self.params
        last = self._last_input
        if omega_dot_given is None:
            omega_dot = angular_acceleration_backward(
                omega, None if last is None else last[3:6], dt)
        else:
            omega_dot = omega_dot_given
        # eq. 2-9 to the motion centroid and to the airplane pilot's head, in one call
        f_centroid, f_pilot = centroid_specific_force(f_cg, omega, omega_dot, self._arms_m)
        scale = mpc.problem.mpc.reference_scale
        rest = np.array([0.0, 0.0, -p.gravity_mps2])
        f_ref = rest + scale * (f_pilot - rest)
        omega_ref = scale * omega
        if self.mode == 'settle':
            settle = self._settle
            assert settle is not None
            self._settle_t_s += dt
            pose, rate = settle.sample(self._settle_t_s)
            acc = (rate - self._rate_out) / dt
            tilt_rate = rate[3:5]
            if self._settle_t_s >= settle.duration_s:  # at rest in the null pose
                self._engage_filter(np.zeros(6), np.zeros(6))
        else:
            res = mpc.step(f_pilot, omega, dt)
            pose, rate, acc = res.pose, res.rate, res.acceleration
            # the roll and pitch rate outside [0, the airplane's]: felt, not flown
            air = omega_ref[0:2]
            tilt_rate = rate[3:5] - np.clip(rate[3:5], np.minimum(air, 0.0),
                                            np.maximum(air, 0.0))
            if mpc.fallback_due:
                self._fall_back(pose, rate)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(rate))):
            raise CueingStateError('MPC state became non-finite')
        self._rate_out = np.array(rate)
        self._last_input = np.concatenate([f_cg, omega, omega_dot])
        ext, out_clamped = self._guard_extensions(
            actuator_extensions(pose, self.geometry))  # eq. 2-69, 2-70
        r = rotation_base_platform(pose[3], pose[4], pose[5])
        a_i = r @ f_ref + np.array([0.0, 0.0, p.gravity_mps2])  # eq. 2-18, 2-20
        return CueingOutput(
            pose_command=_readonly(pose),
            extensions_command_m=_readonly(ext),
            extensions_clamped=out_clamped,
            f_centroid_mps2=_readonly(f_centroid),
            f_scaled_mps2=_readonly(f_ref),
            omega_scaled_radps=_readonly(omega_ref),
            a_inertial_mps2=_readonly(a_i),
            euler_rates_input_radps=_readonly(rate[3:6]),
            platform_acceleration_mps2=_readonly(acc[0:3]),
            tilt_target_rad=_readonly(tilt_target(f_ref)),
            gains=_readonly(np.ones(6)),
            tilt_rate_radps=_readonly(tilt_rate),
        )

    def _fall_back(self, pose: FloatArray, rate: FloatArray) -> None:
        """Leave the MPC after its failure limit: settle, or the adaptive washout now."""
        assert self.params.mpc is not None
        self.mpc_fallbacks += 1
        if self.params.mpc.fallback == 'settle':
            from motion_cueing.model.settle import plan_settle

            self._settle = plan_settle(pose, rate, FALLBACK_SETTLE_VELOCITY_MAX,
                                       FALLBACK_SETTLE_ACCELERATION_MAX)
            self._settle_t_s = 0.0
            self.mode = 'settle'
        else:
            self._engage_filter(pose, rate)

    def _engage_filter(self, pose: FloatArray, rate: FloatArray) -> None:
        """Hand over to the adaptive washout at ``pose`` moving at ``rate``."""
        self._state = self.washout.state_from_pose(pose, rate, self._state)
        self._history = ABM2History()
        self.mode = 'adaptive'

    def _scaled(self, f_cg: FloatArray, omega: FloatArray, omega_dot: FloatArray
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return (f_c,o, f_c', omega') of one input sample (eq. 2-9, 2-13, 2-14)."""
        p = self.params
        f_centroid = centroid_specific_force(f_cg, omega, omega_dot,
                                             p.input.lever_arm_m)  # eq. 2-9
        f_scaled, omega_scaled = scale_inputs(f_centroid, omega, p.input, p.scaling,
                                              p.gravity_mps2)  # eq. 2-13, 2-14
        return f_centroid, f_scaled, omega_scaled

    def _step_numpy(self, f_cg: FloatArray, omega: FloatArray, dt: float,
                    omega_dot_given: FloatArray | None) -> CueingOutput:
        """Step with the numpy modules and the washout object's methods (the reference)."""
        last = self._last_input
        if omega_dot_given is None:
            omega_dot = angular_acceleration_backward(
                omega, None if last is None else last[3:6], dt)
            omega_dot_start = omega_dot  # the slope of the reconstructed rates
        else:
            omega_dot = omega_dot_given
            omega_dot_start = omega_dot if last is None else last[6:9]
        f_centroid, f_scaled, omega_scaled = self._scaled(f_cg, omega, omega_dot)

        n_sub = max(1, math.ceil(dt / MAX_SUBSTEP_S - 1e-9))
        h = dt / n_sub
        # Input at the sub-step boundaries j / n_sub of the step.
        held = (f_scaled, omega_scaled)
        ends: list[tuple[FloatArray, FloatArray]] = [held] * (n_sub + 1)
        if self._first_order and last is not None:
            for j in range(n_sub):
                a = j / n_sub
                ends[j] = self._scaled((1.0 - a) * last[0:3] + a * f_cg,
                                       (1.0 - a) * last[3:6] + a * omega,
                                       (1.0 - a) * omega_dot_start + a * omega_dot)[1:]
        state, history = self._state, self._history
        for j in range(n_sub):
            state, history = abm2_step(self.washout.derivative, state, h, history,
                                       ends[j], self.washout.project, ends[j + 1])
        if not np.all(np.isfinite(state)):
            raise CueingStateError('cueing state became non-finite; step not taken')
        ev = self.washout.evaluate(state, f_scaled, omega_scaled)

        pose = self.washout.pose_from_state(state)
        ext, out_clamped = self._guard_extensions(
            actuator_extensions(pose, self.geometry))  # eq. 2-69, 2-70

        # Commit only now: an exception above leaves the pipeline as it was.
        self._state, self._history = state, history
        self._last_input = np.concatenate([f_cg, omega, omega_dot])
        return CueingOutput(
            pose_command=_readonly(pose),
            extensions_command_m=_readonly(ext),
            extensions_clamped=out_clamped,
            f_centroid_mps2=_readonly(f_centroid),
            f_scaled_mps2=_readonly(f_scaled),
            omega_scaled_radps=_readonly(omega_scaled),
            a_inertial_mps2=_readonly(ev.a_inertial_mps2),
            euler_rates_input_radps=_readonly(ev.euler_rates_input_radps),
            platform_acceleration_mps2=_readonly(ev.platform_acceleration_mps2),
            tilt_target_rad=_readonly(tilt_target(f_scaled)),
            gains=_readonly(self.washout.gains_from_state(state)),
            tilt_rate_radps=_readonly(self.washout.tilt_rate(state, ev)),
        )
