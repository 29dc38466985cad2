# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The driver's states: parked, engaging, online, parking, estop (docs/driver.md).

``parked`` --engage--> ``engaging`` (a ramp from the park position to the null pose's
extensions, eq. 2-70 at the null pose) --> ``online`` (the latest command through
the :class:`~motion_cueing.model.command_guard.CommandGuard`) --park, the watchdog (no
command for ``command_timeout_s`` once commands came), a guard fault--> ``parking`` (a
ramp to the park extensions) --> ``parked``. ``estop``
(from any state, or a lost serial link) stops the motion output at once and latches
until :meth:`MotionDriver.reset`, which declares the rig at rest in its park
position. Nothing is sent while parked or in estop.

Every packet is one output cycle at ``output_rate_hz``. The ramps are the guard's
(:meth:`CommandGuard.ramp`: ``settle_velocity_mps``, ``settle_acceleration_mps2``,
braking from online speeds at ``max_acceleration_mps2``), so no transition is a
step; online, the guard bounds velocity, acceleration and stroke, and latches a
fault for a second publisher, wrong joint names or stamps going backwards. The
guard is built with the park extensions as its quiescent position: a fault settles
there and is cleared by ``reset`` once parked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.drivers import DriverError
from motion_cueing.drivers.packet import PacketFormat
from motion_cueing.model.command_guard import CommandGuard

FloatArray = NDArray[np.float64]

PARKED = 'parked'
ENGAGING = 'engaging'
ONLINE = 'online'
PARKING = 'parking'
ESTOP = 'estop'
STATES = (PARKED, ENGAGING, ONLINE, PARKING, ESTOP)
#: States in which motion packets are sent.
MOVING = (ENGAGING, ONLINE, PARKING)


@dataclass(frozen=True)
class DriverSettings:
    """Timing and raw packets of :class:`MotionDriver` (SI units)."""

    #: Packets per second while engaging, online and parking, Hz.
    output_rate_hz: float = 100.0
    #: Online, no new accepted command for this long after one came: park (the
    #: watchdog), s. Before the first command an engaged rig holds the null pose.
    command_timeout_s: float = 0.5
    #: Raw packets sent once before the engage ramp, after parking, on estop.
    engage_packet: bytes = b''
    park_packet: bytes = b''
    estop_packet: bytes = b''

    def __post_init__(self) -> None:
        """Check the rates."""
        if not (math.isfinite(self.output_rate_hz) and 1.0 <= self.output_rate_hz <= 2000.0):
            raise DriverError(f'output_rate_hz must be 1..2000, got {self.output_rate_hz}')
        if not (math.isfinite(self.command_timeout_s) and self.command_timeout_s > 0.0):
            raise DriverError(f'command_timeout_s must be > 0, got {self.command_timeout_s}')

    @property
    def period_s(self) -> float:
        """Return the output period, s."""
        return 1.0 / self.output_rate_hz


@dataclass
class Tick:
    """What one output cycle sends, in order: ``raw_before``, ``packet``, ``raw_after``.

    ``extensions_m`` (6,): what the controller reads from ``packet`` (decoded, so the
    quantisation shows); ``command_stamp_ns``: the stamp of the command ``packet``
    carries for the first time (online), else None; ``repeat``: an online packet that
    carries no new command (the latest one again, or the null pose before the first).
    """

    raw_before: list[bytes] = field(default_factory=list)
    packet: bytes | None = None
    raw_after: list[bytes] = field(default_factory=list)
    extensions_m: FloatArray | None = None
    command_stamp_ns: int | None = None
    repeat: bool = False


