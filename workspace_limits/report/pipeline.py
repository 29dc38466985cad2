# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""One report, load -> compute -> plot (seed 3.4, Fig. 3.9 "find and plot limits").

:func:`build_report` is what the CLI runs for each input and what the benchmark
times: limits, ``limits.csv``, ``summary.json``, figures and ``report.md`` in one
directory, with the wall time of each stage.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
import time
from typing import Any, Callable

from motion_cueing.model.params import MotionCueingParams
from workspace_limits.compute import compute_limits, LimitSettings
from workspace_limits.io.csv_files import write_limits_csv
from workspace_limits.io.load import Recording
from workspace_limits.report.summary import evaluate, Thresholds


@dataclass(frozen=True)
class ReportOptions:
    """What to compute and write: limit settings, thresholds, figures on or off."""

    settings: LimitSettings
    thresholds: Thresholds
    figures: bool = True
    perception: bool = True  # the perception section when the recording has aircraft/imu
    animation_frames: int = 0  # > 0: animation.gif of at most this many frames (--animation)


def build_report(recording: Recording, params: MotionCueingParams, options: ReportOptions,
                 out_dir: Path, *, progress: Callable[[str], None] | None = None,
                 timings: dict[str, float] | None = None) -> dict[str, Any]:
    """Compute and write the report of ``recording`` into ``out_dir``; return the summary.

    ``timings`` (if given) receives the wall time of each stage, s: limits, csv,
    summary, figures, animation (with ``options.animation_frames``), report_md.
    """
    say = progress or (lambda _msg: None)
    times: dict[str, float] = {} if timings is None else timings
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    limits = compute_limits(recording, params, options.settings)
    times['limits'] = time.perf_counter() - start
    say(f'limits of {recording.samples_used} samples ({times["limits"]:.1f} s)')

    start = time.perf_counter()
    write_limits_csv(out_dir / 'limits.csv', recording.time_s, recording.pose,
                     limits.lower, limits.upper)
    times['csv'] = time.perf_counter() - start
    say(f'limits.csv written ({times["csv"]:.1f} s)')

    start = time.perf_counter()
    summary = evaluate(recording, limits, options.thresholds, params)
    times['summary'] = time.perf_counter() - start
    perception_figures: dict[str, str] = {}
    if options.perception:
        from workspace_limits.report.perception import add_perception

        start = time.perf_counter()
        perception_figures = add_perception(recording, params, out_dir, summary,
                                            figures=options.figures)
        times['perception'] = time.perf_counter() - start

    figures: dict[str, str] = {}
    if options.figures:
        from workspace_limits.report.figures import all_figures

        start = time.perf_counter()
        figures = all_figures(recording, limits, out_dir,
                              filter_tau_s=options.settings.filter_tau_s,
                              stroke_m=params.platform.stroke_m,
                              usable_stroke_m=params.platform.usable_stroke_m,
                              near_limit_fraction=options.thresholds.near_limit_fraction,
                              gravity_mps2=params.gravity_mps2)
        times['figures'] = time.perf_counter() - start
        say(f'{len(figures)} figures ({times["figures"]:.1f} s)')
    figures.update(perception_figures)
    if options.animation_frames > 0:
        from workspace_limits.report.animation import write_animation

        start = time.perf_counter()
        figures.update(write_animation(recording, limits, params, out_dir,
                                       findings=summary['findings'],
                                       max_frames=options.animation_frames))
        times['animation'] = time.perf_counter() - start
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
