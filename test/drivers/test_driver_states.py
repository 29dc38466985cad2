# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The driver's state machine: ramps never step, the watchdog parks, estop latches.

Every check is on the packets (decoded as a controller would) against the limits
and positions stated in docs/driver.md: ramp speed and acceleration, the null pose
of eq. 2-70, the park extensions, the guard's velocity bound online.
"""

from __future__ import annotations

import numpy as np
import pytest

from motion_cueing.drivers.packet import AxisMapping, PacketFormat
from motion_cueing.drivers.states import (DriverSettings, ENGAGING, ESTOP, MotionDriver, ONLINE,
                                          PARKED, PARKING)
from motion_cueing.model.command_guard import ACTUATOR_NAMES, CommandGuard, GuardLimits
from motion_cueing.model.kinematics import quiescent_extension
from motion_cueing.model.params import load_params

GEOMETRY = load_params(None).platform
NULL = quiescent_extension(GEOMETRY)
S = GEOMETRY.stroke_m
PARK = np.full(6, -GEOMETRY.usable_stroke_m)
RATE = 200.0
DT = 1.0 / RATE
V_RAMP, A_RAMP, V_MAX, A_MAX = 0.3, 2.0, 1.2, 100.0
FMT = PacketFormat('<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>',
                   AxisMapping(16, -S, S), 'binary_be')
LSB = FMT.mapping.lsb_m


def make(**settings) -> MotionDriver:
    limits = GuardLimits(stroke_m=S, max_velocity_mps=V_MAX, max_acceleration_mps2=A_MAX,
                         settle_velocity_mps=V_RAMP, settle_acceleration_mps2=A_RAMP)
    return MotionDriver(FMT, CommandGuard(limits, PARK), NULL,
                        DriverSettings(output_rate_hz=RATE, **settings))


def run(driver: MotionDriver, t0: float, n: int, feed=None):
    """Tick n times from t0; ``feed(k, t)`` may send commands first; return the ticks."""
    ticks = []
    for k in range(n):
        t = t0 + k * DT
        if feed is not None:
            feed(k, t)
        ticks.append(driver.tick(t))
    return ticks


def sent(ticks) -> np.ndarray:
    return np.array([FMT.decode(t.packet) for t in ticks if t.packet is not None])


def check_ramp(x: np.ndarray, v_max: float, a_max: float) -> None:
    """Speeds and accelerations between packets within the limits (plus quantisation)."""
    v = np.diff(x, axis=0) / DT
    assert np.max(np.abs(v)) <= v_max + 2 * LSB / DT
    assert np.max(np.abs(np.diff(v, axis=0)) / DT) <= a_max + 4 * LSB / DT ** 2


def engage(driver: MotionDriver, t0: float = 0.0):
    """Engage and tick until online; return (the ticks, the time after them)."""
    assert driver.engage(t0)[0]
    ticks = []
    while driver.state == ENGAGING and len(ticks) < 3.0 / V_RAMP * RATE:
        ticks.append(driver.tick(t0 + len(ticks) * DT))
    assert driver.state == ONLINE
    return ticks, t0 + len(ticks) * DT


def test_engage_ramps_from_park_to_the_null_pose_and_watchdog_parks():
    d = make(engage_packet=b'E', park_packet=b'P', command_timeout_s=0.2)
    assert d.state == PARKED
    assert all(t.packet is None and not t.raw_before for t in run(d, -1.0, 20))  # silent
    ticks, t = engage(d)
    assert ticks[0].raw_before == [b'E']
    x = sent(ticks)
    assert np.all(np.abs(x[0] - PARK) <= V_RAMP * DT + LSB)  # starts at the park position
    assert np.all(np.abs(x[-1] - NULL) <= 0.5 * LSB)  # ends at the null pose (eq. 2-70)
    check_ramp(np.vstack([PARK, x]), V_RAMP, A_RAMP)
    # No command yet: the null pose is held (the watchdog waits for the first command).
    held = sent(run(d, t, int(0.5 * RATE)))
    assert d.state == ONLINE and np.all(np.abs(held - NULL) <= 0.5 * LSB)
    t += 0.5
    assert d.command(ACTUATOR_NAMES, NULL, 10**9, 0.01, t)
    # Then no command for command_timeout_s: the watchdog parks, on a ramp, then silence.
    ticks = run(d, t, int((0.2 + 3.0 / V_RAMP) * RATE))
    states = [tk for tk in ticks if tk.packet is not None]
    assert d.state == PARKED and d.watchdog_parks == 1 and 'watchdog' in d.reason
    assert len(states) > 0.2 * RATE
    x = sent(ticks)
    assert np.all(np.abs(x[-1] - PARK) <= 0.5 * LSB)
    check_ramp(np.vstack([NULL, x]), V_RAMP, A_RAMP)
    assert ticks[len(states) - 1].raw_after == [b'P']  # after the last motion packet
    assert all(tk.packet is None for tk in run(d, t + 100.0, 50))


def test_online_packets_are_the_latest_guarded_commands_and_bad_ones_never_get_out():
    d = make(command_timeout_s=0.5)
    _ticks, t0 = engage(d)
    cmd_dt = 1.0 / 30.0
    history = []

    def feed(k, t):
        if k % 7 == 0:  # about 28.6 Hz, stamped at 30 Hz steps
            i = k // 7
            stamp = 10**9 + int(i * cmd_dt * 1e9)
            value = NULL + 0.1 * np.sin(2 * np.pi * 0.5 * i * cmd_dt + np.arange(6))
            if i % 10 == 3:
                value = value.copy()
                value[2] = np.nan  # ignored, no fault
            elif i % 10 == 6:
                value = value + 5.0  # beyond the stroke: clipped, slewed within the bound
            accepted = d.command(ACTUATOR_NAMES, value, stamp, cmd_dt, t)
            if accepted:
                history.append(d.guard.position_m.copy())
            assert accepted == (i % 10 != 3)

    ticks = run(d, t0, int(2.0 * RATE), feed)
    assert d.state == ONLINE
    x = sent(ticks)
    assert np.all(np.abs(x) <= S)
    for row in x[10:]:  # every packet is one of the guarded commands within 1 LSB
        assert min(np.max(np.abs(row - h)) for h in history) <= LSB
    # Between two packets the wire moves at most one guarded command step.
    assert np.max(np.abs(np.diff(x, axis=0))) <= V_MAX * cmd_dt + 2 * LSB
    assert d.guard.ignored_commands >= 5 and d.guard.slewed_commands > 0
    new = [tk.command_stamp_ns for tk in ticks if tk.command_stamp_ns is not None]
    assert new == sorted(new) and len(new) == len(history)
    # The others repeat the latest command (not fed back again).
    assert all(tk.repeat == (tk.command_stamp_ns is None) for tk in ticks)


def test_a_guard_fault_parks_and_engage_waits_for_reset():
    d = make()
    _ticks, t = engage(d)
    assert d.command(ACTUATOR_NAMES, NULL, 2 * 10**9, 0.01, t)
    assert not d.command(ACTUATOR_NAMES, NULL, 10**9, 0.01, t)  # stamp went backwards
    assert d.guard.faulted
    ticks = run(d, t, int(4.0 / V_RAMP * RATE))
    assert d.state == PARKED and 'guard fault' in d.reason
    assert np.all(np.abs(sent(ticks)[-1] - PARK) <= 0.5 * LSB)
    done, why = d.engage(t)
    assert not done and 'reset' in why
    assert d.reset()[0] and not d.guard.faulted
    assert d.engage(t)[0] and d.state == ENGAGING


def test_estop_latches_until_reset_and_park_is_refused_when_parked():
    d = make(estop_packet=b'STOP')
    _ticks, t = engage(d)
    done, _why, packet = d.estop()
    assert done and packet == b'STOP' and d.state == ESTOP
    assert all(tk.packet is None for tk in run(d, t, 100))
    assert not d.command(ACTUATOR_NAMES, NULL, 5 * 10**9, 0.01, t)
    assert not d.engage(t)[0] and not d.park()[0]
    assert d.state == ESTOP
    assert d.reset()[0] and d.state == PARKED
    assert np.array_equal(d.guard.position_m, PARK)  # taken to be parked
    assert not d.park()[0] and not d.reset()[0]
    d.engage(t)
    d.link_lost('serial: link lost')  # a link lost while moving: estop, latched
    assert d.state == ESTOP and d.reason == 'serial: link lost'


def test_park_from_fast_online_motion_brakes_within_the_command_limit():
    d = make(command_timeout_s=10.0)
    _ticks, t = engage(d)
    cmd_dt = 0.01
    for i in range(40):  # ramp to 1.0 m/s on every actuator
        v = min(1.0, 0.1 * i)
        d.command(ACTUATOR_NAMES, d.guard.position_m + v * cmd_dt, 10**9 + i * 10**7, cmd_dt,
                  t)
    assert d.park('test')[0] and d.state == PARKING
    before = d.guard.position_m.copy()
    ticks = run(d, t, int(8.0 / V_RAMP * RATE))
    assert d.state == PARKED
    x = np.vstack([before - 1.0 * DT, before, sent(ticks)])
    v = np.diff(x, axis=0) / DT
    assert np.max(np.abs(np.diff(v, axis=0)) / DT) <= A_MAX + 4 * LSB / DT ** 2
    assert np.max(np.abs(v[5:])) <= V_RAMP + 2 * LSB / DT  # braked to the ramp speed
    assert np.all(np.abs(x[-1] - PARK) <= 0.5 * LSB)


@pytest.mark.parametrize('kw', [{'output_rate_hz': 0.0}, {'output_rate_hz': 5000.0},
                                {'command_timeout_s': 0.0}])
def test_bad_settings_are_refused(kw):
    from motion_cueing.drivers import DriverError

    with pytest.raises(DriverError):
        DriverSettings(**kw)
