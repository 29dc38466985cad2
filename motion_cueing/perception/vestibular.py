# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
What the pilot feels: vestibular models of the airplane pilot and the simulator pilot.

The seed closes (4.1) by asking that an evaluation record the airplane pilot's and the
simulator pilot's sensation beside the motion and the workspace limits. This module
turns motion into sensation (docs/perception.md):

- **Otolith organs**, per axis: specific force f -> perceived specific force,
  ``K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1))``.
- **Semicircular canals**, per axis: angular velocity -> perceived angular velocity,
  ``tau_L tau_a s^2 / ((tau_L s + 1)(tau_s s + 1)(tau_a s + 1))``.

Defaults from Telban & Cardullo 2005 (NASA/CR-2005-213747), parameters
``perception.*`` (:class:`motion_cueing.model.params.PerceptionParams`).

Conventions and choices:

- Six channels ``CHANNELS = (f_x, f_y, f_z, p, q, r)`` in the pilot's body axes FRD.
  The models act on the change from the 1 g rest ``REST = (0, 0, -g, 0, 0, 0)``; the
  rest level itself is passed through, so a perceived f_z reads as a specific force
  (about -g) and a pilot at rest perceives exactly the rest. The filters start in the
  steady state of the first sample (the pilot adapted to the initial condition).
- Discretisation: first-order hold (scipy.signal.cont2discrete ``'foh'``), exact for an
  input that is linear between samples. It adds no delay (zero-order hold would add
  half a sample, 33 ms at 15 Hz, to every lag figure) and does not warp frequencies
  (Tustin does); it is the input interpretation of ``scipy.signal.lsim``, and
  :class:`VestibularFilter` applies the same exact hold per step for any step size,
  so the offline batch (:func:`perceive`, ``lfilter``) and the live node give the same
  numbers (tested).
- Pose differentiation offline: centred Savitzky-Golay (``savgol_filter``, window
  ``differentiation_window_s``, order ``differentiation_polyorder``, edges by a
  polynomial fit) on a uniform grid, Euler angles unwrapped; exact for polynomials up
  to that order, zero phase. Live (:class:`CausalDifferentiator`): the same local
  polynomial fit over the last window, evaluated at the newest sample (no delay for
  polynomials, more noise; documented in docs/perception.md).
- Airplane pilot: ``aircraft/pilot_specific_force`` where recorded, else seed eq. 2-9
  from the cg along ``input.lever_arm_m + perception.head_position_m``; the body rates.
- Simulator pilot: :func:`motion_cueing.perception.cab_motion.cab_specific_force` at
  ``head_position_m`` and the cab rates from the Euler angles and their rates.

No ROS, no matplotlib. Shapes ``(N, 6)`` / ``(N, 3)`` over samples.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg, signal

from motion_cueing.perception.cab_motion import body_rates_from_euler_rates, cab_specific_force
from motion_cueing.model.input_transform import centroid_specific_force
from motion_cueing.model.params import PerceptionParams
from motion_cueing.model.vestibular_models import (canal_tf, channel_tfs,  # noqa: F401
                                                   frequency_response, otolith_tf)

FloatArray = NDArray[np.float64]

CHANNELS = ('f_x', 'f_y', 'f_z', 'p', 'q', 'r')
CHANNEL_UNITS = ('m/s^2', 'm/s^2', 'm/s^2', 'rad/s', 'rad/s', 'rad/s')
N_CHANNELS = 6


class PerceptionError(ValueError):
    """Signals cannot be turned into perception (too short, non-finite, no overlap)."""


def rest_level(gravity_mps2: float) -> FloatArray:
    """Return the 1 g rest of the six channels, (6,): (0, 0, -g, 0, 0, 0)."""
    return np.array([0.0, 0.0, -float(gravity_mps2), 0.0, 0.0, 0.0])


# ----------------------------------------------------------------- transfer functions
# otolith_tf, canal_tf, channel_tfs, frequency_response: in the model layer
# (motion_cueing.model.vestibular_models, the model-predictive cueing needs them too),
# imported above and part of this module's API.


