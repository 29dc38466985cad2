# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
r"""X-Plane's UDP output: DATA rows and RREF dataref subscriptions (protocol ``xplane``).

Nothing here was run against X-Plane (none was available): the layouts are those of
three independent X-Plane clients that agree (NASA XPlaneConnect, ArduPilot's
``SIM_XPlane.cpp``, Mission Planner's ``HIL/XPlane.cs``) and of X-Plane's UDP
document as quoted by its users. docs/bridges.md lists every convention with its
source and our confidence in it.

**DATA** (X-Plane's Data Output screen, "send network data output"): ``b'DATA'``,
one byte, then records of 36 bytes, little endian: ``int32`` row index and 8
``float32``. Rows read: 17 (pitch, roll, true heading, deg), 16 (angular
velocities: X-Plane 11 in the order **Q, P, R** in rad/s; X-Plane 12 P, Q, R in
deg/s, after ArduPilot: :attr:`XPlaneSettings.version` chooses), 4 (g-loads:
slots 4, 5, 6 = normal, axial, side). The cg specific force from the g-loads is
``g0 (axial_sign g_axil, side_sign g_side, -g_nrml)``: the normal sign is certain
(g_nrml is +1 in level flight), the axial and side signs are not (the sources
disagree), hence parameters.

**RREF** (requests to X-Plane, port 49000): ``b'RREF\0'``, ``int32`` frequency,
``int32`` index, the dataref path NUL-padded to 400 bytes (413 bytes). Replies:
``b'RREF'``, one byte, then (``int32`` index, ``float32`` value) pairs, little
endian, one datagram possibly holding several. The datarefs are those of
:data:`RREF_DATAREFS`; with ``specific_force='local_accel'`` (the default of the
RREF mode) the cg specific force is computed from X-Plane's acceleration in its
local OpenGL frame (x east, y up, z south) and the attitude, which needs no sign
convention of the g-loads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import struct

import numpy as np

from motion_cueing.bridges.sample import (BridgeError, INCOMPLETE, PacketError, Sample, SHORT,
                                          TRUNCATED, Vector, WRONG_FORMAT)
from motion_cueing.model.kinematics import rotation_base_platform

G0_MPS2 = 9.80665  # X-Plane's g-loads are multiples of standard gravity
DEG = math.pi / 180.0
DATA_HEADER = b'DATA'
RREF_HEADER = b'RREF'
_RECORD = struct.Struct('<i8f')
_PAIR = struct.Struct('<if')
_REQUEST = struct.Struct('<4sxii400s')
ROW_G_LOADS, ROW_RATES, ROW_ATTITUDE = 4, 16, 17
VERSIONS = (11, 12)
SPECIFIC_FORCE_SOURCES = ('g_loads', 'local_accel')

#: Datarefs the RREF mode subscribes to: (key, path, factor to SI). Index = position + 1.
RREF_DATAREFS = (
    ('p', 'sim/flightmodel/position/Prad', 1.0),  # rad/s
    ('q', 'sim/flightmodel/position/Qrad', 1.0),
    ('r', 'sim/flightmodel/position/Rrad', 1.0),
    ('p_dot', 'sim/flightmodel/position/P_dot', DEG),  # deg/s^2
    ('q_dot', 'sim/flightmodel/position/Q_dot', DEG),
    ('r_dot', 'sim/flightmodel/position/R_dot', DEG),
    ('roll', 'sim/flightmodel/position/phi', DEG),  # deg
    ('pitch', 'sim/flightmodel/position/theta', DEG),
    ('heading', 'sim/flightmodel/position/psi', DEG),  # true, from the OpenGL -z (north)
    ('local_ax', 'sim/flightmodel/position/local_ax', 1.0),  # m/s^2, OpenGL x east
    ('local_ay', 'sim/flightmodel/position/local_ay', 1.0),  # y up
    ('local_az', 'sim/flightmodel/position/local_az', 1.0),  # z south
    ('g_nrml', 'sim/flightmodel/forces/g_nrml', 1.0),  # multiples of g
    ('g_axil', 'sim/flightmodel/forces/g_axil', 1.0),
    ('g_side', 'sim/flightmodel/forces/g_side', 1.0),
    ('t_s', 'sim/time/total_running_time_sec', 1.0),
    ('version', 'sim/version/xplane_internal_version', 1.0),  # e.g. 120100 for 12.1.0
)
_BASE_KEYS = ('p', 'q', 'r', 'p_dot', 'q_dot', 'r_dot', 'roll', 'pitch', 'heading', 't_s')
_FORCE_KEYS = {'local_accel': ('local_ax', 'local_ay', 'local_az'),
               'g_loads': ('g_nrml', 'g_axil', 'g_side')}


@dataclass(frozen=True)
class XPlaneSettings:
    """How X-Plane's numbers are read (docs/bridges.md gives the sources).

    ``version``: 11 or 12, the layout of DATA row 16 (rates). ``axial_sign``,
    ``side_sign``: f_x = axial_sign g0 g_axil, f_y = side_sign g0 g_side (+1 or -1).
    ``specific_force``: ``g_loads`` (DATA; RREF too) or ``local_accel`` (RREF only).
    """

    version: int = 12
    axial_sign: float = -1.0
    side_sign: float = 1.0
    specific_force: str = 'g_loads'

    def __post_init__(self) -> None:
        """Check the settings; raise :class:`BridgeError`."""
        if self.version not in VERSIONS:
            raise BridgeError(f'xplane_version must be one of {VERSIONS}, got {self.version}')
        for name in ('axial_sign', 'side_sign'):
            if getattr(self, name) not in (-1.0, 1.0):
                raise BridgeError(f'xplane_{name} must be 1.0 or -1.0, got {getattr(self, name)}')
        if self.specific_force not in SPECIFIC_FORCE_SOURCES:
            raise BridgeError(f'xplane_specific_force must be one of {SPECIFIC_FORCE_SOURCES}, '
                              f'got {self.specific_force!r}')


def f_body_from_g_loads(g_nrml: float, g_axil: float, g_side: float,
                        settings: XPlaneSettings) -> Vector:
    """Return the cg specific force (f_x, f_y, f_z), body FRD, m/s^2, from X-Plane's g-loads."""
    return (settings.axial_sign * g_axil * G0_MPS2, settings.side_sign * g_side * G0_MPS2,
            -g_nrml * G0_MPS2)


