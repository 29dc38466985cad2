# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Read the report's topics from rosbag2 recordings into arrays (seed 3.4.1, Fig. 3.11).

Bags are read with rosbags (rosbag2 directories with sqlite3 or mcap storage, and
single ``.mcap`` / ``.db3`` files, which rosbags 0.11 opens directly). The raw CDR
of every message is collected in one tight loop and parsed with numpy: messages of
one topic normally have one byte layout, so a group of equal-length messages is a
2-D ``uint8`` array whose fixed-offset fields are viewed as little-endian floats.
Messages whose layout differs (other frame_id length, big-endian CDR, other joint
names) fall back to rosbags' own deserialiser; the first message of every group is
always checked against it. No ROS import: this is core code.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from numpy.typing import NDArray

from workspace_limits import ReportInputError  # raised here; importable from here too

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
VECTOR3_STAMPED = 'geometry_msgs/msg/Vector3Stamped'
IMU = 'sensor_msgs/msg/Imu'
JOINT_STATE = 'sensor_msgs/msg/JointState'
ACTUATOR_NAMES = tuple(f'actuator_{i}' for i in range(1, 7))


@dataclass(frozen=True)
class Series:
    """A stamped signal read from one topic.

    ``t_ns`` (M,): header stamps, int64 ns, sorted (unless read with ``sort=False``);
    ``values`` (M, k) float64. ``in_order`` (M,) bool, if known: the message's stamp
    was later than the stamp of every message recorded before it on the topic (False:
    it went backwards).
    """

    topic: str
    t_ns: IntArray
    values: FloatArray
    in_order: NDArray[np.bool_] | None = None


# ------------------------------------------------------------------ topic names

def match_topic(requested: str, topics: dict[str, str]) -> str | None:
    """Return the bag topic that ``requested`` names, or None.

    A name matches with or without its leading slash, and a relative name also
    matches a namespaced topic ending in it (``/sim1/motion/platform_pose``).
    Raises :class:`ReportInputError` if it matches several namespaced topics.
    """
    want = requested.strip().lstrip('/')
    if not want:
        return None
    for topic in topics:
        if topic.lstrip('/') == want:
            return topic
    hits = [t for t in topics if t.lstrip('/').endswith('/' + want)]
    if len(hits) > 1:
        raise ReportInputError(f'topic {requested!r} is ambiguous in the bag: '
                               + ', '.join(sorted(hits)))
    return hits[0] if hits else None


# -------------------------------------------------------------------- CDR parsing

