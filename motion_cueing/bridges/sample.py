# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""What a decoder makes of one datagram, what the bridge makes of it, and why one is dropped.

Every decoder (:mod:`motion_cueing.bridges.flightgear`, :mod:`motion_cueing.bridges.xplane`)
turns the bytes of one datagram into a :class:`Sample` in SI units and body FRD
axes, or raises :class:`PacketError` naming one of :data:`REASONS`.
:class:`motion_cueing.bridges.session.BridgeSession` turns samples into
:class:`BridgeOutput` (the cueing input: cg specific force, body rates, angular
acceleration, pilot specific force, attitude).
"""

from __future__ import annotations

from dataclasses import dataclass

# Why a datagram was dropped (the ``rejected_<reason>`` counters of the diagnostics).
SHORT = 'short'                  # smaller than the protocol's header
TRUNCATED = 'truncated'          # a header, but the body is cut (part of a record or line)
LONG = 'long'                    # more bytes than the format holds (or over the buffer)
WRONG_VERSION = 'wrong_version'  # net_fdm version field other than 24 / 25
WRONG_FORMAT = 'wrong_format'    # not this protocol's header (e.g. RREF where DATA is read)
MALFORMED = 'malformed'          # text that is not numbers, bytes that are not ASCII
INCOMPLETE = 'incomplete'        # a required row (X-Plane DATA) is missing
NOT_RUNNING = 'not_running'      # the sender's time is zero: its flight model has not started
NON_FINITE = 'non_finite'        # a value (or a result) is NaN or infinite
IMPLAUSIBLE = 'implausible'      # a value beyond the plausibility limits
REPEATED = 'repeated'            # the sender's time did not move forward (paused, duplicate)
OTHER_SENDER = 'other_sender'    # from an address other than the live sender's
REASONS = (SHORT, TRUNCATED, LONG, WRONG_VERSION, WRONG_FORMAT, MALFORMED, INCOMPLETE,
           NOT_RUNNING, NON_FINITE, IMPLAUSIBLE, REPEATED, OTHER_SENDER)

Vector = tuple[float, float, float]


class BridgeError(ValueError):
    """A bridge setting is invalid (protocol name, limits, lever arm)."""


class PacketError(ValueError):
    """A datagram is dropped; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, detail: str) -> None:
        """Record why (``reason``) and a one-line ``detail``."""
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class Sample:
    """One frame of the sender, decoded: SI units, body axes FRD.

    ``attitude_rad``: (roll phi, pitch theta, true heading psi), ZYX, rad.
    ``omega_body_radps``: body rates (P, Q, R), rad/s.
    ``f_body_mps2``: specific force, m/s^2, at the pilot's eye point if
    ``f_at_pilot`` (FlightGear, JSBSim) or at the cg (X-Plane).
    ``omega_dot_body_radps2``: body angular acceleration if the sender gives it, else None.
    ``sender_time_s``: the sender's own clock if the packet carries one, else None.
    """

    attitude_rad: Vector
    omega_body_radps: Vector
    f_body_mps2: Vector
    f_at_pilot: bool
    omega_dot_body_radps2: Vector | None = None
    sender_time_s: float | None = None

    def values(self) -> tuple[float, ...]:
        """Return every number of the sample (for the finiteness check)."""
        out: tuple[float, ...] = self.attitude_rad + self.omega_body_radps + self.f_body_mps2
        if self.omega_dot_body_radps2 is not None:
            out += self.omega_dot_body_radps2
        if self.sender_time_s is not None:
            out += (self.sender_time_s,)
        return out


@dataclass(frozen=True)
class BridgeOutput:
    """What the bridge publishes for one sample (stamped ``t_ns``, the receipt time).

    ``f_cg_body_mps2`` (aircraft/imu), ``omega_body_radps`` (aircraft/imu),
    ``omega_dot_body_radps2`` (aircraft/angular_acceleration),
    ``f_pilot_body_mps2`` (aircraft/pilot_specific_force), ``attitude_rad``
    (aircraft/imu orientation); ``omega_dot_derived``: the angular acceleration is
    the bridge's backward difference (else the sender's).
    """

    t_ns: int
    attitude_rad: Vector
    omega_body_radps: Vector
    omega_dot_body_radps2: Vector
    f_cg_body_mps2: Vector
    f_pilot_body_mps2: Vector
    omega_dot_derived: bool