def f_body_from_local_accel(a_ogl_mps2: Vector, attitude_rad: Vector) -> Vector:
    """Return the cg specific force, body FRD, m/s^2, from X-Plane's local acceleration.

    ``a_ogl_mps2``: (local_ax, local_ay, local_az) in X-Plane's local OpenGL frame
    (x east, y up, z south); ``attitude_rad``: (roll, pitch, true heading). The
    acceleration in north-east-down is (-a_z, a_x, -a_y); f = a - g (eq. 2-1) is
    rotated into the body with the transpose of the ZYX rotation (eq. 2-17).
    """
    ax, ay, az = a_ogl_mps2
    f_ned = np.array([-az, ax, -ay - G0_MPS2])
    r_ned_body = rotation_base_platform(*attitude_rad)
    fx, fy, fz = (float(v) for v in r_ned_body.T @ f_ned)
    return fx, fy, fz


def data_rows(data: bytes) -> dict[int, tuple[float, ...]]:
    """Return {row index: 8 values} of a DATA packet; raise :class:`PacketError`."""
    if len(data) < 5:
        raise PacketError(SHORT, f'{len(data)} bytes, no X-Plane header')
    if data[:4] != DATA_HEADER:
        raise PacketError(WRONG_FORMAT, f'header {data[:4]!r}, expected {DATA_HEADER!r}')
    body = len(data) - 5
    if body % _RECORD.size:
        raise PacketError(TRUNCATED, f'{body} bytes after the header: not whole 36-byte rows')
    return {rec[0]: rec[1:] for rec in _RECORD.iter_unpack(data[5:])}


