# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Packet templates of motion controllers: parse, encode and decode (docs/driver.md).

The SimTools / FlyPT Mover output-string convention: in a template, ``<AxisNa>``
(N = 1..6) is actuator N's value, ``<k>`` (k = 0..255) a literal byte, and every
other character is sent as itself (one byte, Latin-1). This project adds
``<xor>``: one byte, the XOR of every axis byte since the start of the packet or
the previous ``<xor>`` (a checksum some firmware wants). Actuators are numbered as
in the seed's Table 2.2; their values are extensions (eq. 2-70, m from mid-stroke).

An extension e is sent as the integer count

    round((e - axis_min_m) / (axis_max_m - axis_min_m) * (2^bits - 1))

clamped to [0, 2^bits - 1]: ``axis_min_m`` is 0 and ``axis_max_m`` is 2^bits - 1,
linear in between, rounded to the nearest count (ties to even, as .NET's
Math.Round that SimTools uses and Python's round). SimTools itself maps its own
[-1, 1] axis value with the centre at 2^(bits-1) - 1 and a different step on each
side; docs/driver.md shows how to set axis_min/max for a controller that expects it.

Counts are written as ``binary_be`` / ``binary_le`` (ceil(bits / 8) bytes, most /
least significant first), ``decimal`` (ASCII digits, no padding) or ``hex`` (ASCII,
upper case, no padding), as SimTools writes them. A template whose decimal or hex
numbers could not be told apart by the controller (two numbers in a row, or a digit
literal right after one) is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import re
from typing import Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.drivers import DriverError

AXIS_FORMATS = ('binary_be', 'binary_le', 'decimal', 'hex')
#: The driver's default template: two sync bytes, six values, LF CR (FlyPT / SimTools).
DEFAULT_TEMPLATE = '<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>'
MIN_BITS, MAX_BITS = 8, 24
N_AXES = 6

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]

_TOKEN = re.compile(r'<([^<>]*)>')
_AXIS = re.compile(r'Axis([1-6])a')
_DIGITS = {'decimal': b'0123456789', 'hex': b'0123456789ABCDEF'}


@dataclass(frozen=True)
class Axis:
    """Template token: actuator ``index`` (0-based) goes here."""

    index: int


@dataclass(frozen=True)
class Xor:
    """Template token: XOR of the axis bytes since the start or the previous ``<xor>``."""


Token = Union[bytes, Axis, Xor]


def parse_template(template: str, *, axes_allowed: bool = True) -> tuple[Token, ...]:
    """Return the tokens of ``template``: literal byte runs, :class:`Axis`, :class:`Xor`.

    ``axes_allowed=False``: a raw packet (engage, park, estop) of literal bytes only.
    Raises :class:`DriverError` naming the column of a bad token.
    """
    tokens: list[Token] = []
    literal = bytearray()
    pos = 0
    while pos < len(template):
        ch = template[pos]
        if ch == '<':
            match = _TOKEN.match(template, pos)
            if match is None:
                raise DriverError(f'template column {pos + 1}: "<" without a matching ">" '
                                  '(write <60> for a literal "<")')
            body = match.group(1)
            axis = _AXIS.fullmatch(body)
            if body.isdigit():
                value = int(body)
                if value > 255:
                    raise DriverError(f'template column {pos + 1}: literal <{body}> is not '
                                      'a byte (0..255)')
                literal.append(value)
            elif axis is not None or body == 'xor':
                if not axes_allowed:
                    raise DriverError(f'column {pos + 1}: <{body}> in a raw packet (only '
                                      'literal bytes and characters)')
                if literal:
                    tokens.append(bytes(literal))
                    literal.clear()
                tokens.append(Axis(int(axis.group(1)) - 1) if axis is not None else Xor())
            else:
                raise DriverError(f'template column {pos + 1}: unknown token <{body}> '
                                  '(known: <Axis1a>..<Axis6a>, <0>..<255>, <xor>)')
            pos = match.end()
            continue
        if ch == '>':
            raise DriverError(f'template column {pos + 1}: ">" without "<" (write <62>)')
        code = ord(ch)
        if code > 255:
            raise DriverError(f'template column {pos + 1}: character {ch!r} is not one byte '
                              '(write it as <k> literals)')
        literal.append(code)
        pos += 1
    if literal:
        tokens.append(bytes(literal))
    return tuple(tokens)


