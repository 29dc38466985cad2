# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The tuning objective: one scenario flown with one parameter set, scored.

:func:`evaluate_scenario` is a pure function of (parameter overrides, scenario input,
objective settings): it runs the offline closed loop (:func:`simulation.run_signal`),
then scores

- hard constraints: no actuator command beyond the command stroke (no clamping), a
  minimum remaining workspace margin (the smallest headroom of any DOF to its dynamic
  limit, seed 3.3.2, as a fraction of that DOF's range at the neutral pose), finite
  signals;
- the perceived-motion error between the airplane pilot and the simulator pilot
  (:mod:`motion_cueing.perception.vestibular`): per channel ``f_x, f_y, f_z, p, q, r`` the RMS of
  the difference of the perceived signals in units of the channel's perception
  threshold (so that 1 is an error the pilot just notices), weighted;
- soft penalties: the fraction of the time with a false or spurious cue, and with a
  perceived tilt, counted as the report counts them (runs of at least the report's
  ``perception.min_duration_s``: :func:`penalty_fractions`).

A feasible point scores the weighted error plus penalties (typically 0.1 .. 5); an
infeasible one ``INFEASIBLE + violation`` so that the search is led back towards the
feasible region; a failed run (non-finite state, solver failure) is infeasible with its
reason, never an exception.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.kinematics import actuator_extensions
from motion_cueing.model.params import MotionCueingParams, params_from_flat, ParamsError
from motion_cueing.offline.simulation import run_samples, SimulationResult
from motion_cueing.tuning.search import TunedParameter

FloatArray = NDArray[np.float64]

CHANNELS = ('f_x', 'f_y', 'f_z', 'p', 'q', 'r')
#: Score of an infeasible point before its violation is added.
INFEASIBLE = 100.0


@dataclass(frozen=True)
class ScenarioInput:
    """A maneuver's input, sampled at a fixed rate (t_k = k / rate_hz).

    ``f_cg_body_mps2``, ``omega_body_radps`` (N, 3): cg specific force and body rates,
    body FRD; ``pilot_f_body_mps2`` (N, 3) or None: the airplane's specific force at the
    pilot's eye point (else eq. 2-9 from the cg); ``command_stroke_m``: the command
    clamp (None: the usable stroke; case 1B's fault).
    """

    name: str
    rate_hz: float
    f_cg_body_mps2: FloatArray
    omega_body_radps: FloatArray
    pilot_f_body_mps2: FloatArray | None = None
    command_stroke_m: float | None = None
    dt_s: FloatArray | None = None
    omega_dot_body_radps2: FloatArray | None = None

    @property
    def steps_s(self) -> FloatArray:
        """Step of every sample (N,), s: ``dt_s`` of a recording, else 1 / rate_hz."""
        n = self.f_cg_body_mps2.shape[0]
        return self.dt_s if self.dt_s is not None else np.full(n, 1.0 / self.rate_hz)

    @property
    def time_s(self) -> FloatArray:
        """Time of every sample (N,), s, from 0."""
        if self.dt_s is None:
            return np.arange(self.f_cg_body_mps2.shape[0]) / self.rate_hz
        return np.concatenate([[0.0], np.cumsum(self.dt_s[1:])])

    @property
    def duration_s(self) -> float:
        """Length of the input, s."""
        return float(np.sum(self.steps_s))

    def cut(self, duration_s: float) -> ScenarioInput:
        """Return the first ``duration_s`` seconds of this input (at least one sample)."""
        n = max(1, int(np.searchsorted(self.time_s, duration_s - 1e-9)))

        def head(a: FloatArray | None) -> FloatArray | None:
            return None if a is None else a[:n]
        return ScenarioInput(self.name, self.rate_hz, self.f_cg_body_mps2[:n],
                             self.omega_body_radps[:n], head(self.pilot_f_body_mps2),
                             self.command_stroke_m, head(self.dt_s),
                             head(self.omega_dot_body_radps2))


@dataclass(frozen=True)
class ObjectiveSettings:
    """Weights and constraint levels of the objective (documented in docs/tuning.md)."""

    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    margin_min: float = 0.02
    false_cue_weight: float = 1.0
    tilt_perceived_weight: float = 0.5

    def __post_init__(self) -> None:
        if len(self.weights) != 6 or not all(math.isfinite(w) and w >= 0.0
                                             for w in self.weights):
            raise ValueError('weights must be six finite numbers >= 0 (f_x f_y f_z p q r)')
        if sum(self.weights) <= 0.0:
            raise ValueError('at least one channel weight must be > 0')
        for name in ('margin_min', 'false_cue_weight', 'tilt_perceived_weight'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be a finite number >= 0, got {value}')


@dataclass
class ScenarioScore:
    """What one evaluation found; ``objective`` is what the optimiser minimises."""

    scenario: str
    objective: float
    feasible: bool
    reason: str = ''
    perceived_error: float = math.nan
    rms_error: dict[str, float] = field(default_factory=dict)
    false_cue_fraction: float = math.nan
    tilt_perceived_fraction: float = math.nan
    clamped_samples: int = 0
    stroke_use: float = math.nan
    workspace_margin: float = math.nan
    tilt_reached: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN as None)."""
        def clean(v: Any) -> Any:
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            return v
        return {k: clean(v) for k, v in asdict(self).items()}


def workspace_margin(poses: FloatArray, params: MotionCueingParams,
                     stroke_m: float) -> float:
    """Smallest headroom to a dynamic limit over samples and DOF, in neutral ranges.

    For each sample and DOF ``min(pose - lower, upper - pose) / (upper_0 - lower_0)``
    with ``lower/upper`` the exact limits of the sample (seed 3.3.2) and ``_0`` those of
    the null pose; ``-inf`` when a pose is outside the stroke.
    """
    from workspace_limits.exact import dynamic_limits

    lim = dynamic_limits(poses, params.platform, stroke_m)
    if not np.all(lim.feasible):
        return -math.inf
    neutral = dynamic_limits(np.zeros(6), params.platform, stroke_m)
    span = neutral.upper - neutral.lower
    head = np.minimum(poses - lim.lower, lim.upper - poses) / span
    return float(np.min(head)) if head.size else math.inf


def tilt_reached_fraction(result: SimulationResult, min_rad: float = 0.01) -> float:
    """Peak achieved tilt over peak target, worst of roll and pitch (1 = reached)."""
    worst = math.inf
    for k, dof in ((0, 3), (1, 4)):
        target = result.tilt_target[:, k]
        peak = float(np.max(np.abs(target)))
        if peak < min_rad:
            continue
        sign = np.sign(target[np.argmax(np.abs(target))])
        worst = min(worst, float(np.max(sign * result.pose[:, dof])) / peak)
    return worst if math.isfinite(worst) else math.nan


def evaluate_scenario(overrides: Mapping[str, Any], scenario: ScenarioInput,
                      settings: ObjectiveSettings) -> ScenarioScore:
    """Score ``scenario`` flown with the defaults updated by ``overrides`` (pure)."""
    try:
        params = params_from_flat(overrides, source='<tuning>')
    except (ParamsError, ValueError) as exc:
        return ScenarioScore(scenario.name, INFEASIBLE + 1e3, False,
                             f'parameters rejected: {exc}')
    try:
        result = run_scenario(params, scenario)
    except Exception as exc:  # noqa: BLE001 - any failure is an infeasible point
        return ScenarioScore(scenario.name, INFEASIBLE + 1e3, False,
                             f'closed loop failed: {type(exc).__name__}: {exc}')
    return score_result(result, scenario, params, settings)


def run_scenario(params: MotionCueingParams, scenario: ScenarioInput) -> SimulationResult:
    """Fly ``scenario`` through the offline closed loop (compiled where it can be)."""
    return run_samples(params, scenario.time_s, scenario.f_cg_body_mps2,
                       scenario.omega_body_radps, scenario.steps_s,
                       scenario.omega_dot_body_radps2,
                       command_stroke_m=scenario.command_stroke_m, name=scenario.name,
                       rate_hz=scenario.rate_hz)


def score_result(result: SimulationResult, scenario: ScenarioInput,
                 params: MotionCueingParams, settings: ObjectiveSettings) -> ScenarioScore:
    """Score a finished closed-loop run (see the module docstring)."""
    name = scenario.name
    if not (np.all(np.isfinite(result.pose_command)) and np.all(result.fk_converged)):
        return ScenarioScore(name, INFEASIBLE + 1e3, False,
                             'non-finite command or pose (inverse transformation failed)')
    stroke = result.command_stroke_m
    ext = actuator_extensions(result.pose_command, params.platform)
    stroke_use = float(np.max(np.abs(ext))) / stroke
    clamped = int(np.count_nonzero(np.any(result.clamped, axis=1)))
    margin = workspace_margin(result.pose, params, params.platform.usable_stroke_m)
    tilt = tilt_reached_fraction(result)
    perceived = perceived_comparison(result, scenario, params)
    weights = np.asarray(settings.weights)
    rms = np.array([perceived['rms_error_norm'][c] for c in CHANNELS])
    error = float(np.sum(weights * rms) / np.sum(weights))
    objective = (error + settings.false_cue_weight * perceived['false_cue_fraction']
                 + settings.tilt_perceived_weight * perceived['tilt_perceived_fraction'])
    score = ScenarioScore(
        scenario=name, objective=objective, feasible=True, perceived_error=error,
        rms_error={c: float(perceived['rms_error'][c]) for c in CHANNELS},
        false_cue_fraction=float(perceived['false_cue_fraction']),
        tilt_perceived_fraction=float(perceived['tilt_perceived_fraction']),
        clamped_samples=clamped, stroke_use=stroke_use, workspace_margin=margin,
        tilt_reached=tilt)
    violation = max(0.0, stroke_use - 1.0) + max(0.0, settings.margin_min - margin)
    reasons = []
    if clamped:
        reasons.append(f'{clamped} samples clamped to the command stroke')
        violation += clamped / result.time_s.size
    if margin < settings.margin_min:
        reasons.append(f'workspace margin {margin:.3f} below {settings.margin_min}')
    if not math.isfinite(objective):
        reasons.append('non-finite perceived error')
    if reasons:
        score.feasible = False
        score.reason = '; '.join(reasons)
        score.objective = INFEASIBLE + (violation if math.isfinite(violation) else 1e3)
    return score


def perceived_pair_of(result: SimulationResult, scenario: ScenarioInput,
                      params: MotionCueingParams) -> Any:
    """Return both pilots' perceived signals of a run (:func:`perception.perceived_pair`)."""
    from motion_cueing.perception.vestibular import perceived_pair

    t = result.time_s
    imu = np.concatenate([result.f_cg, result.omega_body], axis=1)
    pilot = (None if scenario.pilot_f_body_mps2 is None
             else (t, scenario.pilot_f_body_mps2))
    tilt = None if result.tilt_rate is None else (t, result.tilt_rate)
    return perceived_pair(t, result.pose, t, imu, p=params.perception,
                          lever_arm_m=params.input.lever_arm_m,
                          gravity_mps2=params.gravity_mps2, pilot_specific_force=pilot,
                          tilt_rate=tilt)


def penalty_fractions(cmp: Any) -> tuple[float, float]:
    """Return (false-cue, perceived-tilt) time fractions of a perception comparison.

    The fraction of the samples inside a ``false_cue`` or ``spurious_cue`` finding on
    any channel, and inside a ``tilt_perceived`` one: the report's findings, so runs
    shorter than ``min_duration_s`` do not count.
    """
    from workspace_limits.criteria.perception import finding_mask

    n = max(int(cmp.time_s.size), 1)
    wrong = finding_mask(cmp, ('false_cue', 'spurious_cue'))
    tilt = finding_mask(cmp, ('tilt_perceived',))
    return (float(np.count_nonzero(np.any(wrong, axis=1))) / n,
            float(np.count_nonzero(np.any(tilt, axis=1))) / n)


def perceived_comparison(result: SimulationResult, scenario: ScenarioInput,
                         params: MotionCueingParams) -> dict[str, Any]:
    """Perceived airplane pilot against perceived simulator pilot of a run.

    Both through the vestibular models of :mod:`motion_cueing.perception.vestibular` (the airplane
    pilot from the scenario's eye-point specific force, else eq. 2-9 from the cg; the
    simulator pilot from the achieved pose). Returns per channel the RMS error and the
    RMS error in units of the channel's perception threshold, and
    the fractions of the time with a false or spurious cue / a perceived tilt on any
    channel (:func:`penalty_fractions`).
    """
    from workspace_limits.criteria.perception import comparison_of

    cmp = comparison_of(perceived_pair_of(result, scenario, params), params.perception)
    diff = cmp.simulator - cmp.airplane
    rms = np.sqrt(np.mean(diff ** 2, axis=0))
    false, tilt = penalty_fractions(cmp)
    return {'rms_error': dict(zip(CHANNELS, rms.tolist())),
            'rms_error_norm': dict(zip(CHANNELS, (rms / cmp.threshold).tolist())),
            'false_cue_fraction': false, 'tilt_perceived_fraction': tilt}


# ------------------------------------------------------------ scenarios, defaults

class ScenarioError(ValueError):
    """A scenario name or file cannot be turned into a tuning input."""


def scenario_input(name: str, params: MotionCueingParams) -> ScenarioInput:
    """Return the input of scenario ``name``: a seed case, a JSBSim flight, a CSV file.

    Seed cases (``1``, ``1A``, ``1B``) run at the case rate with the case's command
    stroke (1B's fault included); JSBSim maneuvers (a packaged name or a scenario file)
    at ``params.rate_hz`` for the scenario's duration, with the eye point's specific
    force as the airplane pilot's; recorded inputs (a ``.csv`` of
    ``time_s,f_x,f_y,f_z,p,q,r[,p_dot,q_dot,r_dot]`` or a rosbag2 with ``aircraft/imu``)
    with their own steps, as ``cueing_node`` would take them.
    """
    from motion_cueing.flight.signals import case_signal

    names = {c.name.lower(): c for c in params.cases}
    if name.lower() in names:
        case = names[name.lower()]
        n = int(round(case.duration_s * case.rate_hz))
        t = np.arange(n) / case.rate_hz
        f_cg, omega = case_signal(case, params)(t)
        stroke = case.command_stroke_m if case.command_stroke_m > 0.0 else None
        return ScenarioInput(case.name, case.rate_hz, f_cg, omega, None, stroke)
    from motion_cueing.flight.jsbsim_flight import FlightModelError, record_flight, SCENARIOS

    if name in SCENARIOS or name.endswith(('.yaml', '.yml')):
        try:
            flight = record_flight(name if name in SCENARIOS else Path(name), params.rate_hz)
        except (FlightModelError, ValueError) as exc:
            raise ScenarioError(str(exc)) from None
        return ScenarioInput(flight.scenario, params.rate_hz, flight.f_cg_body_mps2,
                             flight.omega_body_radps, flight.f_pilot_body_mps2)
    path = Path(name)
    if name.endswith('.csv') or name.endswith('.mcap') or path.is_dir():
        return recorded_scenario(path, params)
    raise ScenarioError(f'unknown scenario {name!r}: a seed case ('
                        + ', '.join(c.name for c in params.cases) + '), a JSBSim maneuver ('
                        + ', '.join(SCENARIOS) + '), a scenario file (.yaml) or '
                        'recorded inputs (a .csv file or a rosbag2)')


def recorded_scenario(path: Path, params: MotionCueingParams) -> ScenarioInput:
    """Return recorded inputs (CSV or rosbag2) taken as ``cueing_node`` takes them.

    The same reading, rejections, angular-acceleration pairing and steps as
    ``motion_cueing_offline --input-csv / --input-bag`` (:mod:`recorded_input`).
    """
    from motion_cueing.offline.recorded_input import (cueing_inputs, read_input_bag,
                                                      read_input_csv, RecordedInputError)

    try:
        recorded = (read_input_csv(path) if path.suffix == '.csv' else read_input_bag(path))
        inputs = cueing_inputs(recorded, params.rate_hz)
    except (RecordedInputError, ValueError) as exc:
        raise ScenarioError(str(exc)) from None
    if path.suffix == '.csv' and inputs.rejected_lines:  # as motion_cueing_offline refuses it
        line, reason = inputs.rejected_lines[0]
        raise ScenarioError(f'{recorded.source} line {line}: {reason} (cueing_node would '
                            'reject this sample)')
    if inputs.t_ns.size < 2:
        raise ScenarioError(f'{path}: fewer than two usable input samples')
    omega_dot = np.where(inputs.has_omega_dot[:, None], inputs.omega_dot_radps2, np.nan)
    return ScenarioInput(path.stem, params.rate_hz, inputs.f_cg_mps2, inputs.omega_radps,
                         None, None, np.asarray(inputs.dt_s, dtype=np.float64), omega_dot)


def _param(key: str, lo_factor: float, hi_factor: float, flat: Mapping[str, Any],
           index: int | None = None) -> TunedParameter:
    value = flat[key] if index is None else flat[key][index]
    return TunedParameter(key, index, float(value) * lo_factor, float(value) * hi_factor)


def default_spec(algorithm: str, flat: Mapping[str, Any]) -> tuple[TunedParameter, ...]:
    """Return the parameters tuned when no spec is given: scaling, main washout ones.

    The filters: the specific-force scale factors (0.2 .. 1.0). Adaptive (seed Table
    2.1): per channel the adaptation rate of the main gain and the washout filter's
    damping and stiffness terms; classical: the translational high-pass natural
    frequencies and dampings, the tilt low-pass and rotational high-pass natural
    frequencies (the tilt rate limit stays: it is a perception threshold). MPC: the six
    perceived-error weights, the position weights of x, y, z, roll and pitch, and the
    decay times of the predicted input (no scaling; the bounds stay: they are the
    platform's and the perception threshold). Each between 0.25x and 4x its value in
    the starting configuration.
    """
    out = [TunedParameter('scaling.scale', i, 0.2, 1.0) for i in range(3)]
    if algorithm == 'adaptive':
        for key in ('washout.longitudinal.k_lambda', 'washout.longitudinal.d',
                    'washout.longitudinal.e', 'washout.lateral.k_lambda',
                    'washout.lateral.d', 'washout.lateral.e', 'washout.vertical.k_eta',
                    'washout.vertical.d', 'washout.vertical.e',
                    'washout.directional.e'):
            out.append(_param(key, 0.25, 4.0, flat))
        return tuple(out)
    if algorithm == 'classical':
        for key, n in (('classical.hp_natural_frequency_radps', 3),
                       ('classical.hp_damping', 3),
                       ('classical.tilt_natural_frequency_radps', 2),
                       ('classical.rotation_hp_natural_frequency_radps', 3)):
            out.extend(_param(key, 0.25, 4.0, flat, i) for i in range(n))
        return tuple(out)
    if algorithm == 'mpc':  # no scaling: the constraints keep the workspace
        mpc = [_param('mpc.perceived_weight', 0.25, 4.0, flat, i) for i in range(6)]
        mpc += [_param('mpc.position_weight', 0.25, 4.0, flat, i) for i in range(5)]
        mpc += [_param(key, 0.25, 4.0, flat)
                for key in ('mpc.force_decay_s', 'mpc.rate_decay_s')]
        return tuple(mpc)
    raise ScenarioError(f'no default parameter set for algorithm {algorithm!r}; '
                        'give one with --parameters')


__all__ = ['CHANNELS', 'INFEASIBLE', 'ObjectiveSettings', 'ScenarioInput', 'ScenarioScore',
           'ScenarioError', 'default_spec', 'evaluate_scenario', 'penalty_fractions',
           'scenario_input',
           'score_result', 'tilt_reached_fraction', 'workspace_margin']