def decode_data(data: bytes, settings: XPlaneSettings) -> Sample:
    """Return the sample (cg specific force) of a DATA packet with rows 4, 16 and 17."""
    rows = data_rows(data)
    missing = [r for r in (ROW_G_LOADS, ROW_RATES, ROW_ATTITUDE) if r not in rows]
    if missing:
        raise PacketError(INCOMPLETE, 'DATA rows missing: ' + ', '.join(map(str, missing))
                          + ' (X-Plane Data Output: rows 4, 16, 17)')
    rates = rows[ROW_RATES]
    if settings.version == 11:
        q, p, r = rates[0], rates[1], rates[2]  # Q, P, R, rad/s
    else:
        p, q, r = rates[0] * DEG, rates[1] * DEG, rates[2] * DEG  # P, Q, R, deg/s
    pitch, roll, heading = rows[ROW_ATTITUDE][:3]
    g = rows[ROW_G_LOADS]
    return Sample(attitude_rad=(roll * DEG, pitch * DEG, heading * DEG),
                  omega_body_radps=(p, q, r),
                  f_body_mps2=f_body_from_g_loads(g[4], g[5], g[6], settings),
                  f_at_pilot=False)


def rref_request(frequency_hz: int, index: int, dataref: str) -> bytes:
    """Return one RREF subscription request (413 bytes; frequency 0 unsubscribes)."""
    path = dataref.encode('ascii')
    if len(path) >= 400:
        raise BridgeError(f'dataref path too long: {dataref}')
    return _REQUEST.pack(RREF_HEADER, int(frequency_hz), int(index), path)


def rref_pairs(data: bytes) -> list[tuple[int, float]]:
    """Return the (index, value) pairs of an RREF reply; raise :class:`PacketError`."""
    if len(data) < 5:
        raise PacketError(SHORT, f'{len(data)} bytes, no X-Plane header')
    if data[:4] != RREF_HEADER:
        raise PacketError(WRONG_FORMAT, f'header {data[:4]!r}, expected {RREF_HEADER!r}'
                          + (' (DATA is not read while RREF is subscribed)'
                             if data[:4] == DATA_HEADER else ''))
    body = len(data) - 5
    if body % _PAIR.size:
        raise PacketError(TRUNCATED, f'{body} bytes after the header: not whole 8-byte pairs')
    return [(int(i), float(v)) for i, v in _PAIR.iter_unpack(data[5:])]


@dataclass
class RrefSubscription:
    """The RREF mode: the requests to send, and replies assembled into samples.

    A sample is complete once every dataref it needs has arrived since the last
    sample (X-Plane may split one frame's values over several datagrams).
    """

    settings: XPlaneSettings
    values: dict[str, float] = field(default_factory=dict)
    fresh: set[str] = field(default_factory=set)
    unknown_pairs: int = 0

    @property
    def required(self) -> tuple[str, ...]:
        """Return the keys of :data:`RREF_DATAREFS` one sample needs."""
        return _BASE_KEYS + _FORCE_KEYS[self.settings.specific_force]

    @property
    def version_seen(self) -> int | None:
        """Return X-Plane's internal version number as received, or None."""
        v = self.values.get('version')
        return int(v) if v is not None and math.isfinite(v) else None

    def requests(self, frequency_hz: int) -> list[bytes]:
        """Return the subscription requests of every dataref (0 Hz: unsubscribe)."""
        return [rref_request(frequency_hz, i + 1, path)
                for i, (_key, path, _f) in enumerate(RREF_DATAREFS)]

    def decode(self, data: bytes) -> Sample | None:
        """Take one reply; return the sample it completes, or None."""
        for index, value in rref_pairs(data):
            if not 1 <= index <= len(RREF_DATAREFS):
                self.unknown_pairs += 1
                continue
            key, _path, factor = RREF_DATAREFS[index - 1]
            self.values[key] = value * factor
            self.fresh.add(key)
        if not self.fresh.issuperset(self.required):
            return None
        self.fresh.clear()
        v = self.values
        attitude = (v['roll'], v['pitch'], v['heading'])
        if self.settings.specific_force == 'local_accel':
            f = f_body_from_local_accel((v['local_ax'], v['local_ay'], v['local_az']), attitude)
        else:
            f = f_body_from_g_loads(v['g_nrml'], v['g_axil'], v['g_side'], self.settings)
        return Sample(attitude_rad=attitude, omega_body_radps=(v['p'], v['q'], v['r']),
                      f_body_mps2=f, f_at_pilot=False,
                      omega_dot_body_radps2=(v['p_dot'], v['q_dot'], v['r_dot']),
                      sender_time_s=v['t_s'])
