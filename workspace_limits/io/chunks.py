# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A recording as consecutive chunks of pose samples: what the streaming report reads.

The report's stages (limits, ``limits.csv``, the criteria, the perception section,
the figures) take a recording chunk by chunk so that what they hold does not grow
with its length. A chunk is a :class:`~workspace_limits.io.load.Recording` of
consecutive pose rows (``time_s`` and ``pose`` of those rows only, on the whole
recording's time axis: seconds after ``t0_ns``), whose optional signals are cut to
the chunk's time span widened by ``margin_s`` on both sides, plus the last sample
before and the first sample after that window. So ``np.interp`` of a signal at any
time inside the widened window gives the value it gives on the whole signal (the
same two neighbours, or the same end value outside the signal's span). Stages that
need pose rows of the neighbouring chunks (centred filters) keep them themselves.
A signal's samples that belong to a chunk alone (for what counts or plots raw
samples once) are :func:`own_rows`: those in the chunk's ``span_s``.

:class:`RecordingInfo` is what is known of the whole before its first chunk: the
counts, the time line's check, the pose steps' median, smallest and largest step.
A whole :class:`Recording` is a source too (:class:`WholeSource`); the streaming
bag reader (:mod:`workspace_limits.io.spill`) is the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterator, Protocol

import numpy as np
from numpy.typing import NDArray

from workspace_limits.io.load import Recording

FloatArray = NDArray[np.float64]

#: Pose samples per chunk of the report (its memory, not the recording's length's).
CHUNK_SAMPLES = 32768
#: Seconds of every signal kept beyond both ends of a chunk's pose samples.
MARGIN_S = 2.0


@dataclass(frozen=True)
class RecordingInfo:
    """What is known of the whole recording before its chunks are read.

    The fields of :class:`Recording` that are not per sample, and of the pose
    times: ``samples_used`` (N), ``first_time_s``/``last_time_s`` (NaN when empty),
    ``median_dt_s`` (``np.median(np.diff(time_s))``, NaN below 2 samples),
    ``min_dt_s``/``max_dt_s`` of the steps, and per signal its sample count.
    """

    name: str
    kind: str
    source: str
    t0_ns: int
    total_samples: int
    skipped: dict[str, int]
    topics: dict[str, str]
    timeline: dict[str, Any]
    samples_used: int
    first_time_s: float
    last_time_s: float
    median_dt_s: float
    min_dt_s: float
    max_dt_s: float
    signal_samples: dict[str, int] = field(default_factory=dict)

    @property
    def signal_keys(self) -> tuple[str, ...]:
        """Return the keys of the optional signals the recording has, sorted."""
        return tuple(sorted(self.signal_samples))


class ChunkSource(Protocol):
    """A recording read chunk by chunk: :attr:`info`, then :meth:`chunks` (repeatable)."""

    info: RecordingInfo

    def chunks(self, samples: int = CHUNK_SAMPLES, margin_s: float = MARGIN_S
               ) -> Iterator[Recording]:
        """Yield the consecutive chunks of at most ``samples`` pose rows (at least one)."""
        ...

    def perception_grid(self) -> Any:
        """Return the perception grid (``GridBasis``), its ``PerceptionError``, or None.

        :func:`motion_cueing.perception.chunked.grid_basis` of the whole pose times and
        aircraft/imu; None without imu.
        """
        ...


def info_of(recording: Recording) -> RecordingInfo:
    """Return the :class:`RecordingInfo` of a whole recording."""
    t = np.asarray(recording.time_s, dtype=np.float64)
    dt = np.diff(t)
    nan = float('nan')
    return RecordingInfo(
        name=recording.name, kind=recording.kind, source=recording.source,
        t0_ns=int(recording.t0_ns), total_samples=int(recording.total_samples),
        skipped=dict(recording.skipped), topics=dict(recording.topics),
        timeline=dict(recording.timeline), samples_used=int(t.size),
        first_time_s=float(t[0]) if t.size else nan,
        last_time_s=float(t[-1]) if t.size else nan,
        median_dt_s=float(np.median(dt)) if dt.size else nan,
        min_dt_s=float(np.min(dt)) if dt.size else nan,
        max_dt_s=float(np.max(dt)) if dt.size else nan,
        signal_samples={k: int(v[0].size) for k, v in recording.signals.items()})


def signal_window(sig_t: FloatArray, lo_s: float, hi_s: float) -> slice:
    """Return the rows of a signal (times ``sig_t``, increasing) a chunk keeps.

    The samples in ``[lo_s, hi_s]`` and the one before and the one after them.
    """
    a = int(np.searchsorted(sig_t, lo_s, side='left'))
    b = int(np.searchsorted(sig_t, hi_s, side='right'))
    return slice(max(a - 1, 0), min(b + 1, sig_t.size))


def chunk_recording(info: RecordingInfo, time_s: FloatArray, pose: FloatArray,
                    signals: dict[str, tuple[FloatArray, FloatArray]],
                    span_s: tuple[float, float]) -> Recording:
    """Return a chunk: the rows ``time_s``/``pose``, the signals as given, its span."""
    return Recording(name=info.name, kind=info.kind, source=info.source, time_s=time_s,
                     pose=pose, t0_ns=info.t0_ns, total_samples=info.total_samples,
                     skipped=dict(info.skipped), topics=dict(info.topics),
                     signals=signals, timeline=dict(info.timeline), span_s=span_s)


def own_rows(chunk: Recording, sig_t: FloatArray) -> slice:
    """Return the rows of a chunk's signal (times ``sig_t``) that are its own samples.

    Fed chunk after chunk, these rows give once every sample of the signal that any
    chunk holds (those within the recording's pose span widened by ``margin_s``, and
    one more at each end): those at ``chunk.span_s[0] <= t < chunk.span_s[1]``.
    """
    lo, hi = chunk.span_s
    return slice(int(np.searchsorted(sig_t, lo, side='left')),
                 int(np.searchsorted(sig_t, hi, side='left')))


class WholeSource:
    """A loaded :class:`Recording` as a :class:`ChunkSource` (views, no copies)."""

    def __init__(self, recording: Recording) -> None:
        """Wrap ``recording``."""
        self.recording = recording
        self.info = info_of(recording)

    def perception_grid(self) -> Any:
        """Return the perception grid of the recording (:class:`ChunkSource`)."""
        from motion_cueing.perception.chunked import grid_basis, PerceptionError

        imu = self.recording.signal('imu')
        if imu is None:
            return None
        try:
            return grid_basis(self.recording.time_s, imu[0], imu[1])
        except PerceptionError as exc:
            return exc

    def chunks(self, samples: int = CHUNK_SAMPLES, margin_s: float = MARGIN_S
               ) -> Iterator[Recording]:
        """Yield chunks of at most ``samples`` pose rows; signals cut as the module says."""
        rec = self.recording
        n = rec.samples_used
        step = max(int(samples), 1)
        for start in range(0, max(n, 1), step):
            rows = slice(start, min(start + step, n))
            t = rec.time_s[rows]
            lo_span = -np.inf if start == 0 else float(t[0])
            hi_span = float(rec.time_s[rows.stop]) if rows.stop < n else np.inf
            if t.size:
                lo, hi = float(t[0]) - margin_s, float(t[-1]) + margin_s
                signals = {}
                for key, (st, sv) in rec.signals.items():
                    cut = signal_window(st, lo, hi)
                    signals[key] = (st[cut], sv[cut])
            else:
                signals = {k: (st[:0], sv[:0]) for k, (st, sv) in rec.signals.items()}
            yield chunk_recording(self.info, t, rec.pose[rows], signals, (lo_span, hi_span))