def raw_packet(text: str) -> bytes:
    """Return the bytes of a raw packet string (``<k>`` literals and characters)."""
    return b''.join(t for t in parse_template(text, axes_allowed=False)
                    if isinstance(t, bytes))


@dataclass(frozen=True)
class AxisMapping:
    """Extension (m) <-> count: ``min_m`` -> 0, ``max_m`` -> 2^bits - 1, linear."""

    bits: int
    min_m: float
    max_m: float

    def __post_init__(self) -> None:
        """Check the bit depth and the range."""
        if not (isinstance(self.bits, int) and MIN_BITS <= self.bits <= MAX_BITS):
            raise DriverError(f'axis_bits must be an integer {MIN_BITS}..{MAX_BITS}, '
                              f'got {self.bits}')
        if not (math.isfinite(self.min_m) and math.isfinite(self.max_m)
                and self.min_m < self.max_m):
            raise DriverError(f'need finite axis_min_m < axis_max_m, got {self.min_m}, '
                              f'{self.max_m}')

    @property
    def full_scale(self) -> int:
        """Return the largest count, 2^bits - 1."""
        return (1 << self.bits) - 1

    @property
    def lsb_m(self) -> float:
        """Return the extension of one count, m."""
        return (self.max_m - self.min_m) / self.full_scale

    def counts(self, extensions_m: ArrayLike) -> tuple[IntArray, NDArray[np.bool_]]:
        """Return (counts, clamped) of extensions (...): nearest count, inside the range.

        Raises :class:`DriverError` for a non-finite extension: no value is made up.
        """
        ext = np.asarray(extensions_m, dtype=np.float64)
        if not np.all(np.isfinite(ext)):
            raise DriverError('non-finite extension: nothing is sent')
        raw = np.rint((ext - self.min_m) / (self.max_m - self.min_m) * self.full_scale)
        clamped = (raw < 0) | (raw > self.full_scale)
        return np.clip(raw, 0, self.full_scale).astype(np.int64), clamped

    def extensions_m(self, counts: ArrayLike) -> FloatArray:
        """Return the extensions (m) that counts (...) stand for."""
        c = np.asarray(counts, dtype=np.float64)
        return self.min_m + c * ((self.max_m - self.min_m) / self.full_scale)


