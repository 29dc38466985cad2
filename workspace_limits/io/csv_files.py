# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Write ``limits.csv`` fast and at full precision (docs/interfaces.md, seed 3.4.2 output).

Python's per-value float formatting costs about 3 s for an hour at 100 Hz (19
columns, 6.8 million values). Here the numbers are formatted in numpy: each value
becomes 17 significant digits in scientific notation (enough for float64 to read
back bit-exactly), computed with 80-bit long-double arithmetic, trailing zeros
removed, and the characters written by a small numba kernel. ``nan``,
``inf`` and ``-inf`` are written as such. Falls back to ``%.17g`` where long double
is no wider than double.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

LIMITS_COLUMNS = ('time_s', 'x', 'y', 'z', 'roll', 'pitch', 'yaw',
                  'x_lower', 'x_upper', 'y_lower', 'y_upper', 'z_lower', 'z_upper',
                  'roll_lower', 'roll_upper', 'pitch_lower', 'pitch_upper',
                  'yaw_lower', 'yaw_upper')

_DIGITS = 17
_WIDTH = 1 + 1 + 1 + (_DIGITS - 1) + 1 + 1 + 3  # sign d . ddd e sign eee
_EXACT = np.finfo(np.longdouble).nmant >= 63
_POW10 = np.power(np.longdouble(10), np.arange(-360, 361, dtype=np.longdouble))


def _format_block(values: FloatArray) -> bytes:
    """Return CSV text of a 2-D float array block, rows ending in newline."""
    rows, cols = values.shape
    v = values.reshape(-1)
    finite = np.isfinite(v)
    a = np.abs(np.where(finite, v, 1.0))
    nonzero = a > 0.0
    exp10 = np.zeros(v.size, dtype=np.int64)
    exp10[nonzero] = np.floor(np.log10(a[nonzero])).astype(np.int64)
    limit_lo = np.uint64(10 ** (_DIGITS - 1))
    limit_hi = np.uint64(10 ** _DIGITS)
    for _ in range(3):  # log10 may be one off near powers of ten
        scaled = np.rint(a.astype(np.longdouble) * _POW10[360 + _DIGITS - 1 - exp10])
        mant = np.where(nonzero, scaled, 0).astype(np.uint64)
        high = nonzero & (mant >= limit_hi)
        low = nonzero & (mant < limit_lo)
        if not (high.any() or low.any()):
            break
        exp10 = exp10 + high - low
    out = np.empty(v.size * (_WIDTH + 1), dtype=np.uint8)
    used = _write_text(v, mant, exp10, cols, out)
    return out[:used].tobytes()


def _write_text_py(v: FloatArray, mant: NDArray[np.uint64], exp10: NDArray[np.int64],
                   cols: int, out: NDArray[np.uint8]) -> int:
    """Write each value as d.ddd(e+-dd) text with separators into ``out``; return bytes."""
    pos = 0
    digits = np.zeros(_DIGITS, dtype=np.uint8)
    for i in range(v.size):
        x = v[i]
        if x != x:
            out[pos] = 110  # nan
            out[pos + 1] = 97
            out[pos + 2] = 110
            pos += 3
        elif x == np.inf or x == -np.inf:
            if x < 0:
                out[pos] = 45
                pos += 1
            out[pos] = 105  # inf
            out[pos + 1] = 110
            out[pos + 2] = 102
            pos += 3
        else:
            if np.signbit(x):
                out[pos] = 45
                pos += 1
            m = mant[i]
            ten = np.uint64(10)
            for k in range(_DIGITS - 1, -1, -1):
                digits[k] = np.uint8(m % ten)
                m = m // ten
            last = 1
            for k in range(_DIGITS - 1, 0, -1):
                if digits[k] != 0:
                    last = k
                    break
            out[pos] = 48 + digits[0]
            out[pos + 1] = 46  # '.'
            pos += 2
            for k in range(1, last + 1):
                out[pos] = 48 + digits[k]
                pos += 1
            e = exp10[i]
            out[pos] = 101  # 'e'
            out[pos + 1] = 45 if e < 0 else 43
            pos += 2
            if e < 0:
                e = -e
            if e >= 100:
                out[pos] = 48 + e // 100
                pos += 1
            out[pos] = 48 + (e // 10) % 10
            out[pos + 1] = 48 + e % 10
            pos += 2
        out[pos] = 10 if (i + 1) % cols == 0 else 44  # newline or ','
        pos += 1
    return pos


_write_text: Callable[..., int]
try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; slow but correct
    _write_text = _write_text_py
else:
    _write_text = njit(cache=True, nogil=True)(_write_text_py)


def iter_rows_text(values: FloatArray, *, chunk_rows: int = 20000) -> Iterator[bytes]:
    """Yield CSV text (no header) of ``values`` (N, k) in chunks, full float64 precision."""
    arr = np.ascontiguousarray(values, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError('values must be 2-D')
    for i in range(0, arr.shape[0], chunk_rows):
        block = arr[i:i + chunk_rows]
        if _EXACT:
            yield _format_block(block)
        else:  # pragma: no cover - only where long double is plain double
            fmt = ','.join(['%.17g'] * arr.shape[1])
            yield ''.join(fmt % tuple(r) + '\n' for r in block.tolist()).encode()


def format_rows(values: FloatArray) -> bytes:
    """Return CSV text (no header) of ``values`` (N, k), full float64 precision."""
    return b''.join(iter_rows_text(values))


class LimitsCsvWriter:
    """``limits.csv`` written a block of samples at a time (the streaming report).

    A context manager: the header on entry, :meth:`write` per block, closed on exit.
    The text is that of :func:`write_limits_csv` of the whole.
    """

    _ROWS = 5000  # rows formatted per call: no (N, 19) copy of the recording

    def __init__(self, path: Path) -> None:
        """Open ``path`` for writing (truncated)."""
        self.path = Path(path)
        self._stream: Any = None

    def __enter__(self) -> LimitsCsvWriter:
        """Write the header row; return self."""
        self._stream = self.path.open('wb')
        self._stream.write((','.join(LIMITS_COLUMNS) + '\n').encode())
        return self

    def __exit__(self, *_exc: object) -> None:
        """Close the file."""
        self._stream.close()

    def write(self, time_s: FloatArray, pose: FloatArray, lower: FloatArray,
              upper: FloatArray) -> None:
        """Append one row per sample (``time_s`` (N,), the others (N, 6))."""
        n = pose.shape[0]
        for start in range(0, n, self._ROWS):
            part = slice(start, min(start + self._ROWS, n))
            table = np.empty((part.stop - start, 19))
            table[:, 0] = time_s[part]
            table[:, 1:7] = pose[part]
            table[:, 7::2] = lower[part]
            table[:, 8::2] = upper[part]
            for text in iter_rows_text(table, chunk_rows=self._ROWS):
                self._stream.write(text)


def write_limits_csv(path: Path, time_s: FloatArray, pose: FloatArray, lower: FloatArray,
                     upper: FloatArray) -> None:
    """Write ``limits.csv``: header row, one row per sample, columns of docs/interfaces.md.

    ``time_s`` (N,), ``pose`` / ``lower`` / ``upper`` (N, 6); limits unfiltered,
    NaN (``nan``) where the pose is outside the stroke.
    """
    with LimitsCsvWriter(path) as writer:
        writer.write(time_s, pose, lower, upper)
