# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""BridgeSession: derived angular acceleration, lever arm, senders, restarts, bad input.

The reference flight is analytic: smooth Euler angles, their exact rates, the body
rates of eq. 2-24, the angular acceleration by a fine central difference of those,
and the eye point's specific force built the way JSBSim builds ``a-pilot``: the cg
specific force and angular acceleration of one 120 Hz frame earlier plus the lever
terms written with ``np.cross`` (eq. 2-9).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_flightgear_packets import pack_v24
from test_xplane_packets import data_packet, rows

from motion_cueing.bridges import (BridgeError, BridgeSession, decoder_for, REASONS,
                                   SessionLimits)
from motion_cueing.bridges.xplane import XPlaneSettings
from motion_cueing.model.kinematics import body_rates_from_euler_rates

FT = 0.3048
R_737 = np.array([13.4827, -0.7620, -2.6687])  # the 737's eye point from its cg, FRD, m
T0_NS = 1_800_000_000_000_000_000
H = 1.0 / 120.0  # JSBSim's frame
SENDER = ('127.0.0.1', 40000)


def euler(t):
    """Return Euler angles (3,) and their rates (3,) of a smooth manoeuvre at ``t`` s."""
    a = np.array([0.4, 0.15, 0.3])
    w = np.array([1.3, 2.1, 0.7])
    angles = a * np.sin(w * t) + np.array([0.0, 0.05, 1.0])
    return angles, a * w * np.cos(w * t)


def omega(t):
    angles, rates = euler(t)
    return body_rates_from_euler_rates(rates, angles[0], angles[1])


def omega_dot(t, h=1e-5):
    return (omega(t + h) - omega(t - h)) / (2.0 * h)


def f_cg(t):
    return np.array([1.0 * math.sin(0.9 * t), 2.0 * math.cos(1.7 * t), -9.8 + math.sin(t)])


def f_pilot(t, r):
    """Return JSBSim's a-pilot: f_cg, omega_dot of the previous frame, omega of this one."""
    w = omega(t)
    return f_cg(t - H) + np.cross(omega_dot(t - H), r) + np.cross(w, np.cross(w, r))


def native_packet(t, r=R_737):
    angles, rates = euler(t)
    a_ft = f_pilot(t, r) / FT
    return pack_v24(phi=angles[0], theta=angles[1], psi=angles[2], phidot=rates[0],
                    thetadot=rates[1], psidot=rates[2], A_X_pilot=a_ft[0], A_Y_pilot=a_ft[1],
                    A_Z_pilot=a_ft[2])


def session(protocol='flightgear_native', r=R_737, **limits):
    return BridgeSession(decoder_for(protocol, XPlaneSettings()), r, SessionLimits(**limits))


def run(s, times_s, receipts_ns, packet=native_packet):
    outs = []
    for t, t_ns in zip(times_s, receipts_ns):
        out = s.process(packet(t), SENDER, int(t_ns))
        outs.append((t, out))
    return outs


def accounted(s):
    c = s.counters
    assert c['packets'] == c['published'] + c['rejected'] + c['seed_packets'] + \
        c['partial_packets']
    assert c['rejected'] == sum(c[f'rejected_{r}'] for r in REASONS)


def test_native_60hz_with_jitter_and_a_burst_gives_rates_acceleration_and_cg_force():
    rng = np.random.default_rng(11)
    n = 600
    times = 2.0 + np.arange(n) / 60.0
    receipts = T0_NS + (times - 2.0) * 1e9 + rng.uniform(-4e6, 4e6, n)
    receipts[300:306] = receipts[306] - np.arange(6, 0, -1) * 1e5  # a stall, then a burst
    s = session()
    outs = run(s, times, np.round(receipts))
    accounted(s)
    assert s.counters['seed_packets'] == 1 and s.counters['published'] == n - 1
    assert s.packet_period_s() == pytest.approx(1 / 60, rel=0.1)
    published = [(t, o) for t, o in outs if o is not None]
    w = np.array([o.omega_body_radps for _, o in published])
    w_true = np.array([omega(t) for t, _ in published])
    np.testing.assert_allclose(w, w_true, atol=2e-7)  # float32 Euler rates, eq. 2-24
    # The backward difference is the derivative at the midpoint of the two packets.
    # dt is the packet period (the mean receipt interval over 2 s): rough over the
    # first jittered intervals, then exact to 0.5 % whatever the jitter or the burst.
    wd = np.array([o.omega_dot_body_radps2 for _, o in published])
    wd_mid = np.array([omega_dot(t - 1 / 120) for t, _ in published])
    spread = np.ptp(wd_mid, axis=0)
    assert np.all(np.max(np.abs(wd - wd_mid)[:10], axis=0) < 0.2 * spread)
    assert np.all(np.max(np.abs(wd - wd_mid)[120:], axis=0) < 0.005 * spread)
    assert all(o.omega_dot_derived for _, o in published)
    # JSBSim's a-pilot holds the previous frame's cg force: the bridge recovers that.
    f = np.array([o.f_cg_body_mps2 for _, o in published])
    f_true = np.array([f_cg(t - H) for t, _ in published])
    # The error is that of omega_dot times the lever arm; the lever terms reach ~1 m/s^2.
    assert np.max(np.abs(f - f_true)[120:]) < 0.005 * np.max(spread) * np.linalg.norm(R_737)
    lever = np.array([f_pilot(t, R_737) - f_cg(t - H) for t, _ in published])
    assert np.max(np.abs(lever)) > 0.5
    np.testing.assert_allclose([o.f_pilot_body_mps2 for _, o in published],
                               [f_pilot(t, R_737) for t, _ in published], atol=2e-5)
    stamps = np.array([o.t_ns for _, o in published])
    assert np.all(np.diff(stamps) > 0)