class PacketFormat:
    """A parsed template with its axis mapping and number format: bytes <-> extensions."""

    def __init__(self, template: str, mapping: AxisMapping, axis_format: str) -> None:
        """Parse ``template``; raise :class:`DriverError` if it cannot be sent or read."""
        if axis_format not in AXIS_FORMATS:
            raise DriverError(f'axis_format must be one of {", ".join(AXIS_FORMATS)}, '
                              f'got {axis_format!r}')
        self.template = template
        self.mapping = mapping
        self.axis_format = axis_format
        self.tokens = parse_template(template)
        if not any(isinstance(t, Axis) for t in self.tokens):
            raise DriverError('packet_format has no <AxisNa>: it would send no actuator')
        self.axes = tuple(sorted({t.index for t in self.tokens if isinstance(t, Axis)}))
        self.axis_bytes = (mapping.bits + 7) // 8
        if axis_format in _DIGITS:
            if any(isinstance(t, Xor) for t in self.tokens):
                raise DriverError('<xor> needs a binary axis_format (a checksum byte in a '
                                  f'{axis_format} string could read as a digit)')
            self._check_separable()

    @property
    def binary(self) -> bool:
        """Return whether values are raw bytes (fixed packet length)."""
        return self.axis_format.startswith('binary')

    def max_length(self) -> int:
        """Return the longest packet this format can produce, bytes."""
        if self.binary:
            width = self.axis_bytes
        else:
            width = len(self._digits(self.mapping.full_scale))
        return sum(len(t) if isinstance(t, bytes) else width if isinstance(t, Axis) else 1
                   for t in self.tokens)

    def _check_separable(self) -> None:
        digits = _DIGITS[self.axis_format]
        previous: Token | None = None
        for token in self.tokens:
            if isinstance(previous, Axis):
                if isinstance(token, Axis):
                    raise DriverError(f'{self.axis_format} values <Axis{previous.index + 1}a>'
                                      f'<Axis{token.index + 1}a> in a row cannot be told '
                                      'apart: put a separator between them')
                if isinstance(token, bytes) and token[0] in digits:
                    raise DriverError(f'{self.axis_format}: the literal {chr(token[0])!r} '
                                      f'after <Axis{previous.index + 1}a> reads as one of '
                                      'its digits: use another separator')
            previous = token

    def _digits(self, count: int) -> bytes:
        if self.axis_format == 'decimal':
            return str(count).encode('ascii')
        return format(count, 'X').encode('ascii')

    def _value_bytes(self, count: int) -> bytes:
        if self.axis_format == 'binary_be':
            return int(count).to_bytes(self.axis_bytes, 'big')
        if self.axis_format == 'binary_le':
            return int(count).to_bytes(self.axis_bytes, 'little')
        return self._digits(count)

    def encode_counts(self, counts: Sequence[int] | IntArray) -> bytes:
        """Return the packet for six counts (index = actuator number - 1)."""
        out = bytearray()
        check = 0
        for token in self.tokens:
            if isinstance(token, bytes):
                out += token
            elif isinstance(token, Axis):
                value = self._value_bytes(int(counts[token.index]))
                for b in value:
                    check ^= b
                out += value
            else:
                out.append(check)
                check = 0
        return bytes(out)

    def encode(self, extensions_m: ArrayLike) -> tuple[bytes, IntArray, NDArray[np.bool_]]:
        """Return (packet, counts (6,), clamped (6,)) for six extensions, m.

        Raises :class:`DriverError` for a non-finite extension.
        """
        ext = np.asarray(extensions_m, dtype=np.float64).reshape(N_AXES)
        counts, clamped = self.mapping.counts(ext)
        return self.encode_counts(counts), counts, clamped

    def decode_counts(self, packet: bytes) -> IntArray:
        """Return the six counts in ``packet`` (-1 for an actuator the template omits).

        The inverse of :meth:`encode_counts`, as a controller would read the packet;
        raises :class:`DriverError` where the packet does not follow the template.
        """
        counts = np.full(N_AXES, -1, dtype=np.int64)
        pos = 0
        check = 0
        for token in self.tokens:
            if isinstance(token, bytes):
                if packet[pos:pos + len(token)] != token:
                    raise DriverError(f'byte {pos}: expected {token!r}, got '
                                      f'{packet[pos:pos + len(token)]!r}')
                pos += len(token)
                continue
            if isinstance(token, Xor):
                if pos >= len(packet) or packet[pos] != check:
                    raise DriverError(f'byte {pos}: checksum mismatch')
                pos += 1
                check = 0
                continue
            if self.binary:
                value = packet[pos:pos + self.axis_bytes]
                if len(value) != self.axis_bytes:
                    raise DriverError(f'byte {pos}: packet ends inside a value')
                count = int.from_bytes(value, 'big' if self.axis_format == 'binary_be'
                                       else 'little')
            else:
                digits = _DIGITS[self.axis_format]
                end = pos
                while end < len(packet) and packet[end] in digits:
                    end += 1
                value = packet[pos:end]
                if not value:
                    raise DriverError(f'byte {pos}: expected {self.axis_format} digits')
                count = int(value, 10 if self.axis_format == 'decimal' else 16)
            if count > self.mapping.full_scale:
                raise DriverError(f'byte {pos}: count {count} beyond {self.mapping.bits} bits')
            if counts[token.index] >= 0 and counts[token.index] != count:
                raise DriverError(f'actuator {token.index + 1} has two values')
            counts[token.index] = count
            for b in value:
                check ^= b
            pos += len(value)
        if pos != len(packet):
            raise DriverError(f'{len(packet) - pos} bytes after the end of the template')
        return counts

    def decode(self, packet: bytes) -> FloatArray:
        """Return the six extensions (m) in ``packet`` (NaN for an omitted actuator)."""
        counts = self.decode_counts(packet)
        ext = self.mapping.extensions_m(counts)
        return np.where(counts >= 0, ext, np.nan)
