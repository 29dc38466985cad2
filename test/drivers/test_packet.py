# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Packet templates: the documented formats byte for byte, the mapping, the refusals.

Expected bytes are written out by hand or built with ``struct`` and exact fractions,
independently of the encoder; docs/driver.md shows the same examples.
"""

from __future__ import annotations

from fractions import Fraction
from functools import reduce
import struct

import numpy as np
import pytest

from motion_cueing.drivers import DriverError
from motion_cueing.drivers.packet import AxisMapping, PacketFormat, raw_packet

S = 0.762  # the seed's half stroke, m
FLYPT = '<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>'


def exact_count(e: float, lo: float, hi: float, bits: int) -> int:
    """Nearest count (ties to even) of e, by exact rational arithmetic, clamped."""
    full = 2 ** bits - 1
    x = (Fraction(e) - Fraction(lo)) / (Fraction(hi) - Fraction(lo)) * full
    return min(max(round(x), 0), full)  # round() of a Fraction: nearest, ties to even


def test_flypt_default_string_sixteen_bit_big_endian():
    fmt = PacketFormat(FLYPT, AxisMapping(16, -S, S), 'binary_be')
    ext = np.array([-S, S, 0.0, -0.1151, 0.3, -0.6858])
    packet, counts, clamped = fmt.encode(ext)
    expected = [exact_count(e, -S, S, 16) for e in ext]
    assert list(counts) == expected
    assert expected[:3] == [0, 65535, 32768]  # the ends; 0 m is 32767.5 -> 32768 (even)
    assert packet == b'\xff\xff' + struct.pack('>6H', *expected) + b'\n\r'
    assert len(packet) == 16 == fmt.max_length() and not clamped.any()
    # What the controller reads back is within half a count of what was asked.
    assert np.all(np.abs(fmt.decode(packet) - ext) <= 0.5 * fmt.mapping.lsb_m + 1e-15)


def test_rotary_stewart_style_six_uint16_little_endian_with_xor():
    # 6DOF Rotary Stewart (knaufinator/Mini-6DOF) layout: AA 55, 6 x uint16 LE, XOR.
    fmt = PacketFormat('<170><85><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><xor>',
                       AxisMapping(12, -S, S), 'binary_le')
    counts = [0, 4095, 2047, 2048, 1, 0x0A0D & 0xFFF]
    payload = struct.pack('<6H', *counts)
    packet = fmt.encode_counts(counts)
    assert packet == b'\xaa\x55' + payload + bytes([reduce(lambda a, b: a ^ b, payload)])
    assert len(packet) == 15
    assert list(fmt.decode_counts(packet)) == counts
    with pytest.raises(DriverError, match='checksum'):
        fmt.decode_counts(packet[:-1] + bytes([packet[-1] ^ 1]))


def test_ascii_simtools_strings_decimal_and_hex():
    dec = PacketFormat('A<Axis1a>B<Axis2a>C<Axis3a>D<Axis4a>E<Axis5a>F<Axis6a>X',
                       AxisMapping(8, -S, S), 'decimal')
    assert dec.encode_counts([127, 0, 255, 9, 10, 100]) == b'A127B0C255D9E10F100X'
    assert list(dec.decode_counts(b'A127B0C255D9E10F100X')) == [127, 0, 255, 9, 10, 100]
    assert dec.max_length() == len('A255B255C255D255E255F255X')
    csv = PacketFormat('<Axis1a>,<Axis2a>,<Axis3a>,<Axis4a>,<Axis5a>,<Axis6a>X',
                       AxisMapping(12, -S, S), 'decimal')
    assert csv.encode_counts([2047] * 6) == b'2047,2047,2047,2047,2047,2047X'
    hexf = PacketFormat('X<Axis1a>Y<Axis2a>Z', AxisMapping(10, -S, S), 'hex')
    assert hexf.encode_counts([511, 10, 0, 0, 0, 0]) == b'X1FFYAZ'  # upper case, unpadded
    assert list(hexf.decode_counts(b'X1FFYAZ'))[:2] == [511, 10]


def test_motion4sim_direct_mode_and_command_bytes():
    # docs.motion4sim.com: FF FF, 8 x 24 bit (two unused channels as '000000'), LF CR.
    fmt = PacketFormat('<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>000000'
                       '<10><13>', AxisMapping(24, -S, S), 'binary_be')
    packet = fmt.encode_counts([0x7FFFFF, 0x010005, 0, 0xFFFFFF, 1, 0x7F0012])
    assert packet == (b'\xff\xff' + bytes.fromhex('7fffff 010005 000000 ffffff 000001 7f0012')
                      + b'000000\n\r')
    assert len(packet) == 28  # "must always have a fixed length of 28 bytes"
    # The serial-commands page's frames: f9 f9, command, value, 0a 0d.
    assert raw_packet('<249><249><6><0><0><0><10><13>') == bytes.fromhex('f9f9060000000a0d')
    assert raw_packet('<249><249><5><0><0><0><10><13>') == bytes.fromhex('f9f9050000000a0d')
    assert raw_packet('[ena]') == b'[ena]'  # SMC3's engage command
    assert raw_packet('') == b''


def test_mapping_is_nearest_count_inside_the_range():
    rng = np.random.default_rng(3)
    for bits in (8, 10, 12, 16, 24):
        lo, hi = -0.5, 0.9
        m = AxisMapping(bits, lo, hi)
        ext = np.concatenate([rng.uniform(lo - 0.3, hi + 0.3, 300), [lo, hi, lo - 1, hi + 1]])
        counts, clamped = m.counts(ext)
        assert list(counts) == [exact_count(e, lo, hi, bits) for e in ext]
        assert counts.min() >= 0 and counts.max() <= 2 ** bits - 1
        assert np.array_equal(clamped, (ext < lo - 0.5 * m.lsb_m) | (ext > hi + 0.5 * m.lsb_m))
        inside = ~clamped
        assert np.all(np.abs(m.extensions_m(counts[inside]) - ext[inside])
                      <= 0.5 * m.lsb_m * (1 + 1e-9))
    with pytest.raises(DriverError, match='non-finite'):
        AxisMapping(16, -S, S).counts([0.0, np.nan])


def test_simtools_centre_reached_with_axis_max_set_as_documented():
    # SimTools' interface plugin template maps p in [-1, 1] with H = 2^(bits - 1):
    # p > 0 -> p H + (H - 1), p <= 0 -> (H - 1) - |p| (H - 1), rounded.
    for bits in (8, 10, 16):
        h = 2 ** (bits - 1)
        m = AxisMapping(bits, -S, S * h / (h - 1))  # docs/driver.md
        p = np.linspace(-1.0, 1.0, 2001)
        simtools = np.rint(np.where(p > 0, p * h + (h - 1), (h - 1) - np.abs(p) * (h - 1)))
        ours, _ = m.counts(p * S)
        assert ours[1000] == simtools[1000] == h - 1  # 0 m: SimTools' centre
        assert np.array_equal(ours[p <= 0], simtools[p <= 0])
        assert np.max(np.abs(ours - simtools)) <= 1


@pytest.mark.parametrize('template, axis_format, message', [
    ('<255><Axis7a>', 'binary_be', 'unknown token'),
    ('<256><Axis1a>', 'binary_be', 'not a byte'),
    ('<Axis1a', 'binary_be', 'without a matching'),
    ('a>b<Axis1a>', 'binary_be', 'without "<"'),
    ('<255><255>', 'binary_be', 'no <AxisNa>'),
    ('\u20ac<Axis1a>', 'binary_be', 'not one byte'),
    ('<Axis1a><Axis2a>', 'decimal', 'in a row'),
    ('<Axis1a>5', 'decimal', 'digits'),
    ('<Axis1a>F', 'hex', 'digits'),
    ('<Axis1a><xor>', 'decimal', 'binary'),
    ('<Axis1a>', 'octal', 'axis_format'),
])
def test_templates_that_cannot_be_sent_or_read_are_refused(template, axis_format, message):
    with pytest.raises(DriverError, match=message):
        PacketFormat(template, AxisMapping(16, -S, S), axis_format)


def test_bad_mappings_and_raw_packets_are_refused():
    for bits in (7, 25):
        with pytest.raises(DriverError, match='axis_bits'):
            AxisMapping(bits, -S, S)
    with pytest.raises(DriverError, match='axis_min_m < axis_max_m'):
        AxisMapping(16, S, -S)
    with pytest.raises(DriverError, match='raw packet'):
        raw_packet('<Axis1a>')
    fmt = PacketFormat(FLYPT, AxisMapping(16, -S, S), 'binary_be')
    good = fmt.encode_counts([1, 2, 3, 4, 5, 6])
    for bad in (good[:-1], good + b'\x00', b'\xfe' + good[1:]):
        with pytest.raises(DriverError):
            fmt.decode_counts(bad)


# docs/driver.md, "Worked examples": the seed rig at x 0.2 m, y 0.1 m, roll 0.03 rad,
# pitch 0.05 rad (extensions from eq. 2-70), each format's packet as the docs show it.
DOC_POSE = [0.2, 0.1, 0.0, 0.03, 0.05, 0.0]
DOC_EXAMPLES = [
    (FLYPT, 16, 'binary_be', 'ff ff 78 34 8b ac 5c d6 73 ab 75 5c 48 6b 0a 0d'),
    ('<170><85><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><xor>', 12, 'binary_le',
     'aa 55 83 07 ba 08 cd 05 3a 07 55 07 86 04 13'),
    ('A<Axis1a>B<Axis2a>C<Axis3a>D<Axis4a>E<Axis5a>F<Axis6a>X', 8, 'decimal',
     'A120B139C92D115E117F72X'),
    ('<Axis1a>,<Axis2a>,<Axis3a>,<Axis4a>,<Axis5a>,<Axis6a>X', 12, 'decimal',
     '1923,2234,1485,1850,1877,1158X'),
    ('<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>000000<10><13>', 24,
     'binary_be', 'ff ff 78 34 4a 8b ac 61 5c d6 13 73 ab 5d 75 5c 95 48 6a d8 30 30 30 30 '
     '30 30 0a 0d'),
]


@pytest.mark.parametrize('template, bits, axis_format, shown', DOC_EXAMPLES)
def test_the_worked_examples_of_the_docs(template, bits, axis_format, shown):
    from pathlib import Path

    from motion_cueing.model.kinematics import actuator_extensions
    from motion_cueing.model.params import load_params

    geometry = load_params(None).platform
    ext = actuator_extensions(np.array(DOC_POSE), geometry)
    packet, _counts, _ = PacketFormat(template, AxisMapping(bits, -S, S), axis_format).encode(ext)
    expected = shown.encode() if axis_format == 'decimal' else bytes.fromhex(shown)
    assert packet == expected
    docs = (Path(__file__).resolve().parents[2] / 'docs' / 'driver.md').read_text()
    assert shown in docs and template in docs
