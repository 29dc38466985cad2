# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""One report, load -> compute -> plot (seed 3.4, Fig. 3.9 "find and plot limits").

:func:`build_report` is what the CLI runs for each input and what the benchmark
times: limits, ``limits.csv``, ``summary.json``, figures and ``report.md`` in one
directory, with the wall time of each stage. It takes the recording chunk by chunk
(:mod:`workspace_limits.io.chunks`: a bag spilled to disk by
:mod:`workspace_limits.io.spill`, or a recording in memory) and hands every chunk to
each stage in turn, so what it holds is a chunk and the stages' accumulators, not
the recording.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
import time
from typing import Any, Callable

from motion_cueing.model.params import MotionCueingParams
from workspace_limits.compute import (chunk_limits, LimitSettings, neutral_limits,
                                      TrajectoryLimits)
from workspace_limits.io.chunks import CHUNK_SAMPLES, ChunkSource, MARGIN_S, WholeSource
from workspace_limits.io.csv_files import LimitsCsvWriter
from workspace_limits.io.load import Recording
from workspace_limits.report.summary import SummaryRun, Thresholds


@dataclass(frozen=True)
class ReportOptions:
    """What to compute and write: limit settings, thresholds, figures on or off."""

    settings: LimitSettings
    thresholds: Thresholds
    figures: bool = True
    perception: bool = True  # the perception section when the recording has aircraft/imu
    animation_frames: int = 0  # > 0: animation.gif of at most this many frames (--animation)


def build_report(recording: Recording | ChunkSource, params: MotionCueingParams,
                 options: ReportOptions, out_dir: Path, *,
                 progress: Callable[[str], None] | None = None,
                 timings: dict[str, float] | None = None) -> dict[str, Any]:
    """Compute and write the report of ``recording`` into ``out_dir``; return the summary.

    ``recording``: a loaded :class:`Recording` or a :class:`ChunkSource` (a spilled
    bag). ``timings`` (if given) receives the wall time of each stage, s: read,
    limits, csv, summary, perception, figures, animation (with
    ``options.animation_frames``), report_md.
    """
    say = progress or (lambda _msg: None)
    times: dict[str, float] = {} if timings is None else timings
    for stage in ('read', 'limits', 'csv', 'summary'):
        times[stage] = 0.0
    out_dir.mkdir(parents=True, exist_ok=True)
    source = WholeSource(recording) if isinstance(recording, Recording) else recording
    info = source.info
    neutral = neutral_limits(params, options.settings)
    evaluation = SummaryRun(params, options.thresholds)
    # Every stage takes each chunk with the limits of its rows.
    feeds: dict[str, Callable[[Recording, TrajectoryLimits], None]] = {
        'summary': evaluation.add}
    section: Any = None
    if options.perception and 'imu' in info.signal_samples:
        from workspace_limits.report.perception import PerceptionSection

        section = PerceptionSection(info, params, out_dir, figures=options.figures,
                                    grid=source.perception_grid())
        times['perception'] = 0.0
        if section.active:
            feeds['perception'] = lambda chunk, _limits: section.add(chunk)
    figure_set: Any = None
    if options.figures:
        from workspace_limits.report.figures import FigureSet

        figure_set = FigureSet(
            info, neutral.neutral_lower, neutral.neutral_upper, options.settings,
            filter_tau_s=options.settings.filter_tau_s, stroke_m=params.platform.stroke_m,
            usable_stroke_m=params.platform.usable_stroke_m,
            near_limit_fraction=options.thresholds.near_limit_fraction,
            gravity_mps2=params.gravity_mps2)
        feeds['figures'] = figure_set.add
    frames: Any = None
    if options.animation_frames > 0:
        from workspace_limits.report.animation import AnimationFrames

        frames = AnimationFrames(info, neutral.neutral_lower, neutral.neutral_upper,
                                 max_frames=options.animation_frames)
        feeds['animation'] = frames.add
    for stage in feeds:
        times[stage] = 0.0
    csv_path = out_dir / 'limits.csv'
    csv_part = csv_path.with_name(csv_path.name + '.part')
    clock = time.perf_counter()
    with LimitsCsvWriter(csv_part) as csv:
        for chunk in source.chunks(CHUNK_SAMPLES, MARGIN_S):
            now = time.perf_counter()
            times['read'] += now - clock
            limits = chunk_limits(chunk.pose, params, options.settings, neutral)
            clock, now = now, time.perf_counter()
            times['limits'] += now - clock
            csv.write(chunk.time_s, chunk.pose, limits.lower, limits.upper)
            clock, now = now, time.perf_counter()
            times['csv'] += now - clock
            for stage, feed in feeds.items():
                feed(chunk, limits)
                clock, now = now, time.perf_counter()
                times[stage] += now - clock
            clock = now
    csv_part.replace(csv_path)
    say(f'limits of {info.samples_used} samples ({times["limits"]:.1f} s), limits.csv '
        f'({times["csv"]:.1f} s)')
    start = time.perf_counter()
    summary = evaluation.result(info, neutral.settings)
    times['summary'] += time.perf_counter() - start
    perception_figures: dict[str, str] = {}
    if section is not None:
        start = time.perf_counter()
        perception_figures = section.finish(summary)
        times['perception'] += time.perf_counter() - start
    figures: dict[str, str] = {}
    if options.figures:
        start = time.perf_counter()
        figures = figure_set.finish(out_dir)
        times['figures'] += time.perf_counter() - start
        say(f'{len(figures)} figures ({times["figures"]:.1f} s)')
    figures.update(perception_figures)
    if options.animation_frames > 0:
        start = time.perf_counter()
        figures.update(frames.finish(params, out_dir, findings=summary['findings']))
        times['animation'] += time.perf_counter() - start
        say(f'animation.gif ({times["animation"]:.1f} s)')
    summary['figures'] = figures
    summary['settings']['config'] = params.source
    summary['settings']['cueing_algorithm'] = params.cueing.algorithm  # of that file
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2, allow_nan=False)
                                          + '\n', encoding='utf-8')
    from workspace_limits.report.markdown import write_report_md

    start = time.perf_counter()
    write_report_md(out_dir / 'report.md', summary, figures)
    times['report_md'] = time.perf_counter() - start
    return summary
