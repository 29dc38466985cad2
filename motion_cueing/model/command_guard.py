# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Bound every actuator command a motion platform receives: slew limits and a latched fault.

The layer a platform driver puts between ``motion/actuator_command`` and its servo
loop (``platform_sim_node`` uses it; a real driver calls the same
:class:`CommandGuard`). Per actuator:

- position: the target is clipped to the half stroke;
- velocity and acceleration: a command the actuator could follow within
  ``max_velocity_mps`` and ``max_acceleration_mps2`` is passed on exactly; a jump
  beyond them is *slewed* (approached at the limits, decelerating in time to stop
  at the target) and counted;
- plausibility: a second publisher on the command topic, joint names that are not
  ``actuator_1..6``, or a stamp earlier than the previous one latch a ``fault``:
  commands are ignored (counted) and the actuators settle to the quiescent
  extensions at the gentler ``settle_*`` limits, where they stay until
  :meth:`CommandGuard.reset` (allowed once settled).

A motion-base driver (:mod:`motion_cueing.drivers.states`) also moves through the
guard when no command is involved: :meth:`CommandGuard.ramp` (engage and park, at the
settle limits, braking first from faster online motion) and :meth:`CommandGuard.place`
(the actuators declared at rest somewhere, after an emergency stop).

With ``actuator_bandwidth_radps`` set (the first-order actuator of eq. 2-73 behind
the guard, as in ``platform_sim_node``), the per-step command speed is reduced so
that the actuator's own speed, w times its lag, stays within ``max_velocity_mps``
(a command held over a step would otherwise make it move faster at the start of
the step than the command moved on average).

Defaults: ``max_velocity_mps`` 1.2 m/s and ``max_acceleration_mps2`` 100 m/s^2,
above what the seed's cueing commands in normal use (measured with the offline
loop: cases 1, 1A, 1B at 15 Hz at most 0.31 m/s and 3.3 m/s^2; the JSBSim 737
take-off 0.21 m/s; the cruise doublets 0.77 m/s and, at their control steps,
37.5 m/s^2 at 60 Hz and 75 m/s^2 at 120 Hz: the coordinated washout passes a step
of the specific force straight into a roll-rate step) and of the order of the
actuator speeds of flight-simulator hexapods (about 1 m/s). The acceleration
default is high so that those control steps are followed up to 120 Hz; it still
turns a full-stroke step into a ramp. A platform with a lower specification sets
its own (docs/nodes.md). No ROS import: this is core code.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
ACTUATOR_NAMES = tuple(f'actuator_{i}' for i in range(1, 7))

OK = 'ok'
SLEWING = 'slewing'
SETTLING = 'settling'  # fault latched, moving to the quiescent extensions
FAULT = 'fault'  # fault latched, settled


class GuardError(ValueError):
    """The guard's limits are invalid."""


