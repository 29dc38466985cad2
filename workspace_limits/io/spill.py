# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A bag read once into column files on disk, then handed out chunk by chunk (3.4.1).

:func:`spill_bag` reads a report's bag (the topics and rules of
:func:`workspace_limits.io.load.load_bag`) and writes each topic's kept messages,
as they are parsed, into two files of a temporary directory: the header stamps
(int64 ns) and the values (float64 rows). It keeps in memory only what the time
line's checks need (a running maximum of the stamps per topic, counts, the pose
steps' median). :class:`SpilledRecording` then yields the recording as the chunks
of :mod:`workspace_limits.io.chunks`, each read back from the files, so the report
holds a chunk at a time whatever the recording's length. The recording is the one
``load_bag`` returns, value for value (:meth:`SpilledRecording.whole` gives it; a
test compares).

The same rules as ``load_bag``: on every topic the messages whose stamp passes
every earlier one (in the bag's log order) are kept, the others are counted; the
pose source's non-finite samples are dropped and counted; times are seconds after
the pose source's first stamp. What differs: with poses solved from actuator
extensions, the inverse transformation warm-starts within each block of parsed
messages, so the first sample of a block starts from the null pose (the same pose
within the solver's tolerance). A bag whose MCAP chunks overlap in log time (not
written by rosbag2) cannot be handed out in order while it is read:
:func:`open_recording` reads it whole instead (``load_bag``).
"""

from __future__ import annotations

import math
from pathlib import Path
import tempfile
from typing import Any, Iterator

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.params import PlatformGeometry
from workspace_limits.io.chunks import (CHUNK_SAMPLES, chunk_recording, ChunkSource, MARGIN_S,
                                        RecordingInfo, signal_window, WholeSource)
from workspace_limits.io.load import (bag_topics_plan, load_bag, poses_from_extensions,
                                      poses_from_pose_stamped, Recording)
from workspace_limits.io.reader import (_width, CHUNK_MESSAGES, read_bag_topics,
                                        ReportInputError, StartOver)
from workspace_limits.io.timeline import GAP_SAMPLES
from workspace_limits.running import RunningMedian

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_READ_ROWS = 32768  # rows read back from a column file at a time
_INT64_MIN = np.iinfo(np.int64).min
#: Columns per row of the signals converted when read (load_bag's conversions).
_WIDTHS = {'pose_command': 6, 'tilt_target': 2, 'tilt_rate': 2}


class _Column:
    """Stamps (int64 ns) and values (float64, ``width`` per row) of one key, on disk."""

    def __init__(self, directory: Path, key: str, width: int) -> None:
        self.t_path = directory / f'{key}.t_ns'
        self.v_path = directory / f'{key}.values'
        self.width = int(width)
        self.n = 0
        self._t: Any = self.t_path.open('wb')
        self._v: Any = self.v_path.open('wb')

    def append(self, t_ns: IntArray, values: FloatArray) -> None:
        if t_ns.size:
            np.ascontiguousarray(t_ns, dtype=np.int64).tofile(self._t)
            np.ascontiguousarray(values, dtype=np.float64).reshape(
                t_ns.size, self.width).tofile(self._v)
            self.n += int(t_ns.size)

    def close(self) -> None:
        if self._t is not None:
            self._t.close()
            self._v.close()
            self._t = self._v = None

    def read(self, start: int, stop: int) -> tuple[IntArray, FloatArray]:
        """Return rows ``start:stop`` (clipped to the column)."""
        start, stop = max(int(start), 0), min(int(stop), self.n)
        count = max(stop - start, 0)
        with self.t_path.open('rb') as stream:
            t = np.fromfile(stream, dtype=np.int64, count=count, offset=8 * start)
        with self.v_path.open('rb') as stream:
            v = np.fromfile(stream, dtype=np.float64, count=count * self.width,
                            offset=8 * start * self.width)
        return t, v.reshape(count, self.width)


class _LogOrder:
    """Rows of one topic in rosbags' order (log time, ties in the order read).

    The bulk read hands rows over per chunk and message length; rows wait until
    no row read later can come before them (a later block's earliest log time).
    A row read later that belongs before a row already handed on raises
    :class:`StartOver`.
    """

    def __init__(self) -> None:
        self.log = np.zeros(0, dtype=np.int64)
        self.t = np.zeros(0, dtype=np.int64)
        self.v: FloatArray | None = None
        self.done_max = _INT64_MIN

    def add(self, log_ns: IntArray | None, t_ns: IntArray, values: FloatArray
            ) -> tuple[IntArray, FloatArray]:
        if log_ns is None:  # rosbags' order already
            return t_ns, values
        if log_ns.size == 0:
            return t_ns[:0], values[:0]
        first = int(np.min(log_ns))
        if first < self.done_max:
            raise StartOver('messages of a topic are not in log-time order across chunks')
        log = np.concatenate([self.log, log_ns])
        t = np.concatenate([self.t, t_ns])
        v = values if self.v is None else np.concatenate([self.v, values])
        order = np.argsort(log, kind='stable')
        log, t, v = log[order], t[order], v[order]
        ready = int(np.searchsorted(log, first, side='left'))
        if ready:
            self.done_max = max(self.done_max, int(log[ready - 1]))
        self.log, self.t, self.v = log[ready:], t[ready:], v[ready:]
        return t[:ready], v[:ready]

    def rest(self) -> tuple[IntArray, FloatArray] | None:
        if self.v is None or self.t.size == 0:
            return None
        out = (self.t, self.v)
        self.log, self.t, self.v = self.log[:0], self.t[:0], self.v[:0]
        return out


class _Spill:
    """The sink of :func:`read_bag_topics`: keeps the in-order rows, writes them to disk."""

    def __init__(self, directory: Path, geometry: PlatformGeometry,
                 decided: dict[str, str]) -> None:
        self.directory = directory
        self.geometry = geometry
        self.decided = decided
        self.key_of: dict[str, str] = {}
        self.columns: dict[str, _Column] = {}
        self.order: dict[str, _LogOrder] = {}
        self.last_stamp: dict[str, int] = {}
        self.backwards: dict[str, int] = {}
        self.kept: dict[str, int] = {}
        self.skipped = {'non_finite': 0, 'fk_not_converged': 0}
        self.t0_ns: int | None = None
        self.steps = RunningMedian()
        self.step_min = math.inf
        self.step_max = -math.inf
        self.last_t_s: float | None = None

    def column(self, key: str, width: int) -> _Column:
        if key not in self.columns:
            self.columns[key] = _Column(self.directory, key, width)
        return self.columns[key]

    def __call__(self, topic: str, log_ns: IntArray | None, t_ns: IntArray,
                 values: FloatArray) -> None:
        order = self.order.setdefault(topic, _LogOrder())
        self._take(topic, *order.add(log_ns, t_ns, values))

    def finish(self) -> None:
        for topic, order in self.order.items():
            rest = order.rest()
            if rest is not None:
                self._take(topic, *rest)
        for column in self.columns.values():
            column.close()

    def _take(self, topic: str, t_ns: IntArray, values: FloatArray) -> None:
        if t_ns.size == 0:
            return
        prev = self.last_stamp.get(topic, _INT64_MIN)
        running = np.maximum.accumulate(np.concatenate([[prev], t_ns]))[:-1]
        keep = t_ns > running  # each stamp passes every earlier one (timeline.py)
        self.last_stamp[topic] = max(prev, int(np.max(t_ns)))
        dropped = int(np.count_nonzero(~keep))
        if dropped:
            self.backwards[topic] = self.backwards.get(topic, 0) + dropped
        t_ns, values = t_ns[keep], values[keep]
        if t_ns.size == 0:
            return
        key = self.key_of[topic]
        self.kept[key] = self.kept.get(key, 0) + int(t_ns.size)
        main = 'pose' if self.decided['source'] == 'pose' else 'extensions'
        if key == main:
            self._take_main(key, t_ns, values)
            return
        if key == 'pose_command':
            values = poses_from_pose_stamped(values)
        elif key in ('tilt_target', 'tilt_rate'):
            values = values[:, 0:2]
        self.column(key, values.shape[1]).append(t_ns, values)

    def _take_main(self, key: str, t_ns: IntArray, values: FloatArray) -> None:
        if self.t0_ns is None:
            self.t0_ns = int(t_ns[0])
        if key == 'pose':
            pose = poses_from_pose_stamped(values)
            ok = np.all(np.isfinite(pose), axis=1)
            self.skipped['non_finite'] += int(np.count_nonzero(~ok))
        else:
            self.column('extensions', values.shape[1]).append(t_ns, values)
            finite = np.all(np.isfinite(values), axis=1)
            pose = np.full((t_ns.size, 6), np.nan)
            solved, converged = poses_from_extensions(values[finite], self.geometry)
            pose[finite] = solved
            ok = np.zeros(t_ns.size, dtype=bool)
            ok[finite] = converged
            self.skipped['non_finite'] += int(np.count_nonzero(~finite))
            self.skipped['fk_not_converged'] += int(np.count_nonzero(finite & ~ok))
        t_ok = t_ns[ok]
        self.column('pose_rows', 6).append(t_ok, pose[ok])
        if t_ok.size:
            t_s = (t_ok - self.t0_ns).astype(np.float64) * 1e-9
            steps = np.diff(t_s if self.last_t_s is None
                            else np.concatenate([[self.last_t_s], t_s]))
            self.last_t_s = float(t_s[-1])
            if steps.size:
                self.steps.add(steps)
                self.step_min = min(self.step_min, float(np.min(steps)))
                self.step_max = max(self.step_max, float(np.max(steps)))


def _time_blocks(column: _Column, t0_ns: int, rows: tuple[int, int] | None = None
                 ) -> Iterator[FloatArray]:
    """Yield the pose times (s after ``t0_ns``) in blocks, each with the previous last.

    ``rows``: only those of rows ``[a, b)`` (default all).
    """
    a, b = (0, column.n) if rows is None else rows
    last: FloatArray = np.zeros(0)
    for start in range(a, b, _READ_ROWS):
        t_ns, _ = column.read(start, min(start + _READ_ROWS, b))
        t_s = (t_ns - t0_ns).astype(np.float64) * 1e-9
        yield np.concatenate([last, t_s])
        last = t_s[-1:]


def _exact_median(column: _Column, t0_ns: int, steps: RunningMedian, lo: float,
                  hi: float, rows: tuple[int, int] | None = None) -> float:
    """Return ``np.median`` of the pose steps (of ``rows``), in passes when needed."""
    if steps.exact:
        return steps.median()
    n = steps.n
    ranks = [n // 2] if n % 2 else [n // 2 - 1, n // 2]
    found = []
    for rank in ranks:
        a, b, below = lo, hi, 0
        while True:  # narrow [a, b] to the rank's value: a histogram pass, then a count
            if a == b:
                found.append(a)
                break
            edges = np.linspace(a, b, 4097)
            counts = np.zeros(4096, dtype=np.int64)
            inside = RunningMedian(max_distinct=1 << 16)
            for block in _time_blocks(column, t0_ns, rows):
                dt = np.diff(block)
                sel = dt[(dt >= a) & (dt <= b)]
                counts += np.histogram(sel, bins=edges)[0]
                inside.add(sel)
            if inside.exact:  # few distinct values left: the exact counts have it
                found.append(inside._at(rank - below))
                break
            cum = np.cumsum(counts)
            k = int(np.searchsorted(cum, rank - below, side='right'))
            below += int(cum[k - 1]) if k else 0
            a, b = float(edges[k]), float(edges[k + 1])
            if k < 4095:
                b = float(np.nextafter(b, -math.inf))  # histogram bins are half-open
    if len(found) == 1:
        return float(found[0])
    return float(np.mean(np.array(found)))


def _timeline(column: _Column, t0_ns: int, spill: _Spill,
              backwards: dict[str, int]) -> tuple[dict[str, Any], float]:
    """Return (``check_timeline`` of the pose times, their median step)."""
    out: dict[str, Any] = {'backwards': dict(backwards),
                           'backwards_total': int(sum(backwards.values())),
                           'median_dt_s': None, 'gap_threshold_s': None, 'gaps': 0,
                           'gap_total_s': 0.0, 'largest_gap_s': None,
                           'largest_gap_t_s': None}
    med = math.nan
    if spill.steps.n:
        med = _exact_median(column, t0_ns, spill.steps, spill.step_min, spill.step_max)
        out['median_dt_s'] = med
        if med > 0.0:
            limit = GAP_SAMPLES * med
            out['gap_threshold_s'] = limit
            gaps: list[FloatArray] = []
            largest, where = -math.inf, math.nan
            if spill.step_max > limit:
                for block in _time_blocks(column, t0_ns):
                    dt = np.diff(block)
                    big = np.flatnonzero(dt > limit)
                    if big.size:
                        gaps.append(dt[big])
                        i = int(big[np.argmax(dt[big])])
                        if dt[i] > largest:
                            largest, where = float(dt[i]), float(block[i])
            every = np.concatenate(gaps) if gaps else np.zeros(0)
            out['gaps'] = int(every.size)
            out['gap_total_s'] = float(np.sum(every))
            if every.size:
                out['largest_gap_s'] = largest
                out['largest_gap_t_s'] = where
    out['ok'] = out['backwards_total'] == 0 and out['gaps'] == 0
    return out, med


class _Cursor:
    """A signal read forward from its column: the rows a chunk keeps (chunks.py)."""

    def __init__(self, column: _Column, t0_ns: int) -> None:
        self.column, self.t0_ns = column, t0_ns
        self.next_row = 0
        self.t = np.zeros(0)
        self.v = np.zeros((0, column.width))

    def window(self, lo_s: float, hi_s: float) -> tuple[FloatArray, FloatArray]:
        while (self.t.size == 0 or self.t[-1] <= hi_s) and self.next_row < self.column.n:
            t_ns, v = self.column.read(self.next_row, self.next_row + _READ_ROWS)
            self.next_row += t_ns.size
            self.t = np.concatenate([self.t, (t_ns - self.t0_ns).astype(np.float64) * 1e-9])
            self.v = np.concatenate([self.v, v])
        cut = signal_window(self.t, lo_s, hi_s)
        out = (self.t[cut].copy(), self.v[cut].copy())
        # The next chunk's window starts later: its first row is at cut.start or after.
        self.t, self.v = self.t[cut.start:], self.v[cut.start:]
        return out


class SpilledRecording:
    """A bag's recording in column files (:func:`spill_bag`): a :class:`ChunkSource`.

    Use as a context manager, or call :meth:`close`: the files are removed then.
    """

    def __init__(self, info: RecordingInfo, columns: dict[str, _Column],
                 directory: tempfile.TemporaryDirectory[str]) -> None:
        """Hold the columns (``pose_rows`` and one per signal) and their directory."""
        self.info = info
        self._columns = columns
        self._directory = directory

    def __enter__(self) -> SpilledRecording:
        """Return self."""
        return self

    def __exit__(self, *_exc: object) -> None:
        """Remove the files."""
        self.close()

    def close(self) -> None:
        """Remove the column files (the chunks cannot be read after)."""
        self._directory.cleanup()

    def chunks(self, samples: int = CHUNK_SAMPLES, margin_s: float = MARGIN_S
               ) -> Iterator[Recording]:
        """Yield chunks of at most ``samples`` pose rows (:mod:`workspace_limits.io.chunks`)."""
        info = self.info
        rows = self._columns['pose_rows']
        t0 = info.t0_ns
        cursors = {key: _Cursor(self._columns[key], t0) for key in info.signal_keys}
        n = info.samples_used
        step = max(int(samples), 1)
        for start in range(0, max(n, 1), step):
            t_ns, pose = rows.read(start, start + step + 1)  # one row ahead: the span
            t_all = (t_ns - t0).astype(np.float64) * 1e-9
            m = min(step, n - start)
            t, pose = t_all[:m], pose[:m]
            hi_span = float(t_all[m]) if t_all.size > m else math.inf
            lo_span = -math.inf if start == 0 else float(t[0])
            if t.size:
                lo, hi = float(t[0]) - margin_s, float(t[-1]) + margin_s
                signals = {key: c.window(lo, hi) for key, c in cursors.items()}
            else:
                signals = {key: (np.zeros(0), np.zeros((0, self._columns[key].width)))
                           for key in cursors}
            yield chunk_recording(info, t, pose, signals, (lo_span, hi_span))

    def perception_grid(self) -> Any:
        """Return the perception grid (``GridBasis``) or its ``PerceptionError``; None without imu.

        What :func:`motion_cueing.perception.chunked.grid_basis` returns for the whole
        pose times and aircraft/imu, from passes over the files: the finite imu
        samples' span, the poses inside it, the median of their steps (exact) and
        whether every step is within 1 % of it.
        """
        from motion_cueing.perception import chunked

        info = self.info
        if 'imu' not in self._columns:
            return None
        imu, rows, t0 = self._columns['imu'], self._columns['pose_rows'], info.t0_ns
        first = last = math.nan
        finite = 0
        for start in range(0, imu.n, _READ_ROWS):
            t_ns, v = imu.read(start, start + _READ_ROWS)
            t = (t_ns - t0).astype(np.float64) * 1e-9
            t = t[np.all(np.isfinite(v), axis=1) & np.isfinite(t)]
            if t.size:
                first = float(t[0]) if not finite else first
                last = float(t[-1])
                finite += int(t.size)
        if finite < 2 or rows.n < 3:
            return chunked.PerceptionError(chunked.TOO_FEW)
        lo, hi = first - 1e-9, last + 1e-9
        a = b = 0  # the poses inside [lo, hi]: rows [a, b) (the times increase)
        for start in range(0, rows.n, _READ_ROWS):
            t_ns, _ = rows.read(start, start + _READ_ROWS)
            t = (t_ns - t0).astype(np.float64) * 1e-9
            a += int(np.count_nonzero(t < lo))
            b += int(np.count_nonzero(t <= hi))
        if b - a < 3:
            return chunked.PerceptionError(chunked.NO_OVERLAP)
        steps = RunningMedian()
        smin, smax = math.inf, -math.inf
        for block in _time_blocks(rows, t0, (a, b)):
            dt = np.diff(block)
            if dt.size:
                steps.add(dt)
                smin, smax = min(smin, float(np.min(dt))), max(smax, float(np.max(dt)))
        dt_s = _exact_median(rows, t0, steps, smin, smax, (a, b))
        if not dt_s > 0.0:
            return chunked.PerceptionError(chunked.NOT_INCREASING)
        tol = chunked.TOLERANCE * dt_s
        resampled = not (abs(smax - dt_s) <= tol and abs(smin - dt_s) <= tol)
        return chunked.GridBasis(lo_s=lo, hi_s=hi, resampled=resampled, dt_s=dt_s,
                                 first_s=_row_time(rows, a, t0),
                                 last_s=_row_time(rows, b - 1, t0))

    def whole(self) -> Recording:
        """Return the whole recording in memory (what ``load_bag`` returns)."""
        info = self.info
        t_ns, pose = self._columns['pose_rows'].read(0, info.samples_used)
        rec = chunk_recording(info, (t_ns - info.t0_ns).astype(np.float64) * 1e-9, pose,
                              {}, (-math.inf, math.inf))
        for key in info.signal_keys:
            column = self._columns[key]
            st, sv = column.read(0, column.n)
            rec.signals[key] = ((st - info.t0_ns).astype(np.float64) * 1e-9, sv)
        return rec


def spill_bag(path: str | Path, geometry: PlatformGeometry, *, source: str = 'auto',
              pose_topic: str | None = None, extensions_topic: str | None = None,
              chunk_messages: int = CHUNK_MESSAGES, bulk: bool = True,
              directory: str | Path | None = None) -> SpilledRecording:
    """Read a bag into column files (the arguments and errors of ``load_bag``).

    ``directory``: where the temporary directory of the files goes (None: the
    system's temporary directory). Raises :class:`StartOver` for a bag that cannot be
    handed out in order (:func:`open_recording` then reads it whole).
    """
    path = Path(path)
    wanted, resolve, decided = bag_topics_plan(path, source, pose_topic, extensions_topic)
    tmp = tempfile.TemporaryDirectory(prefix='.spill-', dir=directory)
    spill = _Spill(Path(tmp.name), geometry, decided)

    def plan(topics: dict[str, str]) -> dict[str, str]:
        chosen = resolve(topics)
        spill.key_of = {topic: key for key, topic in chosen.items()}
        for key in chosen:  # every chosen signal is in the recording, even without messages
            if key != 'pose':  # the feedback is a signal whichever the pose source
                spill.column(key, _WIDTHS.get(key) or _width(*wanted[key]))
        return chosen

    try:
        topics, _ = read_bag_topics(path, wanted, plan, chunk_messages=chunk_messages,
                                    bulk=bulk, sink=spill)
        spill.finish()
    except BaseException:
        for column in spill.columns.values():
            column.close()
        tmp.cleanup()
        raise
    main_key = 'pose' if decided['source'] == 'pose' else 'extensions'
    main_topic = next(t for t, k in spill.key_of.items() if k == main_key)
    if spill.kept.get(main_key, 0) == 0:
        tmp.cleanup()
        if source == 'auto' and main_key == 'pose' and spill.kept.get('extensions', 0):
            # An empty pose topic (IK node not running): use the feedback instead.
            return spill_bag(path, geometry, source='extensions', pose_topic=pose_topic,
                             extensions_topic=extensions_topic,
                             chunk_messages=chunk_messages, bulk=bulk, directory=directory)
        raise ReportInputError(f'{path}: topic {main_topic} has no messages')
    assert spill.t0_ns is not None
    rows = spill.column('pose_rows', 6)
    rows.close()
    dropped = spill.backwards.get(main_topic, 0)
    skipped = dict(spill.skipped)
    skipped['stamp_backwards'] = dropped
    timeline, med = _timeline(rows, spill.t0_ns, spill, spill.backwards)
    signal_keys = [k for k in spill.columns if k != 'pose_rows']
    info = RecordingInfo(
        name=path.stem if path.is_file() else path.name, kind='bag', source=main_topic,
        t0_ns=spill.t0_ns, total_samples=spill.kept[main_key] + dropped, skipped=skipped,
        topics=topics, timeline=timeline, samples_used=rows.n,
        first_time_s=_row_time(rows, 0, spill.t0_ns),
        last_time_s=_row_time(rows, rows.n - 1, spill.t0_ns),
        median_dt_s=med, min_dt_s=spill.step_min if spill.steps.n else math.nan,
        max_dt_s=spill.step_max if spill.steps.n else math.nan,
        signal_samples={k: spill.columns[k].n for k in signal_keys})
    return SpilledRecording(info, spill.columns, tmp)


def _row_time(column: _Column, i: int, t0_ns: int) -> float:
    if i < 0 or i >= column.n:
        return math.nan
    t_ns, _ = column.read(i, i + 1)
    return float((t_ns - t0_ns).astype(np.float64)[0] * 1e-9)


def open_recording(path: str | Path, geometry: PlatformGeometry, **kwargs: Any
                   ) -> ChunkSource:
    """Return a bag as a chunk source: spilled to disk, or read whole when it must be."""
    try:
        return spill_bag(path, geometry, **kwargs)
    except StartOver:
        kwargs.pop('directory', None)
        return WholeSource(load_bag(path, geometry, **kwargs))
