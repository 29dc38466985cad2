# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
r"""X-Plane DATA and RREF, built here from the documented layouts (no X-Plane available).

DATA: b'DATA', one byte, 36-byte rows (int32 index, 8 float32), little endian.
RREF request: b'RREF\0', int32 frequency, int32 index, 400-byte NUL-padded path;
reply: b'RREF', one byte, (int32 index, float32 value) pairs, little endian.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from motion_cueing.bridges.sample import BridgeError, PacketError
from motion_cueing.bridges.xplane import (decode_data, f_body_from_local_accel, G0_MPS2,
                                          RREF_DATAREFS, rref_pairs, RrefSubscription,
                                          XPlaneSettings)

D = math.pi / 180.0


def data_packet(rows, header=b'DATA'):
    """Return a DATA packet of {index: up to 8 values} (the rest -999, as unused slots)."""
    out = header + b'*'  # the fifth byte: no parser relies on it
    for index, values in rows.items():
        values = list(values) + [-999.0] * (8 - len(values))
        out += struct.pack('<i8f', index, *values)
    return out


def rows(version, p=0.1, q=-0.2, r=0.05, pitch=5.0, roll=-10.0, heading=271.0,
         g=(1.2, 0.1, -0.05)):
    rates = (q, p, r) if version == 11 else (p / D, q / D, r / D)
    return {3: [120.0], 4: [0.3, 0.0, 0.0, 0.0, *g], 16: rates, 17: (pitch, roll, heading, 268.0),
            20: (47.0, -122.0, 3000.0)}


@pytest.mark.parametrize('version', [11, 12])
def test_data_rows_16_17_4(version):
    s = decode_data(data_packet(rows(version)), XPlaneSettings(version=version))
    np.testing.assert_allclose(s.omega_body_radps, (0.1, -0.2, 0.05), rtol=1e-6)
    np.testing.assert_allclose(s.attitude_rad, (-10.0 * D, 5.0 * D, 271.0 * D), rtol=1e-6)
    # f = g0 (-g_axil, +g_side, -g_nrml) with the default signs
    np.testing.assert_allclose(s.f_body_mps2, (-0.1 * G0_MPS2, -0.05 * G0_MPS2,
                                               -1.2 * G0_MPS2), rtol=1e-6)
    assert not s.f_at_pilot and s.omega_dot_body_radps2 is None


def test_data_sign_parameters_and_version_mismatch():
    s = decode_data(data_packet(rows(12)), XPlaneSettings(axial_sign=1.0, side_sign=-1.0))
    np.testing.assert_allclose(s.f_body_mps2[:2], (0.1 * G0_MPS2, 0.05 * G0_MPS2), rtol=1e-6)
    # An X-Plane 12 packet read as 11: rates in deg/s taken for rad/s (the plausibility
    # limit of the session then drops them in any real manoeuvre).
    wrong = decode_data(data_packet(rows(12)), XPlaneSettings(version=11))
    assert wrong.omega_body_radps[1] == pytest.approx(0.1 / D, rel=1e-6)
    with pytest.raises(BridgeError):
        XPlaneSettings(version=10)
    with pytest.raises(BridgeError):
        XPlaneSettings(axial_sign=0.5)
    with pytest.raises(BridgeError):
        XPlaneSettings(specific_force='nose')


@pytest.mark.parametrize('data, reason', [
    (b'DAT', 'short'),
    (data_packet(rows(11), header=b'DATB'), 'wrong_format'),
    (data_packet(rows(11))[:-7], 'truncated'),
    (data_packet({16: (0.0,), 17: (0.0,)}), 'incomplete'),
    (data_packet({}), 'incomplete'),
])
def test_bad_data_packets(data, reason):
    with pytest.raises(PacketError) as info:
        decode_data(data, XPlaneSettings())
    assert info.value.reason == reason


def test_specific_force_from_the_local_acceleration():
    g = G0_MPS2
    # At rest, level: f = (0, 0, -g) whatever the heading.
    for heading in (0.0, 1.0, 4.0):
        np.testing.assert_allclose(f_body_from_local_accel((0.0, 0.0, 0.0), (0.0, 0.0, heading)),
                                   (0.0, 0.0, -g), atol=1e-12)
    # Pitched and rolled at rest: f = -g_body = g (sin t, -sin f cos t, -cos f cos t).
    roll, pitch = 0.3, 0.2
    np.testing.assert_allclose(
        f_body_from_local_accel((0.0, 0.0, 0.0), (roll, pitch, 2.0)),
        (g * math.sin(pitch), -g * math.sin(roll) * math.cos(pitch),
         -g * math.cos(roll) * math.cos(pitch)), atol=1e-12)
    # Accelerating east (OpenGL +x) while heading east: f_x = +a; north (OpenGL -z): f_x = +a
    np.testing.assert_allclose(f_body_from_local_accel((2.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2)),
                               (2.0, 0.0, -g), atol=1e-12)
    np.testing.assert_allclose(f_body_from_local_accel((0.0, 0.0, -2.0), (0.0, 0.0, 0.0)),
                               (2.0, 0.0, -g), atol=1e-12)
    # Climbing acceleration (OpenGL +y, up) pushes into the seat: f_z more negative.
    assert f_body_from_local_accel((0.0, 3.0, 0.0), (0.0, 0.0, 0.0))[2] == pytest.approx(-g - 3.0)


def test_rref_requests_are_413_bytes():
    sub = RrefSubscription(XPlaneSettings(specific_force='local_accel'))
    requests = sub.requests(60)
    assert len(requests) == len(RREF_DATAREFS)
    for i, (req, (_key, path, _f)) in enumerate(zip(requests, RREF_DATAREFS)):
        assert len(req) == 413 and req[:5] == b'RREF\x00'
        freq, index = struct.unpack_from('<ii', req, 5)
        assert (freq, index) == (60, i + 1)
        assert req[13:].rstrip(b'\x00').decode() == path and req[13 + len(path)] == 0
    assert all(struct.unpack_from('<i', r, 5)[0] == 0 for r in sub.requests(0))


def rref_reply(values, keys=None):
    """Return an RREF reply with {key: value in X-Plane units} for ``keys``."""
    index = {key: i + 1 for i, (key, _p, _f) in enumerate(RREF_DATAREFS)}
    out = b'RREF,'
    for key in keys or values:
        out += struct.pack('<if', index[key], values[key])
    return out


XP_VALUES = {'p': 0.1, 'q': -0.2, 'r': 0.05, 'p_dot': 5.0, 'q_dot': -3.0, 'r_dot': 1.0,
             'roll': -10.0, 'pitch': 5.0, 'heading': 90.0, 'local_ax': 1.0, 'local_ay': 0.0,
             'local_az': 0.0, 'g_nrml': 1.0, 'g_axil': 0.1, 'g_side': 0.0, 't_s': 1234.5,
             'version': 120100.0}


def test_rref_replies_assemble_into_samples():
    sub = RrefSubscription(XPlaneSettings(specific_force='local_accel'))
    s = sub.decode(rref_reply(XP_VALUES))
    assert s is not None and sub.version_seen == 120100
    np.testing.assert_allclose(s.omega_body_radps, (0.1, -0.2, 0.05), rtol=1e-6)
    np.testing.assert_allclose(s.omega_dot_body_radps2, (5.0 * D, -3.0 * D, 1.0 * D), rtol=1e-6)
    np.testing.assert_allclose(s.attitude_rad, (-10.0 * D, 5.0 * D, 90.0 * D), rtol=1e-6)
    np.testing.assert_allclose(s.f_body_mps2, f_body_from_local_accel(
        (1.0, 0.0, 0.0), (-10.0 * D, 5.0 * D, 90.0 * D)), rtol=1e-6)
    assert s.sender_time_s == 1234.5 and not s.f_at_pilot
    # One frame split over two datagrams: the sample comes with the second.
    keys = list(XP_VALUES)
    assert sub.decode(rref_reply(XP_VALUES, keys[:7])) is None
    assert sub.decode(rref_reply(XP_VALUES, keys[7:])) is not None
    # Indices we did not subscribe are ignored.
    assert sub.decode(b'RREF,' + struct.pack('<if', 999, 1.0)) is None and sub.unknown_pairs == 1
    g_loads = RrefSubscription(XPlaneSettings(specific_force='g_loads'))
    f = g_loads.decode(rref_reply(XP_VALUES)).f_body_mps2
    np.testing.assert_allclose(f, (-0.1 * G0_MPS2, 0.0, -G0_MPS2), rtol=1e-6)


@pytest.mark.parametrize('data, reason', [
    (b'RREF', 'short'), (data_packet(rows(11)), 'wrong_format'),
    (rref_reply(XP_VALUES)[:-3], 'truncated')])
def test_bad_rref_replies(data, reason):
    with pytest.raises(PacketError) as info:
        rref_pairs(data)
    assert info.value.reason == reason