@dataclass(frozen=True)
class GuardLimits:
    """Per-actuator limits of :class:`CommandGuard` (SI units)."""

    #: Half stroke, m, about mid-stroke (targets are clipped to +-stroke_m).
    stroke_m: float = 0.762
    #: Largest actuator speed a command may ask for, m/s.
    max_velocity_mps: float = 1.2
    #: Largest actuator acceleration a command may ask for, m/s^2.
    max_acceleration_mps2: float = 100.0
    #: Speed and acceleration of the settling after a fault, m/s and m/s^2.
    settle_velocity_mps: float = 0.1
    settle_acceleration_mps2: float = 1.0
    #: Bandwidth w of a first-order actuator behind the guard (eq. 2-73), rad/s; 0:
    #: none. A command held over a step dt drives such an actuator at up to w times
    #: its lag, so the command may move at most v_max (1 - exp(-w dt)) / w per step:
    #: then the actuator itself never moves faster than v_max.
    actuator_bandwidth_radps: float = 0.0

    def __post_init__(self) -> None:
        """Check that every limit is finite and > 0."""
        for name in ('stroke_m', 'max_velocity_mps', 'max_acceleration_mps2',
                     'settle_velocity_mps', 'settle_acceleration_mps2'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise GuardError(f'{name} must be finite and > 0, got {value}')
        w = self.actuator_bandwidth_radps
        if not (math.isfinite(w) and w >= 0.0):
            raise GuardError(f'actuator_bandwidth_radps must be finite and >= 0, got {w}')

    def step_velocity_mps(self, v_max: float, dt_s: float) -> float:
        """Return the largest mean command speed over a step of dt_s (see bandwidth)."""
        w = self.actuator_bandwidth_radps
        if w == 0.0:
            return v_max
        return v_max * -math.expm1(-w * dt_s) / (w * dt_s)


class CommandGuard:
    """Slew-limit actuator commands and latch implausible command streams into a fault.

    ``quiescent_m`` (6,): the extensions the platform settles to (and starts at),
    clipped to the stroke.
    Call :meth:`command` for every received command, :meth:`publishers` with the
    number of publishers of the command topic, :meth:`settle` at the servo rate
    while faulted, :meth:`reset` to clear a settled fault.
    """

    def __init__(self, limits: GuardLimits, quiescent_m: ArrayLike) -> None:
        """Start at rest at the quiescent extensions, no fault."""
        self.limits = limits
        self.quiescent_m = np.clip(np.asarray(quiescent_m, dtype=np.float64).reshape(6),
                                   -limits.stroke_m, limits.stroke_m)
        self.position_m = self.quiescent_m.copy()
        self.velocity_mps = np.zeros(6)
        self._target_m = self.quiescent_m.copy()  # the previous target
        self._catching_up = False  # the last step was slewed
        self.fault_reason: str | None = None
        self.last_stamp_ns: int | None = None
        self.commands = 0
        self.slewed_commands = 0
        self.ignored_commands = 0
        self.faults = 0
        self.last_slewed = False

    # ------------------------------------------------------------------ state

    @property
    def faulted(self) -> bool:
        """Return True while a fault is latched."""
        return self.fault_reason is not None

    @property
    def settled(self) -> bool:
        """Return True at rest at the quiescent extensions."""
        return bool(np.array_equal(self.position_m, self.quiescent_m)
                    and not np.any(self.velocity_mps))

    @property
    def state(self) -> str:
        """Return ``ok``, ``slewing``, ``settling`` or ``fault``."""
        if self.faulted:
            return FAULT if self.settled else SETTLING
        return SLEWING if self.last_slewed else OK

    def latch(self, reason: str) -> None:
        """Latch a fault (the first reason is kept until reset)."""
        if self.fault_reason is None:
            self.fault_reason = reason
            self.faults += 1
            self.last_slewed = False

    def reset(self) -> tuple[bool, str]:
        """Clear a fault once settled; return (done, why). A new time base is accepted."""
        if not self.faulted:
            return False, 'no fault latched'
        if not self.settled:
            return False, 'still settling to the quiescent extensions'
        reason = self.fault_reason
        self.fault_reason = None
        self.last_stamp_ns = None
        return True, f'fault cleared (was: {reason})'

    # --------------------------------------------------------------- commands

    def publishers(self, count: int) -> None:
        """Latch a fault if more than one node publishes the command topic."""
        if count > 1:
            self.latch(f'{count} publishers on the command topic')

    def command(self, names: Sequence[str], position_m: ArrayLike, stamp_ns: int,
                dt_s: float) -> FloatArray | None:
        """Bound one received command: return what to drive with (6,), or None to hold.

        ``names`` and ``position_m`` as received (any order of the six names);
        ``dt_s``: the time since the previous command, s. While faulted the
        command is ignored (None: drive the settling with :meth:`settle`).
        """
        if self.faulted:
            self.ignored_commands += 1
            return None
        names = list(names)
        if sorted(names) != sorted(ACTUATOR_NAMES) or len(names) != 6:
            shown = ', '.join(names[:8]) + (' ...' if len(names) > 8 else '')
            self.latch(f'joint names are not actuator_1..6: [{shown}]')
            self.ignored_commands += 1
            return None
        if self.last_stamp_ns is not None and stamp_ns < self.last_stamp_ns:
            self.latch(f'command stamp went backwards by '
                       f'{(self.last_stamp_ns - stamp_ns) * 1e-9:.6g} s')
            self.ignored_commands += 1
            return None
        values = np.asarray(position_m, dtype=np.float64).reshape(-1)
        if values.shape != (6,) or not np.all(np.isfinite(values)) or (
                self.last_stamp_ns is not None and stamp_ns == self.last_stamp_ns) or not (
                math.isfinite(dt_s) and dt_s > 0.0):
            self.ignored_commands += 1  # non-finite, repeated stamp: hold, no fault
            return None
        self.last_stamp_ns = stamp_ns
        order = [names.index(n) for n in ACTUATOR_NAMES]
        target = np.clip(values[order], -self.limits.stroke_m, self.limits.stroke_m)
        self.commands += 1
        out, slewed = self._step(target, dt_s, self.limits.max_velocity_mps,
                                 self.limits.max_acceleration_mps2)
        self.last_slewed = slewed
        if slewed:
            self.slewed_commands += 1
        return out

    def settle(self, dt_s: float) -> FloatArray:
        """Advance the settling to the quiescent extensions by ``dt_s``; return the command."""
        out, _ = self._step(self.quiescent_m, dt_s, self.limits.settle_velocity_mps,
                            self.limits.settle_acceleration_mps2)
        return out

    def ramp(self, target_m: ArrayLike, dt_s: float) -> FloatArray:
        """Advance a ramp to ``target_m`` (6,) by ``dt_s`` at the settle limits; return it.

        A motion-base driver's engage and park (no command involved, no fault
        latched). Where an actuator moves faster than ``settle_velocity_mps`` (the
        ramp takes over from online commands) it first brakes at
        ``max_acceleration_mps2``, the commands' own bound, so that no step exceeds
        either limit; it then arrives at rest on the target. The target is clipped
        to the stroke.
        """
        lim = self.limits
        target = np.clip(np.asarray(target_m, dtype=np.float64).reshape(6),
                         -lim.stroke_m, lim.stroke_m)
        v_ramp = lim.step_velocity_mps(lim.settle_velocity_mps, dt_s)
        a_ramp = lim.settle_acceleration_mps2
        p, v = self.position_m, self.velocity_mps
        error = target - p
        v_goal = np.sign(error) * np.minimum(
            _stopping_speed(np.abs(error), a_ramp, dt_s), v_ramp)
        a = np.where(np.abs(v) > v_ramp, lim.max_acceleration_mps2, a_ramp)
        v_new = np.clip(v_goal, v - a * dt_s, v + a * dt_s)
        bound = np.maximum(v_ramp, np.abs(v) - a * dt_s)  # braking or within the ramp speed
        v_new = np.clip(v_new, -bound, bound)
        p_new = np.clip(p + v_new * dt_s, -lim.stroke_m, lim.stroke_m)
        p_new = np.where(np.abs(target - p_new) < 1e-12, target, p_new)
        self.velocity_mps = (p_new - p) / dt_s
        self.position_m = p_new
        self._target_m = target.copy()
        self._catching_up = True
        self.last_slewed = False
        return p_new.copy()

    def place(self, position_m: ArrayLike) -> None:
        """Declare the actuators at rest at ``position_m`` (6,) (clipped to the stroke).

        For a driver that has lost track of the actuators (an emergency stop, a lost
        link) and is told where they are; a latched fault stays latched.
        """
        lim = self.limits
        self.position_m = np.clip(np.asarray(position_m, dtype=np.float64).reshape(6),
                                  -lim.stroke_m, lim.stroke_m)
        self.velocity_mps = np.zeros(6)
        self._target_m = self.position_m.copy()
        self._catching_up = False
        self.last_slewed = False

    def _step(self, target: FloatArray, dt_s: float, v_max: float, a_max: float
              ) -> tuple[FloatArray, bool]:
        """Move towards ``target`` within the limits; return (new position, slewed)."""
        p, v = self.position_m, self.velocity_mps
        v_max = self.limits.step_velocity_mps(v_max, dt_s)
        error = target - p
        v_exact = error / dt_s
        v_target = (target - self._target_m) / dt_s  # the command's own speed
        self._target_m = target.copy()
        if (np.all(np.abs(v_exact) <= v_max) and np.all(np.abs(v_exact - v) <= a_max * dt_s)
                and (not self._catching_up
                     or np.all(np.abs(v_exact - v_target) <= a_max * dt_s))):
            # Followable: pass the command on exactly (bit for bit). After a slew it
            # is taken up again only at a speed it can go on with (no overshoot).
            self.position_m = target.copy()
            self.velocity_mps = v_exact
            self._catching_up = False
            return self.position_m.copy(), False
        self._catching_up = True
        # Fastest approach from which the actuator can still stop at the target,
        # within the speed limit and the acceleration available in this step.
        v_goal = np.sign(error) * np.minimum(_stopping_speed(np.abs(error), a_max, dt_s),
                                             v_max)
        v_new = np.clip(v_goal, v - a_max * dt_s, v + a_max * dt_s)
        v_new = np.clip(v_new, -v_max, v_max)
        p_new = p + v_new * dt_s
        # Arrived within rounding: snap onto the target (the velocity stays that of
        # this step; the next step brings it to rest within the acceleration limit).
        p_new = np.where(np.abs(target - p_new) < 1e-12, target, p_new)
        self.position_m = p_new
        self.velocity_mps = v_new
        return p_new.copy(), True


def _stopping_speed(dist_m: FloatArray, a_max: float, dt_s: float) -> FloatArray:
    """Return the fastest speed from which steps of ``dt_s`` can stop within ``dist_m``.

    A discrete form of sqrt(2 a |e|), never more than dist / dt (no overshoot).
    """
    # Braking by a dt per step from a dt (k + f) covers a dt^2 (k + 1)(k / 2 + f).
    unit = a_max * dt_s * dt_s
    k = np.floor(np.sqrt(0.25 + 2.0 * dist_m / unit) - 0.5)
    f = np.clip(dist_m / (unit * (k + 1.0)) - 0.5 * k, 0.0, 1.0)
    return np.asarray(np.minimum(a_max * dt_s * (k + f), dist_m / dt_s))
