# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""From datagrams to cueing input: sender tracking, plausibility, angular acceleration, lever arm.

:class:`BridgeSession` takes every datagram with its sender address and receipt
time and returns a :class:`~motion_cueing.bridges.sample.BridgeOutput` or None
(dropped, counted by reason). It is protocol-independent; the decoder turns bytes
into a :class:`~motion_cueing.bridges.sample.Sample`.

- **Sender.** The first sender's address is locked; datagrams from another address
  are dropped (``other_sender``) while the locked one is live (a datagram within
  ``stale_timeout_s``); once it has been silent that long the next sender is taken
  (``sender_changes``).
- **Sessions.** A session is a run of samples from one sender without a gap
  (longer than ``stale_timeout_s``), without the sender's clock going back and
  without a jump of the attitude the Euler rates cannot explain (> ``attitude_jump_rad``
  beyond the rates' prediction): the last two are a restart of the sender
  (``sender_restarts``). Nothing is differenced across sessions.
- **Angular acceleration.** Where the sender does not give it (FlightGear native,
  the generic protocol with a non-JSBSim aircraft, X-Plane DATA) it is the backward
  difference of successive body rates, (omega_k - omega_k-1) / dt: the derivative
  at the midpoint of the two packets, so it lags by half a packet interval
  (8.3 ms at 60 Hz) and a step of the angular acceleration appears as a ramp over
  one interval (60 Hz rates cannot hold more). dt is the difference of the sender's
  clock where the packet carries one (generic, RREF); else the sender is taken to
  send at a fixed rate (JSBSim does) and dt is its packet period: ``packet_rate_hz``
  if given, else estimated from the receipt intervals of the last 2 s (their mean,
  without the outliers), so the jitter and the bursts of delivery (a sender that
  stalled and catches up) do not enter the derivative. The first sample of a
  session only seeds the difference and is not published (``seed_packets``).
- **Lever arm** (eq. 2-9, ``pilot_position_m`` = r from the cg to the eye point):
  f_cg = f_pilot - (omega_dot x r + omega x (omega x r)) for senders that give the
  pilot's specific force (FlightGear, JSBSim); f_pilot = f_cg + the same for X-Plane.
- **Plausibility.** A sample with a non-finite value, a specific force, rate or
  angular acceleration beyond the limits, or an attitude out of range is dropped.
  A derived angular acceleration beyond the limit means the rates jumped: the
  sample is dropped and seeds a new session.
- **Stamps** are the receipt times, made strictly increasing (the cueing node
  rejects a stamp that does not move forward).
"""

from __future__ import annotations

import collections
import itertools
from dataclasses import dataclass
import math
import statistics
from typing import Any, Callable

import numpy as np

from motion_cueing.bridges.sample import (BridgeError, BridgeOutput, IMPLAUSIBLE, LONG,
                                          NON_FINITE, OTHER_SENDER, PacketError, REASONS,
                                          REPEATED, Sample, Vector)
from motion_cueing.model.input_transform import centroid_specific_force
from motion_cueing.model.kinematics import euler_rates_from_body_rates

Decoder = Callable[[bytes], Sample | None]
_PERIOD_WINDOW = 121  # receipt times of the packet-period estimate (2 s at 60 Hz)


@dataclass(frozen=True)
class SessionLimits:
    """Plausibility and timing limits of :class:`BridgeSession` (all > 0).

    The first three are the cueing node's input limits (its defaults).
    """

    stale_timeout_s: float = 0.5
    max_specific_force_mps2: float = 100.0
    max_rate_radps: float = 10.0
    max_angular_acceleration_radps2: float = 100.0
    attitude_jump_rad: float = 0.1
    packet_rate_hz: float = 0.0  # 0: estimated from the receipt times

    def __post_init__(self) -> None:
        """Check every limit is finite and > 0; raise :class:`BridgeError`."""
        for name, value in self.__dict__.items():
            ok = isinstance(value, (int, float)) and math.isfinite(value) and (
                value > 0.0 or (value == 0.0 and name == 'packet_rate_hz'))
            if not ok:
                raise BridgeError(f'{name} must be a finite number > 0, got {value!r}')


@dataclass
class _Last:
    t_ns: int
    sample: Sample
    omega: np.ndarray


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class BridgeSession:
    """Turn the datagrams of one bridge into cueing input (see the module docstring)."""

    def __init__(self, decode: Decoder, pilot_position_m: Any = (0.0, 0.0, 0.0),
                 limits: SessionLimits | None = None) -> None:
        """Decode with ``decode``; ``pilot_position_m``: cg -> eye point, body FRD, m (3,)."""
        r = np.asarray(pilot_position_m, dtype=np.float64)
        if r.shape != (3,) or not np.all(np.isfinite(r)) or float(np.max(np.abs(r))) > 200.0:
            raise BridgeError(f'pilot_position_m must be 3 finite numbers within 200 m, got '
                              f'{list(np.ravel(r))}')
        self.decode = decode
        self.pilot_position_m = r
        self.limits = limits or SessionLimits()
        self._stale_ns = int(self.limits.stale_timeout_s * 1e9)
        self.counters: dict[str, int] = {
            'packets': 0, 'published': 0, 'rejected': 0, 'seed_packets': 0,
            'partial_packets': 0, 'session_starts': 0, 'sender_changes': 0,
            'sender_restarts': 0, **{f'rejected_{r}': 0 for r in REASONS}}
        self.sender: tuple[str, int] | None = None
        self.last_reject_reason = ''
        self._sender_last_ns: int | None = None
        self._receipts_ns: collections.deque[int] = collections.deque(maxlen=_PERIOD_WINDOW)
        self._last: _Last | None = None
        self._last_packet_ns: int | None = None
        self._last_out_ns: int | None = None

    # ------------------------------------------------------------------ input

    def process(self, data: bytes, sender: tuple[str, int], t_ns: int,
                truncated: bool = False) -> BridgeOutput | None:
        """Take one datagram received at ``t_ns`` (ns) from ``sender``; return the output or None.

        ``truncated``: the datagram was longer than the receive buffer.
        """
        self.counters['packets'] += 1
        self._last_packet_ns = t_ns
        if not self._take_sender(sender, t_ns):
            return self._reject(OTHER_SENDER, f'from {_address(sender)} while '
                                f'{_address(self.sender)} sends')
        if truncated:
            return self._reject(LONG, 'datagram longer than the receive buffer')
        try:
            sample = self.decode(data)
        except PacketError as exc:
            return self._reject(exc.reason, exc.detail)
        if sample is None:
            self.counters['partial_packets'] += 1
            return None
        return self._take_sample(sample, t_ns)

    def _take_sender(self, sender: tuple[str, int], t_ns: int) -> bool:
        if self.sender is not None and sender != self.sender:
            assert self._sender_last_ns is not None
            if t_ns - self._sender_last_ns <= self._stale_ns:
                return False
            self.counters['sender_changes'] += 1
            self._receipts_ns.clear()
            self._last = None
        if self._receipts_ns and not 0 < t_ns - self._receipts_ns[-1] <= self._stale_ns:
            self._receipts_ns.clear()  # a gap: the rate may have changed
        self._receipts_ns.append(t_ns)
        self.sender = sender
        self._sender_last_ns = t_ns
        return True

    def _reject(self, reason: str, detail: str) -> BridgeOutput | None:
        self.counters['rejected'] += 1
        self.counters[f'rejected_{reason}'] += 1
        self.last_reject_reason = f'{reason}: {detail}'
        return None

    def _implausible(self, s: Sample) -> str:
        lim = self.limits
        if max(map(abs, s.f_body_mps2)) > lim.max_specific_force_mps2:
            return f'|f| > {lim.max_specific_force_mps2} m/s^2'
        if max(map(abs, s.omega_body_radps)) > lim.max_rate_radps:
            return f'|rate| > {lim.max_rate_radps} rad/s'
        if (s.omega_dot_body_radps2 is not None
                and max(map(abs, s.omega_dot_body_radps2)) > lim.max_angular_acceleration_radps2):
            return f'|angular acceleration| > {lim.max_angular_acceleration_radps2} rad/s^2'
        roll, pitch, heading = s.attitude_rad
        tol = 1e-3
        if abs(roll) > math.pi + tol or abs(pitch) > 0.5 * math.pi + tol or \
                abs(heading) > 2.0 * math.pi + tol:
            return 'attitude out of range (roll, pitch, heading)'
        return ''

    def packet_period_s(self) -> float | None:
        """Return the sender's packet period, s: 1 / packet_rate_hz, else estimated.

        The estimate is the mean of the receipt intervals of the last 2 s that lie
        within half and one and a half times their median (None before two
        packets): the jitter of single receipts averages out, and the gap and the
        burst of a sender that stalled and catches up are left out.
        """
        if self.limits.packet_rate_hz > 0.0:
            return 1.0 / self.limits.packet_rate_hz
        t = self._receipts_ns
        if len(t) < 2:
            return None
        intervals = [b - a for a, b in zip(t, itertools.islice(t, 1, None))]
        m = statistics.median(intervals)
        usable = [d for d in intervals if 0.5 * m <= d <= 1.5 * m]
        return sum(usable) / len(usable) * 1e-9

    def _dt_s(self, s: Sample, last: _Last, t_ns: int) -> float:
        if s.sender_time_s is not None and last.sample.sender_time_s is not None:
            return s.sender_time_s - last.sample.sender_time_s
        period = self.packet_period_s()  # one packet, one period of the sender's clock
        return period if period is not None else max((t_ns - last.t_ns) * 1e-9, 1e-3)

    def _attitude_jumped(self, s: Sample, last: _Last, dt_s: float) -> bool:
        if max(abs(s.attitude_rad[1]), abs(last.sample.attitude_rad[1])) > math.radians(80.0):
            return False  # near +-90 deg pitch the Euler rates are ill-conditioned
        rates = [euler_rates_from_body_rates(x.omega_body_radps, x.attitude_rad[0],
                                             x.attitude_rad[1]) for x in (s, last.sample)]
        predicted = 0.5 * (rates[0] + rates[1]) * dt_s
        for k in range(3):
            moved = _wrap(s.attitude_rad[k] - last.sample.attitude_rad[k])
            if abs(_wrap(moved - float(predicted[k]))) > self.limits.attitude_jump_rad:
                return True
        return False

    def _take_sample(self, s: Sample, t_ns: int) -> BridgeOutput | None:
        if not all(map(math.isfinite, s.values())):
            return self._reject(NON_FINITE, 'a value is not finite')
        why = self._implausible(s)
        if why:
            return self._reject(IMPLAUSIBLE, why)
        omega = np.array(s.omega_body_radps, dtype=np.float64)
        last = self._last
        dt_s = 0.0
        if last is not None and t_ns - last.t_ns > self._stale_ns:
            last = None  # a gap: a new session
        if last is not None:
            dt_s = self._dt_s(s, last, t_ns)
            if dt_s == 0.0:
                return self._reject(REPEATED, "the sender's time did not move forward")
            if dt_s < 0.0 or self._attitude_jumped(s, last, dt_s):
                self.counters['sender_restarts'] += 1
                last = None
            elif dt_s > self.limits.stale_timeout_s:
                last = None  # the sender's clock jumped ahead (a pause, a reset)
        this = _Last(t_ns, s, omega)
        if last is None:
            self.counters['session_starts'] += 1
        derived = s.omega_dot_body_radps2 is None
        if not derived:
            omega_dot = np.array(s.omega_dot_body_radps2, dtype=np.float64)
        elif last is None:
            self._last = this
            self.counters['seed_packets'] += 1
            return None
        else:
            omega_dot = (omega - last.omega) / dt_s
            limit = self.limits.max_angular_acceleration_radps2
            if float(np.max(np.abs(omega_dot))) > limit:
                self._last = this
                self.counters['session_starts'] += 1
                return self._reject(IMPLAUSIBLE, 'the rates jumped (derived |angular '
                                    f'acceleration| > {limit} rad/s^2)')
        self._last = this
        # eq. 2-9: the tangential and centripetal terms of the eye point's lever arm
        lever = centroid_specific_force(np.zeros(3), omega, omega_dot, self.pilot_position_m)
        f = np.array(s.f_body_mps2, dtype=np.float64)
        f_cg, f_pilot = (f - lever, f) if s.f_at_pilot else (f, f + lever)
        if not (np.all(np.isfinite(f_cg)) and np.all(np.isfinite(f_pilot))):
            return self._reject(NON_FINITE, 'the lever-arm terms are not finite')
        if float(np.max(np.abs(np.concatenate([f_cg, f_pilot])))) > \
                self.limits.max_specific_force_mps2:
            return self._reject(IMPLAUSIBLE, f'|f| at the cg or the pilot > '
                                f'{self.limits.max_specific_force_mps2} m/s^2')
        stamp = t_ns if self._last_out_ns is None or t_ns > self._last_out_ns \
            else self._last_out_ns + 1
        self._last_out_ns = stamp
        self.counters['published'] += 1
        return BridgeOutput(t_ns=stamp, attitude_rad=s.attitude_rad,
                            omega_body_radps=_vec(omega), omega_dot_body_radps2=_vec(omega_dot),
                            f_cg_body_mps2=_vec(f_cg), f_pilot_body_mps2=_vec(f_pilot),
                            omega_dot_derived=derived)

    # ----------------------------------------------------------------- status

    def stale(self, now_ns: int) -> bool:
        """Return whether nothing was published for ``stale_timeout_s`` (or ever)."""
        return self._last_out_ns is None or now_ns - self._last_out_ns > self._stale_ns

    def status(self, now_ns: int) -> dict[str, Any]:
        """Return the counters and state for the diagnostics (ages in s, at ``now_ns``)."""
        def age(t: int | None) -> float:
            return round((now_ns - t) * 1e-9, 6) if t is not None else -1.0

        period = self.packet_period_s()
        return {**self.counters, 'sender': _address(self.sender),
                'last_packet_age_s': age(self._last_packet_ns),
                'last_sample_age_s': age(self._last_out_ns),
                'stale': self.stale(now_ns),
                'packet_period_s': round(period, 6) if period is not None else -1.0,
                'last_reject_reason': self.last_reject_reason}


def _vec(v: np.ndarray) -> Vector:
    x, y, z = (float(a) for a in v)
    return x, y, z


def _address(sender: tuple[str, int] | None) -> str:
    return '' if sender is None else f'{sender[0]}:{sender[1]}'