class MotionDriver:
    """The driver's state machine over a packet format and a command guard (no I/O).

    ``guard``: its quiescent extensions are the park position (6,), m; the driver
    starts there, parked. ``null_m`` (6,): the extensions of the null pose, m, the
    end of the engage ramp.
    """

    def __init__(self, fmt: PacketFormat, guard: CommandGuard, null_m: ArrayLike,
                 settings: DriverSettings) -> None:
        """Start parked at the guard's quiescent (park) extensions."""
        self.format = fmt
        self.guard = guard
        self.settings = settings
        self.null_m = np.asarray(null_m, dtype=np.float64).reshape(6)
        stroke = guard.limits.stroke_m
        if not np.all(np.abs(self.null_m) <= stroke):
            raise DriverError('the null pose is outside the stroke: nothing to engage to')
        self.park_m = guard.quiescent_m.copy()
        self.state = PARKED
        self.reason = 'started'
        self._pending: list[bytes] = []
        self._new_stamp_ns: int | None = None
        self._last_command_s: float | None = None  # the watchdog runs from the first command
        self.packets = 0
        self.clamped_packets = 0
        self.commands_not_online = 0
        self.watchdog_parks = 0
        self.transitions = 0

    # ------------------------------------------------------------------ states

    def _enter(self, state: str, reason: str) -> None:
        self.state = state
        self.reason = reason
        self.transitions += 1

    def engage(self, now_s: float) -> tuple[bool, str]:
        """Start the ramp to the null pose (only when parked, no fault latched)."""
        if self.state != PARKED:
            return False, f'cannot engage while {self.state}'
        if self.guard.faulted:
            return False, f'fault latched ({self.guard.fault_reason}): call reset first'
        self.guard.last_stamp_ns = None  # a new command time base is accepted
        if self.settings.engage_packet:
            self._pending.append(self.settings.engage_packet)
        self._enter(ENGAGING, 'engage requested')
        return True, 'engaging: ramp to the null pose'

    def park(self, reason: str = 'park requested') -> tuple[bool, str]:
        """Start the ramp to the park position (from engaging or online)."""
        if self.state in (ENGAGING, ONLINE):
            self._enter(PARKING, reason)
            return True, f'parking ({reason})'
        return False, f'nothing to park: {self.state}'

    def estop(self, reason: str = 'estop requested') -> tuple[bool, str, bytes]:
        """Stop the motion output now and latch; return (done, why, packet to send now)."""
        self._pending.clear()
        was = self.state
        self._enter(ESTOP, reason)
        return True, f'estop latched (was {was})', self.settings.estop_packet

    def reset(self) -> tuple[bool, str]:
        """Clear an estop (the rig is then taken to be at rest parked) or a guard fault."""
        if self.state == ESTOP:
            self.guard.place(self.park_m)
            if self.guard.faulted:
                self.guard.reset()
            self._enter(PARKED, 'reset after estop')
            return True, 'estop cleared: parked (the rig is taken to be at its park position)'
        if self.state == PARKED and self.guard.faulted:
            done, why = self.guard.reset()
            return done, why
        return False, f'nothing to reset: {self.state}, no fault latched'

    def link_lost(self, reason: str) -> None:
        """Latch estop: a link that carried motion went away (where the rig is, is unknown)."""
        if self.state in MOVING:
            self._pending.clear()
            self._enter(ESTOP, reason)

    # --------------------------------------------------------------- commands

    def command(self, names: Sequence[str], position_m: ArrayLike, stamp_ns: int,
                dt_s: float, now_s: float) -> bool:
        """Take one received command; return whether it became the latest guarded one."""
        if self.state != ONLINE:
            self.commands_not_online += 1
            return False
        out = self.guard.command(names, position_m, stamp_ns, dt_s)
        if out is None:
            return False
        self._new_stamp_ns = stamp_ns
        self._last_command_s = now_s
        return True

    def publishers(self, count: int) -> None:
        """Tell the guard how many nodes publish the command topic (> 1: fault)."""
        self.guard.publishers(count)

    # ------------------------------------------------------------------ output

    def tick(self, now_s: float) -> Tick:
        """Advance one output cycle at ``now_s`` (monotonic seconds); return what to send."""
        out = Tick(raw_before=self._pending)
        self._pending = []
        dt = self.settings.period_s
        if self.state == ONLINE:
            if self.guard.faulted:
                self._enter(PARKING, f'guard fault: {self.guard.fault_reason}')
            elif (self._last_command_s is not None
                  and now_s - self._last_command_s > self.settings.command_timeout_s):
                self.watchdog_parks += 1
                self._enter(PARKING, f'watchdog: no command for '
                                     f'{self.settings.command_timeout_s:g} s')
        if self.state == ENGAGING:
            target = self.guard.ramp(self.null_m, dt)
            if self._at_rest(self.null_m):
                self._enter(ONLINE, 'at the null pose')
                self._last_command_s = None  # holding the null pose until commands come
                self._new_stamp_ns = None
        elif self.state == ONLINE:
            target = self.guard.position_m.copy()
            out.command_stamp_ns, self._new_stamp_ns = self._new_stamp_ns, None
            out.repeat = out.command_stamp_ns is None
        elif self.state == PARKING:
            target = self.guard.ramp(self.park_m, dt)
            if self._at_rest(self.park_m):
                self._enter(PARKED, f'{self.reason}: at the park position')
                if self.settings.park_packet:
                    out.raw_after.append(self.settings.park_packet)
        else:
            return out
        try:
            packet, _counts, clamped = self.format.encode(target)
        except DriverError as exc:  # cannot happen with guarded values: stop, say why
            self._enter(ESTOP, f'cannot encode: {exc}')
            return out
        decoded = self.format.decode(packet)
        out.packet = packet
        out.extensions_m = np.where(np.isnan(decoded), target, decoded)
        self.packets += 1
        self.clamped_packets += int(np.any(clamped))
        return out

    def _at_rest(self, target_m: FloatArray) -> bool:
        g = self.guard
        return bool(np.array_equal(g.position_m, target_m) and not np.any(g.velocity_mps))

    def worst_park_time_s(self) -> float:
        """Return a generous bound on the time from any motion to parked, s.

        Twice the ramp over the whole stroke plus braking, and 2 s: a late output
        timer (a loaded machine) makes the ramp slower, never its steps larger.
        """
        lim = self.guard.limits
        v, a = lim.settle_velocity_mps, lim.settle_acceleration_mps2
        ramp_s = 2.0 * lim.stroke_m / v + v / a + lim.max_velocity_mps / lim.max_acceleration_mps2
        return 2.0 * ramp_s + 2.0