def test_xplane_cg_force_gets_the_lever_arm_for_the_pilot():
    def packet(t):
        angles, _ = euler(t)
        w = omega(t)
        f = f_cg(t)
        # default signs: f = g0 (-g_axil, g_side, -g_nrml)
        g = (-f[2] / 9.80665, -f[0] / 9.80665, f[1] / 9.80665)
        return data_packet(rows(12, p=w[0], q=w[1], r=w[2], roll=math.degrees(angles[0]),
                                pitch=math.degrees(angles[1]), heading=math.degrees(angles[2]),
                                g=g))
    times = 1.0 + np.arange(120) / 30.0
    s = session('xplane', r=np.array([2.0, 0.5, -1.0]))
    outs = [(t, o) for t, o in run(s, times, T0_NS + np.round((times - 1) * 1e9), packet) if o]
    assert len(outs) == 119
    for t, o in outs:
        np.testing.assert_allclose(o.f_cg_body_mps2, f_cg(t), atol=1e-5)
        r = np.array([2.0, 0.5, -1.0])
        wd, w = np.array(o.omega_dot_body_radps2), np.array(o.omega_body_radps)
        np.testing.assert_allclose(o.f_pilot_body_mps2, f_cg(t) + np.cross(wd, r)
                                   + np.cross(w, np.cross(w, r)), atol=1e-5)
        np.testing.assert_allclose(wd, omega_dot(t - 1 / 60), atol=2e-3)  # 30 Hz midpoint


def generic_line(t, wdot=True):
    angles, _ = euler(t)
    w = omega(t)
    values = [t, *angles, *w, *f_pilot(t, R_737), *(omega_dot(t) if wdot else (0, 0, 0))]
    return (','.join(f'{v:.7f}' for v in values) + '\n').encode()


def test_generic_with_the_senders_angular_acceleration_publishes_from_the_first_line():
    s = session('flightgear_generic')
    out = s.process(generic_line(3.0), SENDER, T0_NS)
    assert out is not None and not out.omega_dot_derived
    np.testing.assert_allclose(out.omega_dot_body_radps2, omega_dot(3.0), atol=1e-6)
    # Without it (another flight model), the first line seeds the difference.
    s = session('flightgear_generic')
    assert s.process(generic_line(3.0, wdot=False), SENDER, T0_NS) is None
    out = s.process(generic_line(3.05, wdot=False), SENDER, T0_NS + 10**7)  # 10 ms later
    # dt from the sender's clock (50 ms), not from the receipt times
    np.testing.assert_allclose(out.omega_dot_body_radps2, (omega(3.05) - omega(3.0)) / 0.05,
                               atol=1e-4)
    assert s.counters['seed_packets'] == 1


def test_senders_restarts_and_gaps():
    s = session('flightgear_generic', stale_timeout_s=0.5)
    other = ('127.0.0.1', 40001)
    t_ns = T0_NS
    for k in range(10):
        assert s.process(generic_line(1.0 + k / 60), SENDER, t_ns + k * 16_666_667) is not None
    # A second sender while the first is live: dropped.
    assert s.process(generic_line(5.0), other, t_ns + 10 * 16_666_667) is None
    assert s.counters['rejected_other_sender'] == 1 and s.sender == SENDER
    # The first goes silent for longer than the stale timeout: the second is taken.
    assert s.stale(t_ns + 10**9)
    assert s.process(generic_line(5.0), other, t_ns + 10**9) is not None
    assert s.counters['sender_changes'] == 1 and s.sender == other
    # The sender restarts: its clock goes back.
    assert s.process(generic_line(5.02), other, t_ns + 10**9 + 16_666_667) is not None
    restart = s.process(generic_line(0.5), other, t_ns + 10**9 + 2 * 16_666_667)
    assert s.counters['sender_restarts'] == 1 and restart is not None  # given omega_dot
    # The same time again (paused): repeated.
    assert s.process(generic_line(0.5), other, t_ns + 10**9 + 3 * 16_666_667) is None
    assert s.counters['rejected_repeated'] == 1
    accounted(s)


