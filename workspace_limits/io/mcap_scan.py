# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Read the messages of chosen topics from finished MCAP files in bulk (seed 3.4.1 input).

rosbags reads an MCAP file message by message in Python (a few microseconds each: a
minute for an hour of a full recording). Here each chunk is decompressed once and its
records are walked by a small compiled loop, so the messages of one topic and one
length come out as a 2-D ``uint8`` array (M, L) for the fixed-offset parser of
:mod:`workspace_limits.io.reader`. Messages of a topic are returned in the order
rosbags yields them (by log time, ties in file order). Only finished files (the
footer's magic at the end) are read this way; anything else (unfinished, unknown
compression, one topic on two channels) raises :class:`NotBulkReadable` and the
caller reads the bag with rosbags. No ROS import: core code.
"""

from __future__ import annotations

from pathlib import Path
import struct
from typing import Callable, Iterator
import zlib

import numpy as np
from numpy.typing import NDArray


MAGIC = b'\x89MCAP0\r\n'
OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_FOOTER, OP_DATA_END = 0x04, 0x05, 0x06, 0x02, 0x0F
IntArray = NDArray[np.int64]


class NotBulkReadable(Exception):
    """The file cannot be read in bulk; read it with rosbags instead."""


Records = tuple[IntArray, IntArray, IntArray, IntArray, IntArray]


def _records_py(buf: NDArray[np.uint8]) -> Records:
    """Return (opcode, content start, content length, channel id, log time) per record.

    Channel id and log time are those of message records (0 for others).
    """
    n = buf.size
    count = 0
    pos = 0
    while pos + 9 <= n:
        length = 0
        for b in range(8):
            length |= int(buf[pos + 1 + b]) << (8 * b)
        pos += 9 + length
        count += 1
    ops = np.zeros(count, dtype=np.int64)
    starts = np.zeros(count, dtype=np.int64)
    lengths = np.zeros(count, dtype=np.int64)
    channels = np.zeros(count, dtype=np.int64)
    log_times = np.zeros(count, dtype=np.int64)
    pos = 0
    for i in range(count):
        length = 0
        for b in range(8):
            length |= int(buf[pos + 1 + b]) << (8 * b)
        ops[i] = buf[pos]
        starts[i] = pos + 9
        lengths[i] = length
        if buf[pos] == OP_MESSAGE and length >= 22 and pos + 9 + 22 <= n:
            channels[i] = int(buf[pos + 9]) | (int(buf[pos + 10]) << 8)
            t = 0
            for b in range(8):
                t |= int(buf[pos + 9 + 6 + b]) << (8 * b)
            log_times[i] = t
        pos += 9 + length
    return ops, starts, lengths, channels, log_times


_records: Callable[[NDArray[np.uint8]], Records]
try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; slow but correct
    _records = _records_py
else:
    _records = njit(cache=True, nogil=True)(_records_py)


def _decompressor(name: str) -> Callable[[bytes, int], bytes]:
    if name == '':
        return lambda data, _size: data
    if name == 'lz4':
        import lz4.frame

        return lambda data, _size: lz4.frame.decompress(data)
    if name == 'zstd':
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd  # type: ignore[import-not-found,no-redef]

        return lambda data, _size: zstd.decompress(data)
    raise NotBulkReadable(f'chunk compression {name!r}')


def _string(content: bytes, offset: int) -> tuple[str, int]:
    (length,) = struct.unpack_from('<I', content, offset)
    start = offset + 4
    return content[start:start + length].decode('utf-8', 'replace'), start + length


def finished(path: Path) -> bool:
    """Return True if ``path`` starts and ends with the MCAP magic (a closed file)."""
    size = path.stat().st_size
    if size < 2 * len(MAGIC):
        return False
    with path.open('rb') as f:
        head = f.read(len(MAGIC))
        f.seek(size - len(MAGIC))
        return head == MAGIC and f.read() == MAGIC


def _chunks(path: Path) -> Iterator[tuple[str, NDArray[np.uint8]]]:
    """Yield ('records', decompressed chunk bytes) or ('top', one top-level record)."""
    with path.open('rb', buffering=0) as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise NotBulkReadable('no MCAP magic')
        header = f.read(9)
        while len(header) == 9:
            op = header[0]
            (length,) = struct.unpack_from('<Q', header, 1)
            if op == OP_FOOTER or op == OP_DATA_END:
                return
            if op == OP_CHUNK:
                content = f.read(length)
                if len(content) != length:
                    raise NotBulkReadable('truncated chunk')
                _start, _end, size, crc = struct.unpack_from('<QQQI', content, 0)
                compression, at = _string(content, 28)
                (data_len,) = struct.unpack_from('<Q', content, at)
                data = content[at + 8:at + 8 + data_len]
                raw = _decompressor(compression)(data, size)
                if len(raw) != size or (crc and zlib.crc32(raw) != crc):
                    raise NotBulkReadable('chunk size or checksum mismatch')
                yield 'records', np.frombuffer(raw, dtype=np.uint8)
            elif op in (OP_CHANNEL, OP_MESSAGE):
                content = f.read(length)
                yield 'top', np.frombuffer(header + content, dtype=np.uint8)
            else:
                f.seek(length, 1)
            header = f.read(9)


def storage_order(path: Path) -> list[Path]:
    """Return the storage files of a bag in its metadata's order (a file: itself)."""
    if not path.is_dir():
        return [path]
    meta = path / 'metadata.yaml'
    if not meta.is_file():
        raise NotBulkReadable('no metadata.yaml')
    import yaml

    info = (yaml.safe_load(meta.read_text(encoding='utf-8')) or {}).get(
        'rosbag2_bagfile_information', {})
    names = info.get('relative_file_paths') or []
    if not names:
        raise NotBulkReadable('no storage files in metadata.yaml')
    return [path / Path(name).name for name in names]


