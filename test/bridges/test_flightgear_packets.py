# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""FlightGear's native FDM packet and our generic protocol, as bytes.

The native layout is rebuilt here, field by field, from FlightGear's net_fdm.hxx
(version 24): a packer of the test's own, independent of the decoder's head format.
One real packet, sent by JSBSim 1.3.3 (737 at 10000 ft, 7.6 s into a doublet run),
is kept as a test vector with JSBSim's own properties of that frame.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from motion_cueing.bridges.flightgear import (decode_generic, decode_native, GENERIC_FIELDS,
                                              native_fields)
from motion_cueing.bridges.sample import PacketError
from motion_cueing.model.kinematics import (body_rates_from_euler_rates,
                                            euler_rates_from_body_rates,
                                            rotation_base_platform)

ROOT = Path(__file__).resolve().parents[2]

# net_fdm.hxx v24 (FG_MAX_ENGINES 4, FG_MAX_WHEELS 3, FG_MAX_TANKS 4): (name, code, count).
NET_FDM_V24 = [
    ('version', 'I', 1), ('padding', 'I', 1), ('longitude', 'd', 1), ('latitude', 'd', 1),
    ('altitude', 'd', 1), ('agl', 'f', 1), ('phi', 'f', 1), ('theta', 'f', 1), ('psi', 'f', 1),
    ('alpha', 'f', 1), ('beta', 'f', 1), ('phidot', 'f', 1), ('thetadot', 'f', 1),
    ('psidot', 'f', 1), ('vcas', 'f', 1), ('climb_rate', 'f', 1), ('v_north', 'f', 1),
    ('v_east', 'f', 1), ('v_down', 'f', 1), ('v_body_u', 'f', 1), ('v_body_v', 'f', 1),
    ('v_body_w', 'f', 1), ('A_X_pilot', 'f', 1), ('A_Y_pilot', 'f', 1), ('A_Z_pilot', 'f', 1),
    ('stall_warning', 'f', 1), ('slip_deg', 'f', 1), ('num_engines', 'I', 1),
    ('eng_state', 'I', 4), ('rpm', 'f', 4), ('fuel_flow', 'f', 4), ('fuel_px', 'f', 4),
    ('egt', 'f', 4), ('cht', 'f', 4), ('mp_osi', 'f', 4), ('tit', 'f', 4), ('oil_temp', 'f', 4),
    ('oil_px', 'f', 4), ('num_tanks', 'I', 1), ('fuel_quantity', 'f', 4), ('num_wheels', 'I', 1),
    ('wow', 'I', 3), ('gear_pos', 'f', 3), ('gear_steer', 'f', 3), ('gear_compression', 'f', 3),
    ('cur_time', 'I', 1), ('warp', 'i', 1), ('visibility', 'f', 1), ('elevator', 'f', 1),
    ('elevator_trim_tab', 'f', 1), ('left_flap', 'f', 1), ('right_flap', 'f', 1),
    ('left_aileron', 'f', 1), ('right_aileron', 'f', 1), ('rudder', 'f', 1),
    ('nose_wheel', 'f', 1), ('speedbrake', 'f', 1), ('spoilers', 'f', 1)]

# The JSBSim packet (sha256 c3120f62...) and the properties of its frame.
REAL_737_HEX = (
    '0000001800000000c001088986e2d08b3fea412f77197ffe40a7bafa812b4553453dd78ebcf6ff3d'
    + '3d91fda73ef40f353d9255733d7dd59dbd780d11bd1e34e8be353d45437a7e1f3f57c76243d12830'
    + '437b30acbf57c76243f2e12641f1c023420b1216bdc00981c129ccb3c212201f0000000040633e91'
    + '000000020000000200000002'
    + '00' * 155
    + '03461c30e0461c30e0457987010000000000000003'
    + '00' * 48
    + '499602d20000000046c35000be6fcf33be6fcf33000000000000000000000000000000003ed899bb'
    + '3ed899bb0000000000000000')
JSBSIM_PQR = (-0.047953249, -0.033285006, -0.177626190)  # velocities/[pqr]-rad_sec
JSBSIM_A_PILOT_FT = (-0.09376812726259232, -10.612475395202637, -36.531368255615234)


