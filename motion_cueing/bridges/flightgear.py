# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
r"""FlightGear's wire formats: the native FDM packet (net_fdm.hxx) and our generic protocol.

**Native** (``flightgear_native``): ``struct FGNetFDM`` of FlightGear's
``src/Network/net_fdm.hxx``, version 24 (408 bytes), as FlightGear
(``--native-fdm=socket,out,...``) and standalone JSBSim (an output of type
``FLIGHTGEAR``) send it: network byte order, no padding between members (the
doubles sit at offsets 8..31 behind an explicit padding word). Only the head is
read: version (checked) through ``slip_deg`` (bytes 0..119). Version 25 (552 bytes,
FlightGear's development branch; fuel-tank fields inserted after byte 303) has the
same head and is accepted too, though no version-25 sender was available to test.
The packet carries the Euler angles with **Euler-angle rates** (phidot, thetadot,
psidot: JSBSim's ``velocities/*dot-rad_sec``, FlightGear's
``/orientation/*-rate-degps``), not body rates: they become P, Q, R through eq. 2-24.
``A_[XYZ]_pilot`` is the specific force at the pilot's eye point, body axes, ft/s^2.
It carries no usable time (JSBSim sends a constant, FlightGear whole seconds).

**Generic** (``flightgear_generic``): one ASCII line per datagram as
``config/flightgear/motion_cueing.xml`` makes FlightGear send it (SI units through
the file's factors)::

    t_s,roll_rad,pitch_rad,heading_rad,p,q,r,f_x,f_y,f_z,p_dot,q_dot,r_dot\n

The body rates are FlightGear's own ``/orientation/[pqr]-body``, the specific force
``/accelerations/pilot/*`` (the eye point), the angular accelerations JSBSim's
``/fdm/jsbsim/accelerations/[pqr]dot-rad_sec2`` (0 for other flight models: then the
bridge derives them), the time ``/sim/time/elapsed-sec``.
"""

from __future__ import annotations

import struct

from motion_cueing.bridges.sample import (LONG, MALFORMED, NOT_RUNNING, PacketError, Sample,
                                          SHORT, TRUNCATED, WRONG_VERSION)
from motion_cueing.model.kinematics import body_rates_from_euler_rates

FT_M = 0.3048
#: Accepted net_fdm versions and their packet sizes, bytes.
NATIVE_SIZES = {24: 408, 25: 552}
_NATIVE_HEAD = struct.Struct('!II3d22f')  # version .. slip_deg, bytes 0..119
NATIVE_HEAD_FIELDS = (
    'version', 'padding', 'longitude', 'latitude', 'altitude', 'agl',
    'phi', 'theta', 'psi', 'alpha', 'beta', 'phidot', 'thetadot', 'psidot',
    'vcas', 'climb_rate', 'v_north', 'v_east', 'v_down', 'v_body_u', 'v_body_v', 'v_body_w',
    'A_X_pilot', 'A_Y_pilot', 'A_Z_pilot', 'stall_warning', 'slip_deg')

#: The fields of one generic-protocol line, in order (config/flightgear/motion_cueing.xml).
GENERIC_FIELDS = ('t_s', 'roll_rad', 'pitch_rad', 'heading_rad', 'p_radps', 'q_radps',
                  'r_radps', 'f_x_mps2', 'f_y_mps2', 'f_z_mps2', 'p_dot_radps2',
                  'q_dot_radps2', 'r_dot_radps2')


def native_fields(data: bytes) -> dict[str, float]:
    """Return the head of a net_fdm packet by field name (units of net_fdm.hxx).

    Raises :class:`PacketError` (short, wrong_version, truncated, long).
    """
    if len(data) < 8:
        raise PacketError(SHORT, f'{len(data)} bytes, no net_fdm version field')
    version = struct.unpack_from('!I', data, 0)[0]
    size = NATIVE_SIZES.get(version)
    if size is None:
        raise PacketError(WRONG_VERSION, f'net_fdm version {version}, expected 24 (or 25)')
    if len(data) < size:
        raise PacketError(TRUNCATED, f'{len(data)} of {size} bytes of net_fdm v{version}')
    if len(data) > size:
        raise PacketError(LONG, f'{len(data)} bytes, net_fdm v{version} has {size}')
    return dict(zip(NATIVE_HEAD_FIELDS, _NATIVE_HEAD.unpack_from(data, 0)))


def decode_native(data: bytes) -> Sample:
    """Return the sample of a net_fdm v24/v25 packet (specific force at the pilot)."""
    f = native_fields(data)
    phi, theta, psi = f['phi'], f['theta'], f['psi']
    omega = body_rates_from_euler_rates((f['phidot'], f['thetadot'], f['psidot']),
                                        phi, theta)  # eq. 2-24
    p, q, r = (float(v) for v in omega)
    return Sample(attitude_rad=(phi, theta, psi), omega_body_radps=(p, q, r),
                  f_body_mps2=(f['A_X_pilot'] * FT_M, f['A_Y_pilot'] * FT_M,
                               f['A_Z_pilot'] * FT_M),
                  f_at_pilot=True)


def decode_generic(data: bytes) -> Sample:
    """Return the sample of one generic-protocol line (specific force at the pilot).

    Raises :class:`PacketError`: short (empty), malformed (not ASCII numbers),
    truncated (no newline, fewer fields), long (more fields or lines), not_running
    (time 0: FlightGear sends one such line before its flight model starts).
    """
    if not data:
        raise PacketError(SHORT, 'empty datagram')
    try:
        text = data.decode('ascii')
    except UnicodeDecodeError:
        raise PacketError(MALFORMED, 'not an ASCII line') from None
    if not text.endswith('\n'):
        raise PacketError(TRUNCATED, 'line without its newline')
    body = text[:-1].rstrip('\r')
    if '\n' in body:
        raise PacketError(LONG, 'more than one line in a datagram')
    parts = body.split(',')
    n = len(GENERIC_FIELDS)
    if len(parts) < n:
        raise PacketError(TRUNCATED, f'{len(parts)} of {n} fields')
    if len(parts) > n:
        raise PacketError(LONG, f'{len(parts)} fields, the protocol has {n}')
    try:
        v = [float(x) for x in parts]
    except ValueError:
        raise PacketError(MALFORMED, 'a field is not a number') from None
    if v[0] == 0.0:
        raise PacketError(NOT_RUNNING, 'time 0: the flight model has not started')
    omega_dot = (v[10], v[11], v[12])
    return Sample(attitude_rad=(v[1], v[2], v[3]), omega_body_radps=(v[4], v[5], v[6]),
                  f_body_mps2=(v[7], v[8], v[9]), f_at_pilot=True,
                  # all three exactly 0: not a JSBSim aircraft (the property is absent)
                  omega_dot_body_radps2=None if omega_dot == (0.0, 0.0, 0.0) else omega_dot,
                  sender_time_s=v[0])