# ------------------------------------------------------------------------ filtering

def discretise(num: ArrayLike, den: ArrayLike, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Return (b, a) of the first-order-hold discretisation of (num, den) at ``dt_s``."""
    b, a = _discretise(tuple(np.asarray(num, dtype=np.float64).ravel().tolist()),
                       tuple(np.asarray(den, dtype=np.float64).ravel().tolist()), float(dt_s))
    return b.copy(), a.copy()


@functools.lru_cache(maxsize=64)
def _discretise(num: tuple[float, ...], den: tuple[float, ...], dt_s: float
                ) -> tuple[FloatArray, FloatArray]:
    # Cached: the tuner filters thousands of runs with the same models and step.
    b, a, _ = signal.cont2discrete((np.array(num), np.array(den)), dt_s, method='foh')
    return np.atleast_1d(np.squeeze(b)).astype(np.float64), np.asarray(a, dtype=np.float64)


def filter_uniform(num: ArrayLike, den: ArrayLike, dt_s: float, u: ArrayLike) -> FloatArray:
    """Return the response (N,) of (num, den) to ``u`` (N,) sampled every ``dt_s``.

    First-order hold, started in the steady state of ``u[0]``.
    """
    x = np.asarray(u, dtype=np.float64)
    if x.size == 0:
        return x.copy()
    b, a = discretise(num, den, dt_s)
    zi = signal.lfilter_zi(b, a) * x[0]
    y, _ = signal.lfilter(b, a, x, zi=zi)
    return np.asarray(y, dtype=np.float64)


def perceive(dt_s: float, signals: ArrayLike, p: PerceptionParams, gravity_mps2: float
             ) -> FloatArray:
    """Return the perceived channels (N, 6) of ``signals`` (N, 6) on a uniform grid.

    ``signals`` columns: f_x, f_y, f_z (m/s^2, specific force), p, q, r (rad/s).
    """
    u = np.asarray(signals, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] != N_CHANNELS:
        raise PerceptionError(f'signals must be (N, 6), got {u.shape}')
    if not np.all(np.isfinite(u)):
        raise PerceptionError('signals must be finite')
    rest = rest_level(gravity_mps2)
    out = np.empty_like(u)
    for k, (num, den) in enumerate(channel_tfs(p)):
        out[:, k] = rest[k] + filter_uniform(num, den, dt_s, u[:, k] - rest[k])
    return out


def perceive_rotation(dt_s: float, omega_radps: ArrayLike, p: PerceptionParams) -> FloatArray:
    """Return the canals' answer (N, 3) to angular velocities ``omega_radps`` (N, 3), rad/s.

    The p, q, r channels of :func:`perceive` alone (their rest is 0).
    """
    w = np.asarray(omega_radps, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 3 or not np.all(np.isfinite(w)):
        raise PerceptionError(f'angular velocities must be finite (N, 3), got {w.shape}')
    tfs = channel_tfs(p)[3:]
    return np.stack([filter_uniform(num, den, dt_s, w[:, k]) for k, (num, den)
                     in enumerate(tfs)], axis=1)


def state_space(p: PerceptionParams) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Return the continuous (A, B, C, D) of the six channel models, 6 in and 6 out.

    Block diagonal, one controllable-canonical block per channel (scipy ``tf2ss`` of
    :func:`channel_tfs`: 2 states per otolith, 3 per canal, 15 in all); inputs and
    outputs the change from the 1 g rest, in :data:`CHANNELS` order. For a prediction
    model (model-predictive cueing) discretise it as needed.
    """
    return _block_state_space(p)


def _block_state_space(p: PerceptionParams
                       ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Return (A, B, C, D) of the six channels as one block-diagonal 6-in, 6-out system."""
    blocks = [signal.tf2ss(num, den) for num, den in channel_tfs(p)]
    a = linalg.block_diag(*[blk[0] for blk in blocks])
    b = linalg.block_diag(*[blk[1] for blk in blocks])
    c = linalg.block_diag(*[blk[2] for blk in blocks])
    d = linalg.block_diag(*[blk[3] for blk in blocks])
    return (np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64),
            np.asarray(c, dtype=np.float64), np.asarray(d, dtype=np.float64))


def _phi1(x: FloatArray) -> FloatArray:
    """Return (e^x - 1) / x, by its series near 0."""
    small = np.abs(x) < 1e-4
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 + x / 2.0 + x * x / 6.0, np.expm1(safe) / safe)


def _phi2(x: FloatArray) -> FloatArray:
    """Return (e^x - 1 - x) / x^2, by its series near 0."""
    small = np.abs(x) < 1e-3
    safe = np.where(small, 1.0, x)
    return np.where(small, 0.5 + x / 6.0 + x * x / 24.0 + x ** 3 / 120.0,
                    (np.expm1(safe) - safe) / (safe * safe))


def _modal_form(p: PerceptionParams) -> tuple[FloatArray, FloatArray, NDArray[np.int64],
                                              FloatArray] | None:
    """Return (poles, residues, channel of each pole, direct terms (6,)), or None.

    Partial fractions of every channel, H(s) = d + sum r_i / (s - p_i): one first-order
    mode per pole. None if a channel has repeated or complex poles (then the matrix
    exponential of the state-space form is used instead).
    """
    poles, residues, owner, direct = [], [], [], np.zeros(N_CHANNELS)
    for k, (num, den) in enumerate(channel_tfs(p)):
        r, pk, d = signal.residue(num, den)
        if np.any(np.abs(np.imag(pk)) > 0.0) or np.any(np.abs(np.imag(r)) > 1e-12 * np.max(
                np.abs(r))):
            return None
        pr = np.real(pk)
        if np.min(np.abs(np.subtract.outer(pr, pr)) + np.eye(pr.size) * 1e300) < \
                1e-6 * np.max(np.abs(pr)):
            return None
        poles += pr.tolist()
        residues += np.real(r).tolist()
        owner += [k] * pr.size
        direct[k] = float(np.real(d[0])) if len(d) else 0.0
    return (np.array(poles), np.array(residues), np.array(owner, dtype=np.int64), direct)


class VestibularFilter:
    """The six channel models stepped one sample at a time, any step size (live use).

    Exact first-order hold per step. Each channel is split into its partial fractions
    (one first-order mode z' = p z + u per pole, output d u + sum r z); with u linear
    between the samples k and k+1 over a step h, ``z[k+1] = e^(p h) z[k]
    + h (phi1 - phi2) u[k] + h phi2 u[k+1]`` with phi1 = (e^x - 1)/x and
    phi2 = (e^x - 1 - x)/x^2 at x = p h: what cont2discrete 'foh' computes, in closed
    form, so an uneven step costs no more than a regular one. (Repeated or complex poles
    of a user's model: the matrix exponential of the state-space form, per step size.)
    For a constant step this is the recursion :func:`perceive` runs with lfilter. The
    state starts in the steady state of the first input.
    """

    def __init__(self, p: PerceptionParams, gravity_mps2: float) -> None:
        self._modal = _modal_form(p)
        self._a, self._b, self._c, self._d = _block_state_space(p)
        self._rest = rest_level(gravity_mps2)
        self._x: FloatArray | None = None
        self._u: FloatArray | None = None
        self._cache: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}

    def reset(self) -> None:
        """Forget the state: the next input starts in its steady state again."""
        self._x = None
        self._u = None

    def _hold(self, dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return (Phi, G0, G1) of the state-space form for a step (fallback path)."""
        key = int(round(dt_s * 1e9))  # one discretisation per nanosecond step
        hit = self._cache.get(key)
        if hit is None:
            n, m = self._b.shape
            em = np.zeros((n + 2 * m, n + 2 * m))
            em[:n, :n] = self._a * dt_s
            em[:n, n:n + m] = self._b * dt_s
            em[n:n + m, n + m:] = np.eye(m)
            ms = linalg.expm(em)
            phi, gamma, ramp = ms[:n, :n], ms[:n, n:n + m], ms[:n, n + m:]
            hit = (phi, gamma - ramp, ramp)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def step(self, dt_s: float, signals: ArrayLike) -> FloatArray:
        """Advance by ``dt_s`` (> 0; ignored for the first sample) to ``signals`` (6,).

        Returns the perceived channels (6,), same units as the input.
        """
        u = np.asarray(signals, dtype=np.float64).reshape(N_CHANNELS) - self._rest
        first = self._x is None or self._u is None
        if not first and not dt_s > 0.0:
            raise PerceptionError(f'step must be > 0, got {dt_s}')
        if self._modal is not None:
            poles, residues, owner, direct = self._modal
            u_modes = u[owner]
            if first:
                self._x = -u_modes / poles  # steady state of a constant input
            else:
                assert self._x is not None and self._u is not None
                x = poles * dt_s
                f2 = _phi2(x)
                self._x = (np.exp(x) * self._x + dt_s * (_phi1(x) - f2) * self._u[owner]
                           + dt_s * f2 * u_modes)
            y = direct * u + np.bincount(owner, weights=residues * self._x,
                                         minlength=N_CHANNELS)
        else:
            if first:
                self._x = -np.linalg.solve(self._a, self._b @ u)  # A x + B u = 0
            else:
                assert self._x is not None and self._u is not None
                phi, g0, g1 = self._hold(dt_s)
                self._x = phi @ self._x + g0 @ self._u + g1 @ u
            y = self._c @ self._x + self._d @ u
        self._u = u
        return np.asarray(self._rest + y, dtype=np.float64)


# ------------------------------------------------------------------ differentiation

def window_samples(window_s: float, dt_s: float, polyorder: int, n: int) -> int:
    """Return the odd Savitzky-Golay window length for ``window_s`` at ``dt_s``.

    At least ``polyorder + 2`` (odd), at most ``n`` (odd); 0 if ``n`` is too short.
    """
    w = int(round(window_s / dt_s))
    w = max(w, polyorder + 1)
    w += 1 - w % 2
    if w > n:
        w = n - 1 + n % 2
    return w if w > polyorder else 0


def differentiate(x: ArrayLike, dt_s: float, window_s: float, polyorder: int
                  ) -> tuple[FloatArray, FloatArray]:
    """Return (dx/dt, d2x/dt2) of uniformly sampled ``x`` (N, k), centred Savitzky-Golay.

    Edges by a polynomial fit over the first/last window (``mode='interp'``). Too few
    samples for the window: ``np.gradient`` (or zeros for a single sample).
    """
    v = np.asarray(x, dtype=np.float64)
    n = v.shape[0]
    w = window_samples(window_s, dt_s, polyorder, n)
    if w == 0:
        if n < 2:
            return np.zeros_like(v), np.zeros_like(v)
        d1 = np.gradient(v, dt_s, axis=0)
        return d1, np.gradient(d1, dt_s, axis=0)
    d1 = signal.savgol_filter(v, w, polyorder, deriv=1, delta=dt_s, axis=0, mode='interp')
    d2 = signal.savgol_filter(v, w, polyorder, deriv=2, delta=dt_s, axis=0, mode='interp')
    return np.asarray(d1, dtype=np.float64), np.asarray(d2, dtype=np.float64)


class CausalDifferentiator:
    """Derivatives of a sampled signal from its past only (the live node's differentiator).

    A least-squares polynomial of order ``polyorder`` through the samples of the last
    ``window_s`` (their real stamps, so uneven steps are handled; at least
    ``polyorder + 2`` samples) is evaluated at the newest sample: the causal
    Savitzky-Golay filter. Exact, without delay, for polynomials up to that order; for
    other signals it trades the centred filter's half-window delay for more noise.
    Until ``polyorder + 1`` samples exist the derivatives are zero.
    """

    def __init__(self, window_s: float, polyorder: int, width: int) -> None:
        if not window_s > 0.0 or polyorder < 2:
            raise PerceptionError('need window_s > 0 and polyorder >= 2')
        self._window_s = float(window_s)
        self._order = int(polyorder)
        self._t: list[float] = []
        self._x: list[FloatArray] = []
        self._width = int(width)

    def reset(self) -> None:
        """Forget the history."""
        self._t.clear()
        self._x.clear()

    def push(self, t_s: float, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Add a sample at ``t_s``; return (dx/dt, d2x/dt2) (width,) at ``t_s``."""
        self._t.append(float(t_s))
        self._x.append(np.asarray(x, dtype=np.float64).reshape(self._width))
        keep = self._order + 2
        while len(self._t) > keep and self._t[-1] - self._t[0] > self._window_s + 1e-9:
            del self._t[0]
            del self._x[0]
        if len(self._t) < self._order + 1:
            return np.zeros(self._width), np.zeros(self._width)
        tau = np.asarray(self._t) - self._t[-1]
        scale = max(float(-tau[0]), 1e-9)  # conditioning: fit in units of the window
        vander = np.vander(tau / scale, self._order + 1, increasing=True)
        coef, *_ = np.linalg.lstsq(vander, np.asarray(self._x), rcond=None)
        return coef[1] / scale, 2.0 * coef[2] / scale ** 2


#: How far back :meth:`LivePerception.airplane_at` finds an airplane sample, s of stamps.
HISTORY_S = 20.0
HISTORY_SAMPLES = 8192


class LivePerception:
    """Both pilots' perception one sample at a time, causally (the perception node's core).

    :meth:`airplane` and :meth:`simulator` take the samples as they arrive (stamps in
    s, increasing per side) and return the perceived channels (6,);
    :meth:`airplane_at` returns the airplane sample of a stamp (within
    ``match_tolerance_s``), for the difference at a simulator stamp. Differences from the
    offline report: derivatives by :class:`CausalDifferentiator` instead of the
    centred filter, and no resampling (each step uses its own stamps).
    """

    def __init__(self, p: PerceptionParams, *, gravity_mps2: float,
                 lever_arm_m: ArrayLike, match_tolerance_s: float = 1e-3) -> None:
        self._p = p
        self._g = float(gravity_mps2)
        self._arm = np.asarray(lever_arm_m, dtype=np.float64) + p.head_position_m
        self._tolerance_s = float(match_tolerance_s)
        self.threshold = thresholds(p)
        self.rest = rest_level(gravity_mps2)
        self.reset()

    def reset(self) -> None:
        """Start both sides again (after a fault or a jump back in time)."""
        p = self._p
        self._air = VestibularFilter(p, self._g)
        self._sim = VestibularFilter(p, self._g)
        self._tilt = VestibularFilter(p, self._g)  # its p, q, r: the tilt's rotation
        self._tilt_t: float | None = None
        self.simulator_tilt: FloatArray | None = None
        self._rates = CausalDifferentiator(p.differentiation_window_s,
                                           p.differentiation_polyorder, 3)
        self._poses = CausalDifferentiator(p.differentiation_window_s,
                                           p.differentiation_polyorder, 6)
        self._air_t: float | None = None
        self._sim_t: float | None = None
        self._euler: FloatArray | None = None
        self._history: list[tuple[float, FloatArray]] = []

    def airplane(self, t_s: float, f_cg_body_mps2: ArrayLike, omega_body_radps: ArrayLike,
                 omega_dot_body_radps2: ArrayLike | None = None,
                 f_pilot_body_mps2: ArrayLike | None = None) -> FloatArray:
        """Return the airplane pilot's perceived channels (6,) at ``t_s``.

        ``f_pilot_body_mps2`` (the recorded pilot specific force) where given, else
        eq. 2-9 from the cg (angular acceleration given, else causally differentiated).
        """
        omega = np.asarray(omega_body_radps, dtype=np.float64).reshape(3)
        d_omega, _ = self._rates.push(t_s, omega)
        if f_pilot_body_mps2 is not None:
            f = np.asarray(f_pilot_body_mps2, dtype=np.float64).reshape(3)
        else:
            w_dot = d_omega if omega_dot_body_radps2 is None else np.asarray(
                omega_dot_body_radps2, dtype=np.float64).reshape(3)
            f = centroid_specific_force(np.asarray(f_cg_body_mps2, dtype=np.float64),
                                        omega, w_dot, self._arm)  # eq. 2-9
        dt = 0.0 if self._air_t is None else t_s - self._air_t
        out = self._air.step(dt, np.concatenate([f, omega]))
        self._air_t = t_s
        self._history.append((t_s, out))
        # The poses may lag the airplane's samples (a loaded machine, a faster-than-real-
        # time run): keep HISTORY_S of stamps (at most HISTORY_SAMPLES) to pair them.
        while len(self._history) > 2 and (self._history[0][0] < t_s - HISTORY_S
                                          or len(self._history) > HISTORY_SAMPLES):
            del self._history[0]
        return out

    def simulator(self, t_s: float, pose: ArrayLike, tilt_rate: ArrayLike | None = None
                  ) -> FloatArray:
        """Return the simulator pilot's perceived channels (6,) at ``t_s`` from a pose.

        ``tilt_rate`` (2,): the washout's [roll, pitch] tilt-coordination rate of the
        same stamp; its perceived rotation (p, q, r) is left in ``simulator_tilt``
        (None when no tilt rate has come).
        """
        s = np.asarray(pose, dtype=np.float64).reshape(6).copy()
        if self._euler is not None:  # unwrap against the previous sample
            s[3:6] = self._euler + np.angle(np.exp(1j * (s[3:6] - self._euler)))
        self._euler = s[3:6].copy()
        rate, acc = self._poses.push(t_s, s)
        f = cab_specific_force(s, rate, acc, self._p.head_position_m, self._g)
        omega = body_rates_from_euler_rates(s[3:6], rate[3:6])
        dt = 0.0 if self._sim_t is None else t_s - self._sim_t
        out = self._sim.step(dt, np.concatenate([f, omega]))
        self._sim_t = t_s
        if tilt_rate is not None:
            w_tilt = tilt_body_rates(s[None, :], np.asarray(tilt_rate, dtype=np.float64)
                                     .reshape(1, 2))[0]
            dt_tilt = 0.0 if self._tilt_t is None else t_s - self._tilt_t
            self.simulator_tilt = self._tilt.step(
                dt_tilt, np.concatenate([self.rest[0:3], w_tilt]))[3:6]
            self._tilt_t = t_s
        return out

    def airplane_at(self, t_s: float) -> FloatArray | None:
        """Return the airplane pilot's perceived channels at stamp ``t_s``, or None."""
        for t, value in reversed(self._history):
            if abs(t - t_s) <= self._tolerance_s:
                return value
        return None


# ----------------------------------------------------------------------- time grid

def uniform_grid(time_s: ArrayLike, *, tolerance: float = 0.01) -> tuple[FloatArray, bool]:
    """Return (grid (M,), resampled) for samples at ``time_s`` (N,), increasing.

    Steps within ``tolerance`` (relative) of the median step: the samples themselves
    (``resampled`` False); otherwise a grid at the median step over the same span.
    """
    t = np.asarray(time_s, dtype=np.float64)
    if t.size < 2:
        raise PerceptionError('need at least two samples')
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0.0:
        raise PerceptionError('sample times must increase')
    if np.all(np.abs(steps - dt) <= tolerance * dt):
        return t.copy(), False
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    return t[0] + dt * np.arange(n), True


def interpolate(grid_s: FloatArray, time_s: ArrayLike, values: ArrayLike) -> FloatArray:
    """Return ``values`` (M, k) sampled at ``time_s`` (M,), linearly onto ``grid_s``."""
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    return np.stack([np.interp(grid_s, t, v[:, k]) for k in range(v.shape[1])], axis=1)


# --------------------------------------------------------------------------- pilots

def airplane_pilot_signals(grid_s: FloatArray, imu_t_s: ArrayLike, imu: ArrayLike, *,
                           lever_arm_m: ArrayLike, p: PerceptionParams,
                           pilot_specific_force: tuple[ArrayLike, ArrayLike] | None = None,
                           angular_acceleration: tuple[ArrayLike, ArrayLike] | None = None
                           ) -> FloatArray:
    """Return the airplane pilot's (N, 6) [f_x, f_y, f_z, p, q, r] on ``grid_s`` (uniform).

    ``imu`` (M, 6): cg specific force and body rates at ``imu_t_s``. The pilot's
    specific force is ``pilot_specific_force`` ((t, (K, 3))) where given, else seed
    eq. 2-9 from the cg along ``lever_arm_m + p.head_position_m`` with the angular
    acceleration ((t, (K, 3)), else the Savitzky-Golay derivative of the rates).
    """
    on_grid = interpolate(grid_s, imu_t_s, imu)
    omega = on_grid[:, 3:6]
    if pilot_specific_force is not None:
        f_pilot = interpolate(grid_s, *pilot_specific_force)
    else:
        if angular_acceleration is not None:
            omega_dot = interpolate(grid_s, *angular_acceleration)
        else:
            dt = float(grid_s[1] - grid_s[0]) if grid_s.size > 1 else 1.0
            omega_dot, _ = differentiate(omega, dt, p.differentiation_window_s,
                                         p.differentiation_polyorder)
        arm = np.asarray(lever_arm_m, dtype=np.float64) + p.head_position_m
        f_pilot = centroid_specific_force(on_grid[:, 0:3], omega, omega_dot, arm)  # eq. 2-9
    return np.concatenate([f_pilot, omega], axis=1)


def unwrap_pose(pose: ArrayLike) -> FloatArray:
    """Return poses (N, 6) with the Euler angles unwrapped (no 2 pi jumps along time)."""
    out = np.array(pose, dtype=np.float64)
    out[:, 3:6] = np.unwrap(out[:, 3:6], axis=0)
    return out


def simulator_pilot_signals(grid_s: FloatArray, pose: ArrayLike, p: PerceptionParams,
                            gravity_mps2: float) -> FloatArray:
    """Return the simulator pilot's (N, 6) [f_x, f_y, f_z, p, q, r] from poses on ``grid_s``.

    ``pose`` (N, 6) on the uniform ``grid_s``: [x, y, z, roll, pitch, yaw]
    (motion_base_ned). Specific force at ``p.head_position_m`` in cab axes and the cab's
    angular velocity, from Savitzky-Golay derivatives of the unwrapped pose.
    """
    s = unwrap_pose(pose)
    dt = float(grid_s[1] - grid_s[0]) if grid_s.size > 1 else 1.0
    rate, acc = differentiate(s, dt, p.differentiation_window_s, p.differentiation_polyorder)
    f = cab_specific_force(s, rate, acc, p.head_position_m, gravity_mps2)
    omega = body_rates_from_euler_rates(s[:, 3:6], rate[:, 3:6])
    return np.concatenate([f, omega], axis=1)


@dataclass(frozen=True)
class PerceivedPair:
    """Perceived signals of both pilots on one uniform grid.

    ``time_s`` (N,); ``airplane``, ``simulator`` (N, 6) perceived channels (as
    :data:`CHANNELS`); ``airplane_input``, ``simulator_input`` (N, 6) what they felt
    before the models; ``rest`` (6,) the 1 g rest; ``resampled``: the pose was not
    uniformly sampled and was interpolated onto the grid; ``simulator_tilt`` (N, 3) or
    None: the canals' answer to the tilt coordination's rotation alone (the washout's
    tilt rate in cab axes), p, q, r rad/s, when the recording has the tilt rate.
    """

    time_s: FloatArray
    airplane: FloatArray
    simulator: FloatArray
    airplane_input: FloatArray
    simulator_input: FloatArray
    rest: FloatArray
    resampled: bool
    simulator_tilt: FloatArray | None = None


def tilt_body_rates(pose: ArrayLike, tilt_rate_radps: ArrayLike) -> FloatArray:
    """Return the cab's angular velocity (N, 3) of the tilt coordination alone.

    ``pose`` (N, 6) the cab's poses, ``tilt_rate_radps`` (N, 2) the [roll, pitch] Euler
    rates of the tilt coordination (``motion/diagnostics/tilt_rate``): omega = T_E
    (roll rate, pitch rate, 0) at the cab's attitude, as for the whole rotation.
    """
    s = np.asarray(pose, dtype=np.float64)
    r = np.asarray(tilt_rate_radps, dtype=np.float64)
    rates = np.concatenate([r[:, 0:2], np.zeros((r.shape[0], 1))], axis=1)
    return body_rates_from_euler_rates(s[:, 3:6], rates)


def perceived_pair(pose_t_s: ArrayLike, pose: ArrayLike, imu_t_s: ArrayLike, imu: ArrayLike,
                   *, p: PerceptionParams, lever_arm_m: ArrayLike, gravity_mps2: float,
                   pilot_specific_force: tuple[ArrayLike, ArrayLike] | None = None,
                   angular_acceleration: tuple[ArrayLike, ArrayLike] | None = None,
                   tilt_rate: tuple[ArrayLike, ArrayLike] | None = None
                   ) -> PerceivedPair:
    """Return both pilots' perceived signals over the span both recordings cover.

    Poses (N, 6) at ``pose_t_s``; aircraft imu (M, 6) at ``imu_t_s`` (same clock).
    ``tilt_rate`` ((t, (K, 2))): the washout's tilt-coordination rates, for the
    canals' answer to the tilt alone (``simulator_tilt``; held at its ends outside
    its span). Raises :class:`PerceptionError` if pose and imu do not overlap in at
    least 3 samples.
    """
    pt = np.asarray(pose_t_s, dtype=np.float64)
    pv = np.asarray(pose, dtype=np.float64)
    it = np.asarray(imu_t_s, dtype=np.float64)
    iv = np.asarray(imu, dtype=np.float64)
    ok = np.all(np.isfinite(iv), axis=1) & np.isfinite(it)
    it, iv = it[ok], iv[ok]
    if it.size < 2 or pt.size < 3:
        raise PerceptionError('too few aircraft or pose samples for perception')
    inside = (pt >= it[0] - 1e-9) & (pt <= it[-1] + 1e-9)
    if np.count_nonzero(inside) < 3:
        raise PerceptionError('the pose and the aircraft signals do not overlap in time')
    pt, pv = pt[inside], unwrap_pose(pv[inside])
    grid, resampled = uniform_grid(pt)
    pose_grid = interpolate(grid, pt, pv) if resampled else pv
    dt = float(grid[1] - grid[0])
    a_in = airplane_pilot_signals(grid, it, iv, lever_arm_m=lever_arm_m, p=p,
                                  pilot_specific_force=pilot_specific_force,
                                  angular_acceleration=angular_acceleration)
    s_in = simulator_pilot_signals(grid, pose_grid, p, gravity_mps2)
    tilt = None
    if tilt_rate is not None and np.asarray(tilt_rate[0]).size >= 1:
        on_grid = interpolate(grid, *tilt_rate)
        tilt = perceive_rotation(dt, tilt_body_rates(pose_grid, on_grid), p)
    return PerceivedPair(time_s=grid, airplane=perceive(dt, a_in, p, gravity_mps2),
                         simulator=perceive(dt, s_in, p, gravity_mps2),
                         airplane_input=a_in, simulator_input=s_in,
                         rest=rest_level(gravity_mps2), resampled=resampled,
                         simulator_tilt=tilt)


def thresholds(p: PerceptionParams) -> FloatArray:
    """Return the six perception thresholds, (6,): m/s^2 (f_x, f_y, f_z), rad/s (p, q, r)."""
    return np.concatenate([p.specific_force_threshold_mps2, p.rate_threshold_radps])