def pack_v24(**values):
    """Return a net_fdm v24 packet with ``values`` (others 0), network byte order."""
    fmt, args = '!', []
    for name, code, count in NET_FDM_V24:
        fmt += f'{count}{code}'
        v = values.get(name, 24 if name == 'version' else 0)
        args += (list(v) if isinstance(v, (list, tuple)) else [v] * count)
    return struct.pack(fmt, *args)


def test_the_layout_is_408_bytes_with_the_pilot_acceleration_at_100():
    assert len(pack_v24()) == 408
    packet = pack_v24(A_X_pilot=1.5, A_Y_pilot=-2.5, A_Z_pilot=-32.0)
    assert struct.unpack_from('!3f', packet, 100) == (1.5, -2.5, -32.0)


def test_real_jsbsim_packet():
    data = bytes.fromhex(REAL_737_HEX)
    assert hashlib.sha256(data).hexdigest().startswith('c3120f62e03dfba3')
    s = decode_native(data)
    np.testing.assert_allclose(s.omega_body_radps, JSBSIM_PQR, atol=1e-8)  # float32 rounding
    np.testing.assert_allclose(s.f_body_mps2, np.array(JSBSIM_A_PILOT_FT) * 0.3048, rtol=1e-12)
    assert s.f_at_pilot and s.omega_dot_body_radps2 is None and s.sender_time_s is None
    np.testing.assert_allclose(s.attitude_rad, (-0.0301510039716959, 0.07128458470106125,
                                                0.4766785204410553), rtol=1e-12)
    fields = native_fields(data)
    assert fields['version'] == 24 and fields['padding'] == 0
    assert fields['vcas'] == pytest.approx(250.49, abs=0.01)


def test_every_field_decodes_from_the_test_layout():
    rng = np.random.default_rng(3)
    values = {name: float(np.float32(v)) for name, v in zip(
        ('phi', 'theta', 'psi', 'phidot', 'thetadot', 'psidot', 'A_X_pilot', 'A_Y_pilot',
         'A_Z_pilot'), rng.uniform(-1.0, 1.0, 9) + [0, 0, 3, 0, 0, 0, 0, 0, -32])}
    fields = native_fields(pack_v24(**values, longitude=-2.1, cur_time=123, spoilers=0.5))
    for name, v in values.items():
        assert fields[name] == v, name
    assert fields['longitude'] == -2.1
    s = decode_native(pack_v24(**values))
    expected = body_rates_from_euler_rates(
        (values['phidot'], values['thetadot'], values['psidot']), values['phi'], values['theta'])
    np.testing.assert_allclose(s.omega_body_radps, expected, rtol=1e-15)


def test_body_rates_from_euler_rates_is_eq_2_24_and_inverts_eq_2_27():
    rng = np.random.default_rng(7)
    w = rng.normal(0.0, 0.5, (200, 3))
    roll = rng.uniform(-math.pi, math.pi, 200)
    pitch = rng.uniform(-1.4, 1.4, 200)
    rates = euler_rates_from_body_rates(w, roll, pitch)
    np.testing.assert_allclose(body_rates_from_euler_rates(rates, roll, pitch), w, atol=1e-12)
    for k in range(5):  # the matrix of eq. 2-24, written out
        cf, sf, ct, st = (math.cos(roll[k]), math.sin(roll[k]), math.cos(pitch[k]),
                          math.sin(pitch[k]))
        t_e = np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])
        np.testing.assert_allclose(body_rates_from_euler_rates(rates[k], roll[k], pitch[k]),
                                   t_e @ rates[k], atol=1e-14)
    # The same rates from the rotation matrix: R^T dR/dt = [omega]x (body rates).
    roll0, pitch0, yaw0, d = 0.3, -0.4, 2.0, 1e-6
    r = rotation_base_platform(roll0, pitch0, yaw0)
    dr = (rotation_base_platform(roll0 + d * 0.1, pitch0 + d * 0.2, yaw0 + d * 0.3)
          - rotation_base_platform(roll0 - d * 0.1, pitch0 - d * 0.2, yaw0 - d * 0.3)) / (2 * d)
    skew = r.T @ dr
    np.testing.assert_allclose(body_rates_from_euler_rates((0.1, 0.2, 0.3), roll0, pitch0),
                               (skew[2, 1], skew[0, 2], skew[1, 0]), atol=1e-8)