def _align(offset: int, size: int) -> int:
    """Align a byte offset of a CDR buffer (alignment counts after the 4-byte header)."""
    return 4 + ((offset - 4 + size - 1) // size) * size


def _u32(buf: NDArray[np.uint8], offset: int) -> NDArray[np.int64]:
    return np.ascontiguousarray(buf[:, offset:offset + 4]).view('<u4')[:, 0].astype(np.int64)


def _f64(buf: NDArray[np.uint8], offset: int, count: int) -> FloatArray:
    block = np.ascontiguousarray(buf[:, offset:offset + 8 * count]).view('<f8')
    return block.astype(np.float64).reshape(buf.shape[0], count)


def _stamps(buf: NDArray[np.uint8]) -> IntArray:
    sec = np.ascontiguousarray(buf[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
    return sec * 1_000_000_000 + _u32(buf, 8)


def _joint_positions_offset(row: bytes) -> tuple[int, int] | None:
    """Return (offset of the position doubles, number of names) of a JointState row."""
    off = 16 + int.from_bytes(row[12:16], 'little')
    off = _align(off, 4)
    if off + 4 > len(row):
        return None
    count = int.from_bytes(row[off:off + 4], 'little')
    off += 4
    for _ in range(count):
        off = _align(off, 4)
        if off + 4 > len(row):
            return None
        off += 4 + int.from_bytes(row[off:off + 4], 'little')
    off = _align(off, 4)
    if off + 4 > len(row) or int.from_bytes(row[off:off + 4], 'little') != count:
        return None
    off = _align(off + 4, 8)
    if off + 8 * count > len(row):
        return None
    return off, count


def _values_from_msg(msg: Any, msgtype: str, names: tuple[str, ...] | None
                     ) -> tuple[int, list[float]]:
    """Return (stamp ns, values) of one deserialised message."""
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    if msgtype == POSE_STAMPED:
        p, q = msg.pose.position, msg.pose.orientation
        return stamp, [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    if msgtype == VECTOR3_STAMPED:
        v = msg.vector
        return stamp, [v.x, v.y, v.z]
    if msgtype == IMU:
        a, w = msg.linear_acceleration, msg.angular_velocity
        return stamp, [a.x, a.y, a.z, w.x, w.y, w.z]
    if msgtype == JOINT_STATE:
        assert names is not None
        position = np.asarray(msg.position, dtype=np.float64)
        if position.shape != (len(msg.name),):
            raise ValueError(f'{len(msg.name)} names but {position.size} positions')
        index = {n: i for i, n in enumerate(msg.name)}
        missing = [n for n in names if n not in index]
        if missing:
            raise ValueError('no joint ' + ', '.join(missing))
        return stamp, [float(position[index[n]]) for n in names]
    raise ValueError(f'unsupported message type {msgtype}')


def _width(msgtype: str, names: tuple[str, ...] | None) -> int:
    return {POSE_STAMPED: 7, VECTOR3_STAMPED: 3, IMU: 6}.get(
        msgtype, len(names) if names else 0)


def _parse_group(buf: NDArray[np.uint8], msgtype: str, names: tuple[str, ...] | None,
                 deserialize: Callable[[bytes], Any]
                 ) -> tuple[IntArray, FloatArray, NDArray[np.bool_]] | None:
    """Parse equal-length messages ``buf`` (M, L) with one header layout, or None.

    Returns (t_ns, values, fast) where ``fast`` marks the rows parsed from fixed
    offsets; rows not marked need the deserialiser. None if the layout is unknown.
    """
    length = buf.shape[1]
    if length < 17:
        return None
    first = buf[0].tobytes()
    header_end = 16 + int.from_bytes(first[12:16], 'little')
    if msgtype == POSE_STAMPED:
        off, count, want = _align(header_end, 8), 7, None
        columns = np.arange(7)
    elif msgtype == VECTOR3_STAMPED:
        off, count, want = _align(header_end, 8), 3, None
        columns = np.arange(3)
    elif msgtype == IMU:
        off, count, want = _align(header_end, 8), 37, None
        columns = np.array([25, 26, 27, 13, 14, 15])  # linear_acceleration, angular_velocity
    elif msgtype == JOINT_STATE:
        found = _joint_positions_offset(first)
        if found is None or names is None:
            return None
        off, count = found
        want = buf[0, header_end:off]
        msg = deserialize(first)
        order = {n: i for i, n in enumerate(msg.name)}
        if any(n not in order for n in names):
            return None
        columns = np.array([order[n] for n in names])
    else:
        return None
    if off + 8 * count > length:
        return None
    fast = (buf[:, 0] == 0) & (buf[:, 1] == 1) & (_u32(buf, 12) == header_end - 16)
    if want is not None:
        fast &= np.all(buf[:, header_end:off] == want, axis=1)
    values = _f64(buf, off, count)[:, columns]
    t_ns = _stamps(buf)
    # The fixed offsets must give what the deserialiser gives for the first row.
    if fast[0]:
        ref_t, ref_v = _values_from_msg(deserialize(first), msgtype, names)
        if ref_t != t_ns[0] or not np.array_equal(np.asarray(ref_v), values[0],
                                                  equal_nan=True):
            return None
    return t_ns, values, fast


def parse_values(raws: list[bytes], msgtype: str, topic: str,
                 deserialize: Callable[[bytes, str], Any],
                 names: tuple[str, ...] | None = None, *, first_index: int = 0
                 ) -> tuple[IntArray, FloatArray]:
    """Return (t_ns (M,), values (M, k)) of raw CDR messages, in the order given.

    Each message is parsed on its own (fixed offsets, else the deserialiser), so
    parsing a topic in chunks gives the same arrays as parsing it whole.
    ``first_index``: index of ``raws[0]`` on its topic (for error messages). Raises
    :class:`ReportInputError` for a message that cannot be parsed.
    """
    n = len(raws)
    width = _width(msgtype, names)
    t_ns = np.zeros(n, dtype=np.int64)
    values = np.full((n, width), np.nan)
    if n:
        lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
        for length in np.unique(lengths):
            idx = np.flatnonzero(lengths == length)
            if idx.size == n:
                joined = b''.join(raws)
            else:
                joined = b''.join([raws[i] for i in idx])
            buf = np.frombuffer(joined, dtype=np.uint8).reshape(idx.size, int(length))
            t_ns[idx], values[idx] = parse_rows(buf, msgtype, topic, deserialize, names,
                                                first_index=first_index, index=idx)
    return t_ns, values


def parse_rows(buf: NDArray[np.uint8], msgtype: str, topic: str,
               deserialize: Callable[[bytes, str], Any],
               names: tuple[str, ...] | None = None, *, first_index: int = 0,
               index: IntArray | None = None) -> tuple[IntArray, FloatArray]:
    """Return (t_ns (M,), values (M, k)) of M raw messages of one length, ``buf`` (M, L).

    Rows with the common layout are read at fixed offsets, the others by the
    deserialiser, each message on its own. ``index`` (M,): the rows' places among
    the topic's messages from ``first_index`` (for error messages).
    """
    m = buf.shape[0]
    width = _width(msgtype, names)
    t_ns = np.zeros(m, dtype=np.int64)
    values = np.full((m, width), np.nan)
    done = np.zeros(m, dtype=bool)

    def deser(raw: bytes) -> Any:
        return deserialize(raw, msgtype)

    if m:
        length = buf.shape[1]
        # One header layout (frame_id length) per pass; others go to the next.
        hlen = _u32(buf, 12) if length >= 16 else np.zeros(m, dtype=np.int64)
        for h in np.unique(hlen):
            sub = np.flatnonzero(hlen == h)
            try:
                parsed = _parse_group(buf[sub], msgtype, names, deser)
            except Exception:  # noqa: BLE001 - the slow path below names the error
                parsed = None
            if parsed is None:
                continue
            tg, vg, fast = parsed
            t_ns[sub[fast]] = tg[fast]
            values[sub[fast]] = vg[fast]
            done[sub[fast]] = True
    for i in np.flatnonzero(~done):
        try:
            stamp, vals = _values_from_msg(deser(buf[i].tobytes()), msgtype, names)
        except Exception as exc:  # noqa: BLE001 - any failure here is a malformed message
            k = first_index + (int(index[i]) if index is not None else int(i))
            raise ReportInputError(f'malformed {msgtype} message #{k + 1} on '
                                   f'{topic}: {exc}') from None
        t_ns[i] = stamp
        values[i] = vals
    return t_ns, values


def ordered_series(topic: str, t_ns: IntArray, values: FloatArray, *, sort: bool = True
                   ) -> Series:
    """Return the :class:`Series` of parsed messages in log order, with ``in_order``.

    ``in_order``: each stamp passes every earlier one; ``sort``: order by stamp.
    """
    n = t_ns.size
    in_order = np.ones(n, dtype=bool)
    if n > 1:  # recorded order: each stamp must pass every earlier one
        in_order[1:] = t_ns[1:] > np.maximum.accumulate(t_ns)[:-1]
    order = np.argsort(t_ns, kind='stable')
    if sort and np.any(order != np.arange(n)):
        t_ns, values, in_order = t_ns[order], values[order], in_order[order]
    return Series(topic, t_ns, values, in_order)


def parse_messages(raws: list[bytes], msgtype: str, topic: str,
                   deserialize: Callable[[bytes, str], Any],
                   names: tuple[str, ...] | None = None, *, sort: bool = True) -> Series:
    """Parse the raw CDR messages of one topic into a :class:`Series`.

    ``names``: for JointState, the joint names whose positions to take, in order.
    ``sort``: order by stamp (else keep the order of ``raws``, the bag's log order).
    Raises :class:`ReportInputError` for a message that cannot be parsed.
    """
    t_ns, values = parse_values(raws, msgtype, topic, deserialize, names)
    return ordered_series(topic, t_ns, values, sort=sort)


class _TopicChunks:
    """Parsed parts of one topic, appended chunk by chunk (no raw message kept)."""

    def __init__(self, topic: str, msgtype: str, names: tuple[str, ...] | None) -> None:
        self.topic, self.msgtype, self.names = topic, msgtype, names
        self.raws: list[bytes] = []
        self.parts: list[tuple[IntArray, FloatArray]] = []
        self.count = 0

    def flush(self, deserialize: Callable[[bytes, str], Any],
              sink: Sink | None = None) -> None:
        if self.raws:
            part = parse_values(self.raws, self.msgtype, self.topic, deserialize,
                                self.names, first_index=self.count)
            if sink is not None:
                sink(self.topic, None, *part)
            else:
                self.parts.append(part)
            self.count += len(self.raws)
            self.raws = []

    def series(self, sort: bool) -> Series:
        width = _width(self.msgtype, self.names)
        if not self.parts:
            return ordered_series(self.topic, np.zeros(0, dtype=np.int64),
                                  np.zeros((0, width)), sort=sort)
        t_ns = np.concatenate([p[0] for p in self.parts])
        values = np.concatenate([p[1] for p in self.parts]) if len(self.parts) > 1 \
            else self.parts[0][1]
        self.parts = []
        return ordered_series(self.topic, t_ns, values, sort=sort)


#: Raw messages held at most before they are parsed (all topics together).
CHUNK_MESSAGES = 20_000


class _Columns:
    """Log times, stamps and values of one topic, filled in place (capacity doubles).

    Sized from the bag's message count, so an hour of a topic is one allocation
    instead of thousands of small parts and a concatenation.
    """

    def __init__(self, width: int, capacity: int) -> None:
        capacity = max(int(capacity), 16)
        self.n = 0
        self.log_ns = np.empty(capacity, dtype=np.int64)
        self.t_ns = np.empty(capacity, dtype=np.int64)
        self.values = np.empty((capacity, width))

    def append(self, log_ns: IntArray, t_ns: IntArray, values: FloatArray) -> None:
        m = t_ns.size
        if self.n + m > self.t_ns.size:
            size = max(2 * self.t_ns.size, self.n + m)
            for name in ('log_ns', 't_ns', 'values'):
                old = getattr(self, name)
                new = np.empty((size,) + old.shape[1:], dtype=old.dtype)
                new[:self.n] = old[:self.n]
                setattr(self, name, new)
        self.log_ns[self.n:self.n + m] = log_ns
        self.t_ns[self.n:self.n + m] = t_ns
        self.values[self.n:self.n + m] = values
        self.n += m


Wanted = dict[str, tuple[str, tuple[str, ...] | None]]


class StartOver(Exception):
    """A sink cannot take the bag as it is read: the caller reads it another way.

    Raised by :func:`read_bag_topics` when the bulk read fails after the sink got
    rows, and by a sink itself (passed through unchanged).
    """


#: ``sink(topic, log_ns or None, t_ns, values)``: parsed messages of a topic handed on
#: instead of kept (the streaming report, workspace_limits.io.spill). ``log_ns`` None:
#: the rows are in rosbags' order already; else their log times, in the order read.
Sink = Callable[[str, 'IntArray | None', IntArray, FloatArray], None]


def _read_bulk(path: Path, chosen: dict[str, str], wanted: Wanted,
               deserialize: Callable[[bytes, str], Any], sort: bool,
               expected: dict[str, int], sink: Sink | None = None) -> dict[str, Series]:
    """Return {topic: Series} read from finished MCAP files in bulk (mcap_scan).

    ``expected``: message counts per topic from the bag's summary (0: unknown).
    Raises :class:`~workspace_limits.io.mcap_scan.NotBulkReadable` when the bag
    must be read message by message instead. With ``sink`` the parsed rows go
    there as they are read and nothing is returned.
    """
    from workspace_limits.io import mcap_scan

    files = mcap_scan.storage_order(path)
    kinds = {topic: wanted[key] for key, topic in chosen.items()}
    columns = {} if sink is not None else {
        t: _Columns(_width(*k), expected.get(t, 0)) for t, k in kinds.items()}
    counts = dict.fromkeys(kinds, 0)

    def consume(topic: str, rows: NDArray[np.uint8], log_ns: IntArray) -> None:
        msgtype, names = kinds[topic]
        t_ns, values = parse_rows(rows, msgtype, topic, deserialize, names,
                                  first_index=counts[topic])
        counts[topic] += t_ns.size
        if sink is not None:
            sink(topic, log_ns, t_ns, values)
        else:
            columns[topic].append(log_ns, t_ns, values)

    try:
        mcap_scan.read_topics(files, {t: k[0] for t, k in kinds.items()}, consume)
    except (ReportInputError, mcap_scan.NotBulkReadable):
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged file: rosbags names the problem
        raise mcap_scan.NotBulkReadable(str(exc)) from None
    out: dict[str, Series] = {}
    for topic, column in columns.items():
        n = column.n
        log_ns, t_ns, values = column.log_ns[:n], column.t_ns[:n], column.values[:n]
        if n < column.t_ns.size:  # fewer than the summary said: no slack kept
            log_ns, t_ns, values = log_ns.copy(), t_ns.copy(), values.copy()
        del columns[topic].log_ns
        if np.any(log_ns[1:] < log_ns[:-1]):  # rosbags' order: log time, then file
            order = np.argsort(log_ns, kind='stable')
            t_ns, values = t_ns[order], values[order]
        del log_ns
        out[topic] = ordered_series(topic, t_ns, values, sort=sort)
    return out


# ------------------------------------------------------------------- bag reading

def _typestore() -> Any:
    from rosbags.typesys import get_typestore, Stores

    return get_typestore(Stores.ROS2_JAZZY)


def check_bag_path(path: Path) -> None:
    """Raise :class:`ReportInputError` unless ``path`` looks like a rosbag2 recording.

    A directory without ``metadata.yaml`` but with an mcap or sqlite3 file is an
    unfinished recording: :func:`open_bag_reader` recovers it.
    """
    from workspace_limits.io.recovery import storage_files

    if not path.exists():
        raise ReportInputError(f'bag {path} does not exist')
    if path.is_dir():
        if not (path / 'metadata.yaml').is_file() and not storage_files(path):
            raise ReportInputError(f'{path} is a directory but not a rosbag2 bag '
                                   '(no metadata.yaml, no .mcap or .db3 file)')
    elif path.suffix not in ('.mcap', '.db3'):
        raise ReportInputError(f'{path} is not a bag: expected a rosbag2 directory or a '
                               '.mcap / .db3 file')


@contextmanager
def open_bag_reader(path: str | Path, *, prog: str = 'workspace_limits_report',
                    warn: Callable[[str], None] | None = None) -> Iterator[Any]:
    """Yield an open rosbags ``AnyReader`` of the bag at ``path``: the one way tools open bags.

    An unfinished bag (no metadata.yaml, mcap without summary and footer, sqlite3
    with a journal) is read as far as it is complete, with one line on stderr
    (or to ``warn``) saying so and how many messages were recovered
    (:mod:`workspace_limits.io.recovery`). Raises :class:`ReportInputError`.
    """
    from rosbags.highlevel import AnyReader

    from workspace_limits.io.recovery import BagRecoveryError, readable_bag

    path = Path(path)
    check_bag_path(path)
    kwargs = {} if warn is None else {'warn': warn}
    try:
        with readable_bag(path, prog=prog, **kwargs) as readable:
            with AnyReader([readable], default_typestore=_typestore()) as reader:
                yield reader
    except BagRecoveryError as exc:
        raise ReportInputError(f'cannot read bag {path}: {exc}') from None


def read_bag_topics(path: Path, wanted: dict[str, tuple[str, tuple[str, ...] | None]],
                    resolve: Callable[[dict[str, str]], dict[str, str]], *,
                    sort: bool = True, chunk_messages: int = CHUNK_MESSAGES,
                    bulk: bool = True, sink: Sink | None = None
                    ) -> tuple[dict[str, str], dict[str, Series]]:
    """Read topics of a bag into :class:`Series`.

    ``resolve(topics)`` gets ``{topic: msgtype}`` of the bag and returns
    ``{key: topic}`` of the topics to read; ``wanted[key] = (msgtype, names)``.
    Returns the bag's ``{topic: msgtype}`` and ``{key: Series}``, each sorted by
    stamp, or with ``sort=False`` in the bag's log order. The raw messages are
    parsed every ``chunk_messages`` messages (memory: the arrays, not the bag);
    the result does not depend on it. ``bulk``: finished MCAP files are read
    chunk by chunk in bulk (:mod:`workspace_limits.io.mcap_scan`, the same result,
    many times faster); other bags message by message through rosbags. ``sink``:
    hand the parsed messages on (:data:`Sink`) instead of returning them (the
    returned dict is then empty); the bulk read hands on the messages of each
    chunk and message length in file order, the other read in rosbags' order.
    """
    try:
        with open_bag_reader(path) as reader:
            topics = {c.topic: c.msgtype for c in reader.connections}
            chosen = resolve(topics)
            for key, topic in chosen.items():
                msgtype = wanted[key][0]
                if topics[topic] != msgtype:
                    raise ReportInputError(f'{topic} has type {topics[topic]}, '
                                           f'expected {msgtype}')

            def deserialize(raw: bytes, msgtype: str) -> Any:
                return reader.deserialize(raw, msgtype)

            if bulk and chosen and len(reader.paths) == 1:
                from workspace_limits.io.mcap_scan import NotBulkReadable
                try:
                    counts: dict[str, int] = {}
                    for conn in reader.connections:
                        counts[conn.topic] = counts.get(conn.topic, 0) + int(
                            getattr(conn, 'msgcount', 0) or 0)
                    handed = [0]

                    def bulk_sink(topic: str, log_ns: IntArray | None, t_ns: IntArray,
                                  values: FloatArray) -> None:
                        handed[0] += 1
                        assert sink is not None
                        sink(topic, log_ns, t_ns, values)

                    fast = _read_bulk(Path(reader.paths[0]), chosen, wanted, deserialize,
                                      sort, counts, bulk_sink if sink is not None else None)
                except NotBulkReadable:
                    if sink is not None and handed[0]:  # the sink has rows already
                        raise StartOver('the bag cannot be read in bulk') from None
                else:
                    if sink is not None:
                        return topics, {}
                    return topics, {key: fast[topic] for key, topic in chosen.items()}
            by_topic = {topic: _TopicChunks(topic, *wanted[key])
                        for key, topic in chosen.items()}
            conns = [c for c in reader.connections if c.topic in by_topic]
            appends = {c.id: by_topic[c.topic].raws.append for c in conns}
            if conns:
                held = 0
                limit = max(int(chunk_messages), 1)
                for conn, _, raw in reader.messages(connections=conns):
                    appends[conn.id](raw)
                    held += 1
                    if held >= limit:
                        for chunks in by_topic.values():
                            chunks.flush(deserialize, sink)
                        appends = {c.id: by_topic[c.topic].raws.append for c in conns}
                        held = 0
            for chunks in by_topic.values():
                chunks.flush(deserialize, sink)
            if sink is not None:
                return topics, {}
            parsed = {topic: chunks.series(sort) for topic, chunks in by_topic.items()}
            series = {key: parsed[topic] for key, topic in chosen.items()}
    except (ReportInputError, StartOver):
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags/sqlite/mcap errors of a bad file
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else ''
        raise ReportInputError(f'cannot read bag {path}: {type(exc).__name__}'
                               + (f': {text}' if text else '')) from None
    return topics, series