def read_topics(paths: list[Path], topics: dict[str, str],
                consume: Callable[[str, NDArray[np.uint8], IntArray], None]) -> None:
    """Hand every message of ``topics`` ({topic: msgtype}) in ``paths`` to ``consume``.

    ``consume(topic, rows (M, L) uint8, log_time_ns (M,))`` is called per chunk and
    message length, in file order; the caller restores rosbags' order (by log time,
    stable). Raises :class:`NotBulkReadable` before anything is consumed if a file
    is not a finished MCAP file; later problems raise it too (the caller starts over
    with rosbags).
    """
    for path in paths:
        if path.suffix != '.mcap' or not finished(path):
            raise NotBulkReadable(f'{path.name} is not a finished MCAP file')
    for path in paths:
        channel_topic: dict[int, str] = {}
        seen_topics: dict[str, int] = {}
        for kind, buf in _chunks(path):
            ops, starts, lengths, channels, log_times = _records(buf)
            for i in np.flatnonzero(ops == OP_CHANNEL):
                content = buf[starts[i]:starts[i] + lengths[i]].tobytes()
                (cid,) = struct.unpack_from('<H', content, 0)
                topic, _ = _string(content, 4)
                channel_topic[int(cid)] = topic
                if topic in topics and seen_topics.setdefault(topic, int(cid)) != int(cid):
                    raise NotBulkReadable(f'{topic} is on more than one channel')
            is_msg = ops == OP_MESSAGE
            if not np.any(is_msg):
                continue
            for cid in np.unique(channels[is_msg]):
                topic = channel_topic.get(int(cid), '')
                if topic not in topics:
                    continue
                sel = np.flatnonzero(is_msg & (channels == cid))
                data_len = lengths[sel] - 22
                for length in np.unique(data_len):
                    group = sel[data_len == length]
                    first = starts[group] + 22
                    rows = buf[first[:, None] + np.arange(int(length))[None, :]]
                    consume(topic, rows, log_times[group])
