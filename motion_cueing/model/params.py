# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Typed, validated parameters built from the one ROS 2 parameters YAML.

The file layout is ``/**: ros__parameters: {...}`` (docs/interfaces.md). Nested keys are
addressed with dots as ROS 2 does (``platform.stroke_m``). Every dataclass is frozen
and checks its values on construction; unknown or mistyped keys raise
:class:`ParamsError`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields
import functools
from importlib import resources
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

DOF_NAMES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
INPUT_CHANNELS = ('f_x', 'f_y', 'f_z', 'p', 'q', 'r')
#: Input reconstruction inside a cueing step: linear between the previous and the new
#: sample (second order), or the new sample held over the step (the seed's).
INPUT_HOLDS = ('first_order', 'zero_order')


class ParamsError(ValueError):
    """A parameters file or value is invalid."""


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ParamsError(f'{name} must be finite, got {value}')
    return value


def _positive(name: str, value: float) -> float:
    value = _finite(name, value)
    if value <= 0.0:
        raise ParamsError(f'{name} must be > 0, got {value}')
    return value


def _array(name: str, value: Any, length: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (length,):
        raise ParamsError(f'{name} must have {length} values, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ParamsError(f'{name} must be finite')
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PlatformGeometry:
    """Six-actuator platform geometry (seed Table 2.2, eq. 2-69 .. 2-73).

    ``upper_joints_platform_m`` (6, 3): A_i,c in the platform frame.
    ``lower_joints_base_m`` (6, 3): B_i in motion_base_ned (z down).
    """

    upper_joints_platform_m: NDArray[np.float64]
    lower_joints_base_m: NDArray[np.float64]
    neutral_length_m: float = 3.38
    stroke_m: float = 0.762
    usable_stroke_m: float = 0.6858
    da_scale_factor: float = 1.0
    actuator_bandwidth_radps: float = 15.71

    def __post_init__(self) -> None:
        for name in ('upper_joints_platform_m', 'lower_joints_base_m'):
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != (6, 3) or not np.all(np.isfinite(arr)):
                raise ParamsError(f'platform {name} must be 6 finite (x, y, z) rows')
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        _positive('platform.neutral_length_m', self.neutral_length_m)
        _positive('platform.stroke_m', self.stroke_m)
        _positive('platform.usable_stroke_m', self.usable_stroke_m)
        _positive('platform.actuator_bandwidth_radps', self.actuator_bandwidth_radps)
        _finite('platform.da_scale_factor', self.da_scale_factor)
        if self.usable_stroke_m > self.stroke_m:
            raise ParamsError('platform.usable_stroke_m must not exceed platform.stroke_m')
        if self.stroke_m >= self.neutral_length_m:
            raise ParamsError('platform.stroke_m must be smaller than neutral_length_m')

    def with_lower_joint_z(self, z_m: float) -> PlatformGeometry:
        """Return a copy with every B_i,z set to ``z_m`` (docs/errata.md item 8)."""
        lower = np.array(self.lower_joints_base_m)
        lower[:, 2] = z_m
        return PlatformGeometry(
            upper_joints_platform_m=self.upper_joints_platform_m,
            lower_joints_base_m=lower,
            neutral_length_m=self.neutral_length_m,
            stroke_m=self.stroke_m,
            usable_stroke_m=self.usable_stroke_m,
            da_scale_factor=self.da_scale_factor,
            actuator_bandwidth_radps=self.actuator_bandwidth_radps,
        )


@dataclass(frozen=True)
class InputParams:
    """Input component (seed 2.2.1) and the input clamps of 2.2.2.1."""

    lever_arm_m: NDArray[np.float64]
    specific_force_limit_mps2: float = 10.0
    rate_limit_radps: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'lever_arm_m', _array('input.lever_arm_m', self.lever_arm_m, 3))
        _positive('input.specific_force_limit_mps2', self.specific_force_limit_mps2)
        _positive('input.rate_limit_radps', self.rate_limit_radps)


@dataclass(frozen=True)
class ScalingParams:
    """Scaling and limiting of eq. 2-13, per channel [f_x, f_y, f_z, P, Q, R]."""

    scale: NDArray[np.float64]
    breakpoint: NDArray[np.float64]
    slope_reduction: float = 0.7

    def __post_init__(self) -> None:
        object.__setattr__(self, 'scale', _array('scaling.scale', self.scale, 6))
        object.__setattr__(self, 'breakpoint',
                           _array('scaling.breakpoint', self.breakpoint, 6))
        if np.any(self.breakpoint < 0.0):
            raise ParamsError('scaling.breakpoint must be >= 0')
        if not 0.0 <= self.slope_reduction <= 1.0:
            raise ParamsError('scaling.slope_reduction must be in [0, 1]')


def _check_gain_bounds(prefix: str, name: str, lo: float, hi: float, x0: float) -> None:
    for key, val in ((f'{name}_min', lo), (f'{name}_max', hi), (f'{name}_0', x0)):
        _finite(f'{prefix}.{key}', val)
    if not lo <= x0 <= hi:
        raise ParamsError(f'{prefix}: need {name}_min <= {name}_0 <= {name}_max')


@dataclass(frozen=True)
class CoordinatedChannelParams:
    """Longitudinal (eq. 2-28 .. 2-38) or lateral (2-42 .. 2-52) channel, Table 2.1."""

    k_lambda: float
    k_delta: float
    ki_lambda: float
    ki_delta: float
    d: float
    e: float
    gamma: float
    b: float
    c: float
    w: float
    lambda_min: float
    lambda_max: float
    lambda_rate_min: float
    lambda_0: float
    delta_min: float
    delta_max: float
    delta_rate_min: float
    delta_0: float

    def __post_init__(self) -> None:
        for f in fields(self):
            _finite(f'washout.{f.name}', getattr(self, f.name))
        _check_gain_bounds('washout', 'lambda', self.lambda_min, self.lambda_max,
                           self.lambda_0)
        _check_gain_bounds('washout', 'delta', self.delta_min, self.delta_max,
                           self.delta_0)


@dataclass(frozen=True)
class VerticalChannelParams:
    """Vertical channel, eq. 2-55 .. 2-60, Table 2.1."""

    k_eta: float
    ki_eta: float
    d: float
    e: float
    b: float
    c: float
    eta_min: float
    eta_max: float
    eta_rate_min: float
    eta_0: float

    def __post_init__(self) -> None:
        for f in fields(self):
            _finite(f'washout.vertical.{f.name}', getattr(self, f.name))
        _check_gain_bounds('washout.vertical', 'eta', self.eta_min, self.eta_max, self.eta_0)


@dataclass(frozen=True)
class DirectionalChannelParams:
    """Directional (yaw) channel, eq. 2-61 .. 2-66, Table 2.1."""

    k_eta: float
    ki_eta: float
    e: float
    b: float
    eta_min: float
    eta_max: float
    eta_rate_min: float
    eta_0: float

    def __post_init__(self) -> None:
        for f in fields(self):
            _finite(f'washout.directional.{f.name}', getattr(self, f.name))
        _check_gain_bounds('washout.directional', 'eta', self.eta_min, self.eta_max,
                           self.eta_0)


@dataclass(frozen=True)
class WashoutParams:
    """The four adaptive washout channels (seed 2.2.2.3, Table 2.1)."""

    longitudinal: CoordinatedChannelParams
    lateral: CoordinatedChannelParams
    vertical: VerticalChannelParams
    directional: DirectionalChannelParams


#: Names accepted by ``cueing.algorithm``.
CUEING_ALGORITHMS = ('adaptive', 'classical', 'mpc')
#: What the model-predictive cueing does after repeated solver failures (``mpc.fallback``).
MPC_FALLBACKS = ('settle', 'adaptive')


@dataclass(frozen=True)
class CueingParams:
    """Which washout the pipeline runs (``cueing.algorithm``)."""

    algorithm: str = 'adaptive'

    def __post_init__(self) -> None:
        if self.algorithm not in CUEING_ALGORITHMS:
            raise ParamsError(f'cueing.algorithm must be one of {", ".join(CUEING_ALGORITHMS)}, '
                              f'got {self.algorithm!r}')


@dataclass(frozen=True)
class ClassicalWashoutParams:
    """Classical washout (Reid & Nahon form), ``classical.*`` keys.

    Translational arrays are [surge, sway, heave], tilt arrays [surge -> pitch,
    sway -> roll], rotational arrays [roll, pitch, yaw]. A break frequency of 0
    makes that translational high-pass second order instead of third.
    """

    hp_natural_frequency_radps: NDArray[np.float64]
    hp_damping: NDArray[np.float64]
    hp_break_frequency_radps: NDArray[np.float64]
    tilt_natural_frequency_radps: NDArray[np.float64]
    tilt_damping: NDArray[np.float64]
    tilt_rate_limit_radps: float
    tilt_tracking_gain_per_s: float
    rotation_hp_natural_frequency_radps: NDArray[np.float64]
    rotation_hp_damping: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name, n, lo in (('hp_natural_frequency_radps', 3, 'positive'),
                            ('hp_damping', 3, 'positive'),
                            ('hp_break_frequency_radps', 3, 'nonnegative'),
                            ('tilt_natural_frequency_radps', 2, 'positive'),
                            ('tilt_damping', 2, 'positive'),
                            ('rotation_hp_natural_frequency_radps', 3, 'positive'),
                            ('rotation_hp_damping', 3, 'positive')):
            arr = _array(f'classical.{name}', getattr(self, name), n)
            if (np.any(arr <= 0.0) if lo == 'positive' else np.any(arr < 0.0)):
                raise ParamsError(f'classical.{name} must be '
                                  + ('> 0' if lo == 'positive' else '>= 0'))
            object.__setattr__(self, name, arr)
        _positive('classical.tilt_rate_limit_radps', self.tilt_rate_limit_radps)
        _positive('classical.tilt_tracking_gain_per_s', self.tilt_tracking_gain_per_s)


def _nonnegative_array(name: str, value: Any, length: int) -> NDArray[np.float64]:
    arr = _array(name, value, length)
    if np.any(arr < 0.0):
        raise ParamsError(f'{name} must be >= 0')
    return arr


@dataclass(frozen=True)
class MPCParams:
    """Model-predictive cueing, ``mpc.*`` keys (docs/mpc.md, :mod:`motion_cueing.model.mpc`).

    Six-element arrays: weights per channel [f_x, f_y, f_z, p, q, r] (``perceived_weight``)
    or per DOF [x, y, z, roll, pitch, yaw]; bounds per axis, translations and rotations
    apart (units in the names). Costs are per second of the horizon, the perceived error
    in threshold units (``perception.*_threshold_*``).
    """

    horizon_s: float
    blocks: int
    single_step_blocks: int
    perceived_weight: NDArray[np.float64]
    position_weight: NDArray[np.float64]
    velocity_weight: NDArray[np.float64]
    acceleration_weight: NDArray[np.float64]
    move_weight: NDArray[np.float64]
    terminal_position_weight: NDArray[np.float64]
    terminal_velocity_weight: NDArray[np.float64]
    velocity_max_mps: NDArray[np.float64]
    angular_velocity_max_radps: NDArray[np.float64]
    acceleration_max_mps2: NDArray[np.float64]
    angular_acceleration_max_radps2: NDArray[np.float64]
    stroke_margin_m: float
    tilt_rate_margin_radps: float
    force_decay_s: float
    rate_decay_s: float
    reference_scale: float
    actuator_lag: bool
    nonlinear_correction: bool
    eps_abs: float
    eps_rel: float
    max_iterations: int
    time_budget_s: float
    accept_primal_residual: float
    failure_limit_s: float
    fallback: str

    def __post_init__(self) -> None:
        _positive('mpc.horizon_s', self.horizon_s)
        if int(self.blocks) < 1:
            raise ParamsError('mpc.blocks must be >= 1')
        if not 0 <= int(self.single_step_blocks) <= int(self.blocks):
            raise ParamsError('mpc.single_step_blocks must be in [0, mpc.blocks]')
        for name in ('perceived_weight', 'position_weight', 'velocity_weight',
                     'acceleration_weight', 'move_weight', 'terminal_position_weight',
                     'terminal_velocity_weight'):
            object.__setattr__(self, name,
                               _nonnegative_array(f'mpc.{name}', getattr(self, name), 6))
        if not np.sum(self.perceived_weight) > 0.0:
            raise ParamsError('mpc.perceived_weight: at least one channel must be > 0')
        if not np.all(self.acceleration_weight > 0.0):
            raise ParamsError('mpc.acceleration_weight must be > 0 (it keeps the problem '
                              'strictly convex)')
        for name in ('velocity_max_mps', 'angular_velocity_max_radps', 'acceleration_max_mps2',
                     'angular_acceleration_max_radps2'):
            arr = _array(f'mpc.{name}', getattr(self, name), 3)
            if np.any(arr <= 0.0):
                raise ParamsError(f'mpc.{name} must be > 0')
            object.__setattr__(self, name, arr)
        for name in ('stroke_margin_m', 'tilt_rate_margin_radps', 'failure_limit_s',
                     'time_budget_s', 'accept_primal_residual'):
            if _finite(f'mpc.{name}', getattr(self, name)) < 0.0:
                raise ParamsError(f'mpc.{name} must be >= 0')
        for name in ('force_decay_s', 'rate_decay_s'):  # .inf: the input is held
            value = float(getattr(self, name))
            if math.isnan(value) or value <= 0.0:
                raise ParamsError(f'mpc.{name} must be > 0 (.inf: held)')
        if not 0.0 < _finite('mpc.reference_scale', self.reference_scale) <= 1.0:
            raise ParamsError('mpc.reference_scale must be in (0, 1]')
        _positive('mpc.eps_abs', self.eps_abs)
        _positive('mpc.eps_rel', self.eps_rel)
        if int(self.max_iterations) < 1:
            raise ParamsError('mpc.max_iterations must be >= 1')
        if self.fallback not in MPC_FALLBACKS:
            raise ParamsError(f'mpc.fallback must be one of {", ".join(MPC_FALLBACKS)}, '
                              f'got {self.fallback!r}')

    @property
    def velocity_max(self) -> NDArray[np.float64]:
        """Return the rate bounds per DOF (6,): m/s (x, y, z), rad/s (angles)."""
        return np.concatenate([self.velocity_max_mps, self.angular_velocity_max_radps])

    @property
    def acceleration_max(self) -> NDArray[np.float64]:
        """Return the acceleration bounds per DOF (6,): m/s^2, rad/s^2."""
        return np.concatenate([self.acceleration_max_mps2,
                               self.angular_acceleration_max_radps2])


@dataclass(frozen=True)
class LimitsParams:
    """Workspace-limits settings (seed 3.3.2, Table 3.1, 3.4.2)."""

    table_3_1_lower: NDArray[np.float64]
    table_3_1_upper: NDArray[np.float64]
    seed_step: float = 0.01
    seed_max_iterations: int = 100000
    seed_min_gradient: float = 1.0e-6
    filter_tau_s: float = 0.5

    def __post_init__(self) -> None:
        lo = _array('limits.table_3_1_lower', self.table_3_1_lower, 6)
        hi = _array('limits.table_3_1_upper', self.table_3_1_upper, 6)
        if np.any(lo >= 0.0) or np.any(hi <= 0.0):
            raise ParamsError('limits.table_3_1_lower must be < 0 and _upper > 0')
        object.__setattr__(self, 'table_3_1_lower', lo)
        object.__setattr__(self, 'table_3_1_upper', hi)
        _positive('limits.seed_step', self.seed_step)
        if self.seed_step >= 0.5:
            raise ParamsError('limits.seed_step must be < 0.5 (the descent diverges)')
        if int(self.seed_max_iterations) < 1:
            raise ParamsError('limits.seed_max_iterations must be >= 1')
        _positive('limits.seed_min_gradient', self.seed_min_gradient)
        _positive('limits.filter_tau_s', self.filter_tau_s)


@dataclass(frozen=True)
class InverseKinematicsParams:
    """Inverse transformation settings (seed 3.3.1; docs/limits.md, physical branch)."""

    max_jump_m: float = 0.25
    max_jump_rad: float = 0.25

    def __post_init__(self) -> None:
        _positive('inverse_kinematics.max_jump_m', self.max_jump_m)
        _positive('inverse_kinematics.max_jump_rad', self.max_jump_rad)


@dataclass(frozen=True)
class TestCase:
    """One test case of seed 3.4.2 (eq. 3-17) and its timing (docs/errata.md items 10, 11)."""

    name: str
    rate_hz: float
    duration_s: float
    pulse_start_s: float
    pulse_hold_s: float
    pulse_ramp_s: float
    pulse_magnitude_mps2: float
    command_stroke_m: float  # 0.0 = nominal usable stroke (no fault)
    pulse_channel: str = 'f_x'  # input channel of the pulse (INPUT_CHANNELS)

    __test__ = False  # not a pytest class

    def __post_init__(self) -> None:
        _positive(f'cases {self.name} rate_hz', self.rate_hz)
        _positive(f'cases {self.name} duration_s', self.duration_s)
        for key in ('pulse_start_s', 'pulse_hold_s', 'pulse_ramp_s', 'command_stroke_m'):
            if _finite(f'cases {self.name} {key}', getattr(self, key)) < 0.0:
                raise ParamsError(f'cases {self.name} {key} must be >= 0')
        _finite(f'cases {self.name} pulse_magnitude_mps2', self.pulse_magnitude_mps2)
        if self.pulse_channel not in INPUT_CHANNELS:
            raise ParamsError(f'cases {self.name} pulse_channel must be one of '
                              f'{", ".join(INPUT_CHANNELS)}, got {self.pulse_channel!r}')


@dataclass(frozen=True)
class PerceptionParams:
    """Vestibular models and the perception comparison (docs/perception.md).

    Otolith arrays per axis [x, y, z], canal arrays per axis [roll, pitch, yaw];
    ``head_position_m`` (3,): the pilot's head relative to the motion centroid,
    platform axes FRD.
    """

    otolith_gain: NDArray[np.float64]
    otolith_tau_a_s: NDArray[np.float64]
    otolith_tau_l_s: NDArray[np.float64]
    otolith_tau_s_s: NDArray[np.float64]
    canal_tau_l_s: NDArray[np.float64]
    canal_tau_s_s: NDArray[np.float64]
    canal_tau_a_s: NDArray[np.float64]
    specific_force_threshold_mps2: NDArray[np.float64]
    rate_threshold_radps: NDArray[np.float64]
    head_position_m: NDArray[np.float64]
    differentiation_window_s: float = 0.3
    differentiation_polyorder: int = 3
    lag_search_s: float = 2.0
    cue_lag_max_s: float = 0.3
    cue_lag_min_correlation: float = 0.5
    min_duration_s: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name.startswith(('otolith_', 'canal_')) or f.name.endswith(
                    ('_threshold_mps2', '_threshold_radps', 'head_position_m')):
                arr = _array(f'perception.{f.name}', getattr(self, f.name), 3)
                if f.name != 'head_position_m' and np.any(arr <= 0.0):
                    raise ParamsError(f'perception.{f.name} must be > 0')
                object.__setattr__(self, f.name, arr)
        if np.any(np.isclose(self.otolith_tau_l_s, self.otolith_tau_s_s)) or np.any(
                np.isclose(self.canal_tau_l_s, self.canal_tau_s_s)):
            raise ParamsError('perception: tau_l_s and tau_s_s must differ')
        _positive('perception.differentiation_window_s', self.differentiation_window_s)
        if int(self.differentiation_polyorder) < 2:
            raise ParamsError('perception.differentiation_polyorder must be >= 2')
        for key in ('lag_search_s', 'cue_lag_max_s', 'min_duration_s'):
            if _finite(f'perception.{key}', getattr(self, key)) < 0.0:
                raise ParamsError(f'perception.{key} must be >= 0')
        if not 0.0 <= _finite('perception.cue_lag_min_correlation',
                              self.cue_lag_min_correlation) <= 1.0:
            raise ParamsError('perception.cue_lag_min_correlation must be in [0, 1]')


@dataclass(frozen=True)
class MotionCueingParams:
    """Everything in the parameters file."""

    platform: PlatformGeometry
    input: InputParams
    scaling: ScalingParams
    washout: WashoutParams
    limits: LimitsParams
    cases: tuple[TestCase, ...]
    perception: PerceptionParams
    rate_hz: float = 30.0
    gravity_mps2: float = 9.80665
    input_hold: str = 'first_order'
    cueing: CueingParams = field(default_factory=CueingParams)
    classical: ClassicalWashoutParams | None = None
    mpc: MPCParams | None = None
    inverse_kinematics: InverseKinematicsParams = field(
        default_factory=InverseKinematicsParams)
    source: str = field(default='<defaults>', compare=False)

    def __post_init__(self) -> None:
        _positive('rate_hz', self.rate_hz)
        _positive('gravity_mps2', self.gravity_mps2)
        if self.input_hold not in INPUT_HOLDS:
            raise ParamsError(f'input_hold must be one of {", ".join(INPUT_HOLDS)}, '
                              f'got {self.input_hold!r}')

    def case(self, name: str) -> TestCase:
        """Return the test case called ``name`` (``'1'``, ``'1A'``, ``'1B'``...)."""
        for c in self.cases:
            if c.name.lower() == str(name).lower():
                return c
        raise ParamsError(f'unknown case {name!r}; known: '
                          + ', '.join(c.name for c in self.cases))


# --------------------------------------------------------------------------- loading

def default_params_path() -> Path:
    """Path of the packaged seed defaults (``config/motion_cueing.yaml``)."""
    package = Path(__file__).resolve().parents[1]  # motion_cueing/
    for candidate in (package.parent / 'config' / 'motion_cueing.yaml',
                      package / 'config' / 'motion_cueing.yaml'):
        if candidate.is_file():
            return candidate
    try:  # installed with the ROS share layout
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('motion_cueing'))
        return share / 'config' / 'motion_cueing.yaml'
    except Exception:  # noqa: BLE001 - fall through to the package data copy
        pass
    return Path(str(resources.files('motion_cueing') / 'config' / 'motion_cueing.yaml'))


def read_ros_parameters_yaml(path: str | Path) -> dict[str, Any]:
    """Read a ROS 2 parameters file and return its flat ``{dotted.key: value}`` map.

    All node sections (``/**`` or named nodes) are merged in file order.
    """
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamsError(f'cannot read parameters file {path}: {exc.strerror}') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        # One line: PyYAML's own message spans several.
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ParamsError(f'{path} is not valid YAML: {problem}{where}') from None
    if not isinstance(doc, dict):
        raise ParamsError(f'{path}: expected a ROS 2 parameters file (/**: ros__parameters:)')
    flat: dict[str, Any] = {}
    for node_name, section in doc.items():
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise ParamsError(f'{path}: section {node_name!r} has no ros__parameters')
        flat.update(flatten(section['ros__parameters']))
    return flat


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Flatten nested mappings to dotted keys, as ROS 2 names parameters."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


@functools.lru_cache(maxsize=4)
def _read_defaults(path: str, mtime_ns: int) -> dict[str, Any]:
    return read_ros_parameters_yaml(path)


def _default_flat() -> dict[str, Any]:
    # Parsed once per file version: building parameters is on the hot path of tuning
    # (thousands of parameter sets), where the YAML parse cost more than a 50 s run.
    path = default_params_path()
    return copy.deepcopy(_read_defaults(str(path), path.stat().st_mtime_ns))


def _check_types(flat: Mapping[str, Any], defaults: Mapping[str, Any]) -> None:
    unknown = sorted(set(flat) - set(defaults))
    if unknown:
        raise ParamsError('unknown parameter(s): ' + ', '.join(unknown))
    for key, value in flat.items():
        ref = defaults[key]
        if isinstance(ref, list):
            if not isinstance(value, (list, tuple)):
                raise ParamsError(f'{key} must be a list, got {type(value).__name__}')
            if ref and isinstance(ref[0], float):
                if not all(isinstance(v, float) for v in value):
                    raise ParamsError(f'{key} must be a list of doubles (write 1.0, not 1)')
            elif ref and isinstance(ref[0], str):
                if not all(isinstance(v, str) for v in value):
                    raise ParamsError(f'{key} must be a list of strings')
        elif isinstance(ref, bool) or isinstance(value, bool):
            if type(value) is not type(ref):
                raise ParamsError(f'{key} must be {type(ref).__name__}')
        elif isinstance(ref, float):
            if not isinstance(value, float):
                raise ParamsError(f'{key} must be a double (write {value}.0, not {value})'
                                  if isinstance(value, int) else f'{key} must be a double')
        elif isinstance(ref, int):
            if not isinstance(value, int):
                raise ParamsError(f'{key} must be an integer')
        elif isinstance(ref, str) and not isinstance(value, str):
            raise ParamsError(f'{key} must be a string')


def params_from_flat(overrides: Mapping[str, Any] | None = None, *,
                     source: str = '<defaults>') -> MotionCueingParams:
    """Build parameters from the packaged defaults updated with ``overrides``.

    ``overrides`` is a flat ``{dotted.key: value}`` map (a parameters file read by
    :func:`read_ros_parameters_yaml`, or the values of a node's declared
    parameters). Keys that the defaults do not have are an error.
    """
    defaults = _default_flat()
    overrides = dict(overrides or {})
    _check_types(overrides, defaults)
    flat = {**defaults, **overrides}
    try:
        return _build(flat, source)
    except (KeyError, TypeError) as exc:
        raise ParamsError(f'bad parameter value: {exc}') from None


def load_params(path: str | Path | None = None, *,
                set_values: Sequence[str] = ()) -> MotionCueingParams:
    """Load a parameters file (``None``: the packaged seed defaults).

    ``set_values``: ``key=value`` overrides applied on top (``--set``, see
    :func:`parse_set_values`).
    """
    flat = {} if path is None else read_ros_parameters_yaml(path)
    source = str(default_params_path() if path is None else path)
    if set_values:
        flat.update(parse_set_values(set_values))
        source += ' with --set ' + ' '.join(set_values)
    return params_from_flat(flat, source=source)


def _coerce_set(key: str, value: Any, ref: Any) -> Any:
    """Give a parsed ``--set`` value the declared type where that loses nothing."""
    def one(v: Any, r: Any) -> Any:
        if isinstance(r, float) and isinstance(v, int) and not isinstance(v, bool):
            return float(v)  # --set platform.stroke_m=1 means 1.0
        if isinstance(r, str) and isinstance(v, (int, float)) and not isinstance(v, bool):
            return str(v)  # case names such as 1
        return v

    if isinstance(ref, list) and isinstance(value, list) and ref:
        return [one(v, ref[0]) for v in value]
    return one(value, ref)


def parse_set_values(assignments: Sequence[str]) -> dict[str, Any]:
    """Return the flat overrides of ``key=value`` assignments (the CLIs' ``--set``).

    ``key`` is a dotted parameter name of the YAML (``cases.command_stroke_m``);
    ``value`` is read as YAML (a scalar or a list such as ``[0.0, 0.0, 0.12]``) and
    given the declared type (an integer for a double becomes a double). An unknown
    key names the nearest valid one; a wrong type is reported by the usual checks.
    """
    import difflib

    import yaml

    defaults = _default_flat()
    out: dict[str, Any] = {}
    for text in assignments:
        key, sep, raw = str(text).partition('=')
        key = key.strip()
        if not sep or not key:
            raise ParamsError(f'--set {text!r}: expected KEY=VALUE with a dotted key, e.g. '
                              'platform.stroke_m=0.7')
        if key not in defaults:
            near = difflib.get_close_matches(key, list(defaults), n=1, cutoff=0.6)
            raise ParamsError(f'--set {key}: unknown parameter'
                              + (f' (did you mean {near[0]}?)' if near else ''))
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ParamsError(f'--set {key}: {raw!r} is not a YAML value') from None
        out[key] = _coerce_set(key, value, defaults[key])
    _check_types(out, defaults)
    return out


def default_flat_parameters() -> dict[str, Any]:
    """Return the packaged defaults as a flat map, for nodes to declare as parameters."""
    return _default_flat()


def _sub(flat: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    n = len(prefix) + 1
    return {k[n:]: v for k, v in flat.items() if k.startswith(prefix + '.')}


def _build(flat: Mapping[str, Any], source: str) -> MotionCueingParams:
    p = _sub(flat, 'platform')
    joints = {}
    for end in ('upper', 'lower'):
        cols = [np.asarray(p[f'{end}_joints_{ax}_m'], dtype=float) for ax in 'xyz']
        if any(c.shape != (6,) for c in cols):
            raise ParamsError(f'platform.{end}_joints_*_m must each have 6 values')
        joints[end] = np.stack(cols, axis=1)
    platform = PlatformGeometry(
        upper_joints_platform_m=joints['upper'],
        lower_joints_base_m=joints['lower'],
        neutral_length_m=p['neutral_length_m'],
        stroke_m=p['stroke_m'],
        usable_stroke_m=p['usable_stroke_m'],
        da_scale_factor=p['da_scale_factor'],
        actuator_bandwidth_radps=p['actuator_bandwidth_radps'],
    )
    inp = InputParams(**_sub(flat, 'input'))
    scaling = ScalingParams(**_sub(flat, 'scaling'))
    washout = WashoutParams(
        longitudinal=CoordinatedChannelParams(**_sub(flat, 'washout.longitudinal')),
        lateral=CoordinatedChannelParams(**_sub(flat, 'washout.lateral')),
        vertical=VerticalChannelParams(**_sub(flat, 'washout.vertical')),
        directional=DirectionalChannelParams(**_sub(flat, 'washout.directional')),
    )
    lim = _sub(flat, 'limits')
    limits = LimitsParams(**lim)
    cueing = CueingParams(**_sub(flat, 'cueing'))
    classical = ClassicalWashoutParams(**_sub(flat, 'classical'))
    mpc = MPCParams(**_sub(flat, 'mpc'))
    c = _sub(flat, 'cases')
    names = list(c['names'])
    per_case = ('pulse_magnitude_mps2', 'command_stroke_m', 'pulse_channel')
    for key in per_case:
        if len(c[key]) != len(names):
            raise ParamsError(f'cases.{key} must have one value per case name ({len(names)})')
    cases = tuple(
        TestCase(name=name, rate_hz=c['rate_hz'], duration_s=c['duration_s'],
                 pulse_start_s=c['pulse_start_s'], pulse_hold_s=c['pulse_hold_s'],
                 pulse_ramp_s=c['pulse_ramp_s'],
                 pulse_magnitude_mps2=c['pulse_magnitude_mps2'][i],
                 command_stroke_m=c['command_stroke_m'][i],
                 pulse_channel=c['pulse_channel'][i])
        for i, name in enumerate(names))
    perception = PerceptionParams(**_sub(flat, 'perception'))
    return MotionCueingParams(platform=platform, input=inp, scaling=scaling,
                              washout=washout, limits=limits, cases=cases,
                              perception=perception,
                              rate_hz=flat['rate_hz'], gravity_mps2=flat['gravity_mps2'],
                              input_hold=flat['input_hold'], cueing=cueing,
                              classical=classical, mpc=mpc,
                              inverse_kinematics=InverseKinematicsParams(
                                  **_sub(flat, 'inverse_kinematics')),
                              source=source)