@pytest.mark.parametrize('data, reason', [
    (b'', 'short'), (b'\x00\x00\x00\x18', 'short'),
    (pack_v24()[:300], 'truncated'), (pack_v24()[:8], 'truncated'),
    (pack_v24() + b'\x00', 'long'),
    (pack_v24(version=23), 'wrong_version'), (pack_v24(version=0x18000000), 'wrong_version'),
    (struct.pack('<I', 24) + bytes(404), 'wrong_version'),  # little-endian sender
])
def test_bad_native_packets(data, reason):
    with pytest.raises(PacketError) as info:
        decode_native(data)
    assert info.value.reason == reason


def test_version_25_has_the_same_head_and_552_bytes():
    v25 = pack_v24(version=25, A_Z_pilot=-32.0)[:304] + bytes(552 - 304)
    assert decode_native(v25).f_body_mps2[2] == pytest.approx(-32.0 * 0.3048)
    with pytest.raises(PacketError):
        decode_native(pack_v24(version=25))  # 408 bytes of a 552-byte version


# ------------------------------------------------------------------- generic

def _protocol_chunks():
    tree = ET.parse(ROOT / 'config' / 'flightgear' / 'motion_cueing.xml')
    out = tree.getroot().find('generic/output')
    assert out.findtext('var_separator') == ','
    assert out.findtext('line_separator') == 'newline'
    assert out.findtext('binary_mode') == 'false'
    return [(c.findtext('name'), c.findtext('node'), float(c.findtext('factor') or 1.0))
            for c in out.findall('chunk')]


def test_the_shipped_protocol_file_sends_the_fields_the_decoder_reads():
    chunks = _protocol_chunks()
    assert [name for name, _node, _f in chunks] == list(GENERIC_FIELDS)
    nodes = {name: (node, factor) for name, node, factor in chunks}
    assert nodes['p_radps'] == ('/orientation/p-body', 1.0)  # body rates, not Euler rates
    assert nodes['f_z_mps2'] == ('/accelerations/pilot/z-accel-fps_sec', 0.3048)
    assert nodes['roll_rad'][1] == pytest.approx(math.pi / 180.0)
    assert nodes['t_s'][0] == '/sim/time/elapsed-sec'


def _line(*values):
    return (','.join(f'{v:.7f}' for v in values) + '\n').encode('ascii')


def test_a_generic_line():
    # A line FlightGear 2020.3.16 sent with the c172p (JSBSim) in the air.
    s = decode_generic(b'6.9083,0.2735779,0.2652793,5.0709353,0.0118650,0.0013156,0.0555210,'
                       b'-0.612875,-0.227524,-9.366411,-0.007470,0.007313,0.016199\n')
    assert s.sender_time_s == 6.9083
    assert s.attitude_rad == (0.2735779, 0.2652793, 5.0709353)
    assert s.omega_body_radps == (0.0118650, 0.0013156, 0.0555210)
    assert s.f_body_mps2 == (-0.612875, -0.227524, -9.366411) and s.f_at_pilot
    assert s.omega_dot_body_radps2 == (-0.007470, 0.007313, 0.016199)
    # Another flight model sends 0 angular acceleration: the bridge derives it.
    assert decode_generic(_line(1.0, *[0.1] * 9, 0, 0, 0)).omega_dot_body_radps2 is None
    assert decode_generic(_line(1.0, *[0.1] * 12)[:-1] + b'\r\n').sender_time_s == 1.0


@pytest.mark.parametrize('data, reason', [
    (b'', 'short'),
    (_line(1.0, *[0.1] * 12)[:-1], 'truncated'),           # no newline
    (_line(1.0, *[0.1] * 11), 'truncated'),                # 12 fields
    (_line(1.0, *[0.1] * 13), 'long'),                     # 14 fields
    (_line(1.0, *[0.1] * 12) * 2, 'long'),                 # two lines
    (_line(1.0, *[0.1] * 12).replace(b'0.1', b'x.1', 1), 'malformed'),
    ('1.0,\u00b0'.encode() + b'\n', 'malformed'),
    # FlightGear's line before its flight model runs (2020.3.16): time 0
    (b'0.0000,0.0000000,0.0074002,4.8869219,0.0000000,0.0000000,0.0000000,0.000000,0.000000,'
     b'-9.753600,0.000000,0.000000,0.000000\n', 'not_running'),
])
def test_bad_generic_lines(data, reason):
    with pytest.raises(PacketError) as info:
        decode_generic(data)
    assert info.value.reason == reason