def test_a_native_restart_is_seen_in_the_attitude_and_never_differenced():
    s = session()
    times = 1.0 + np.arange(30) / 60.0
    run(s, times, T0_NS + np.round((times - 1) * 1e9))
    restarts = s.counters['sender_restarts']
    # The simulator is reset elsewhere: attitude and rates jump between two packets.
    out = s.process(native_packet(40.0), SENDER, T0_NS + 30 * 16_666_667)
    assert out is None and s.counters['sender_restarts'] == restarts + 1
    assert s.counters['seed_packets'] == 2
    out = s.process(native_packet(40.0 + 1 / 60), SENDER, T0_NS + 31 * 16_666_667)
    np.testing.assert_allclose(out.omega_dot_body_radps2, omega_dot(40.0 + 1 / 120), atol=1e-3)
    # A gap longer than the stale timeout starts a new session too.
    assert s.process(native_packet(41.0), SENDER, T0_NS + 10**10) is None
    assert s.counters['session_starts'] == 3
    accounted(s)


def test_rates_that_jump_without_the_attitude_are_dropped_and_seed():
    s = session()
    t0 = 1.0
    s.process(native_packet(t0), SENDER, T0_NS)
    angles, rates = euler(t0 + 1 / 60)
    jump = pack_v24(phi=angles[0], theta=angles[1], psi=angles[2], phidot=rates[0] + 3.0,
                    thetadot=rates[1], psidot=rates[2], A_Z_pilot=-32.0)
    assert s.process(jump, SENDER, T0_NS + 16_666_667) is None  # 180 rad/s^2
    assert s.counters['rejected_implausible'] == 1
    accounted(s)


@pytest.mark.parametrize('field, value, reason', [
    ('A_Z_pilot', float('nan'), 'non_finite'), ('phidot', float('inf'), 'non_finite'),
    ('A_X_pilot', 400.0, 'implausible'),       # 122 m/s^2
    ('phidot', 20.0, 'implausible'),           # 20 rad/s
    ('theta', 2.0, 'implausible'),             # pitch beyond 90 deg
])
def test_non_finite_and_implausible_values_are_dropped(field, value, reason):
    s = session()
    out = s.process(pack_v24(**{field: value}), SENDER, T0_NS)
    assert out is None and s.counters[f'rejected_{reason}'] == 1
    assert s.counters['seed_packets'] == 0
    accounted(s)


def test_bad_datagrams_are_counted_by_reason_and_the_stream_goes_on():
    s = session()
    good = [native_packet(1.0 + k / 60) for k in range(4)]
    bad = [b'', good[0][:200], good[0] + b'x', pack_v24(version=7)]
    stream = [good[0], bad[0], good[1], bad[1], bad[2], good[2], bad[3], good[3]]
    outs = [s.process(d, SENDER, T0_NS + k * 8_333_333) for k, d in enumerate(stream)]
    assert s.process(good[3], SENDER, T0_NS + 10**8, truncated=True) is None
    c = s.counters
    assert (c['rejected_short'], c['rejected_truncated'], c['rejected_long'],
            c['rejected_wrong_version']) == (1, 1, 2, 1)
    assert sum(o is not None for o in outs) == 3 and c['published'] == 3
    assert s.last_reject_reason.startswith('long')
    status = s.status(T0_NS + 2 * 10**8)
    assert status['packets'] == 9 and status['sender'] == '127.0.0.1:40000'
    assert status['last_packet_age_s'] == pytest.approx(0.1)
    accounted(s)


def test_equal_receipt_times_still_give_increasing_stamps():
    s = session('flightgear_generic')
    stamps = [s.process(generic_line(1.0 + k / 60), SENDER, T0_NS).t_ns for k in range(5)]
    assert stamps == [T0_NS + k for k in range(5)]


def test_settings_are_checked():
    with pytest.raises(BridgeError):
        session(r=[0.0, 1.0])
    with pytest.raises(BridgeError):
        session(r=[float('nan'), 0.0, 0.0])
    with pytest.raises(BridgeError):
        SessionLimits(stale_timeout_s=0.0)
    with pytest.raises(BridgeError):
        decoder_for('msfs')
