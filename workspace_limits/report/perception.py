# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The report's perception section: what the airplane and the simulator pilot feel (4.1).

Called once by :func:`workspace_limits.report.pipeline.build_report` when the recording holds
``aircraft/imu`` besides the pose: computes both pilots' perceived signals
(:func:`motion_cueing.perception.vestibular.perceived_pair`), the per-channel metrics and the
perception findings (:mod:`workspace_limits.criteria.perception`), writes
``perception.csv`` and ``perception.png`` and adds ``perception`` and the findings to
the summary. :func:`markdown_lines` gives report.md its perception text.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.params import MotionCueingParams
from motion_cueing.perception.chunked import (ChunkedPerception, GridBasis,
                                              grid_basis_of_steps)
from motion_cueing.perception.vestibular import (CHANNELS, perceived_pair, PerceivedPair,
                                                 PerceptionError)
from workspace_limits.criteria.perception import (channel_metrics, comparison_of,
                                                  PERCEPTION_FINDING_KINDS, perception_findings,
                                                  PerceptionComparison)
from workspace_limits.criteria.perception_running import RunningComparison
from workspace_limits.io.chunks import RecordingInfo, WholeSource
from workspace_limits.io.load import Recording
from workspace_limits.report.figures import ENVELOPE_COLUMNS
from workspace_limits.running import Envelope

FloatArray = NDArray[np.float64]

CSV_COLUMNS = ('time_s',) + tuple(f'airplane_{c}' for c in CHANNELS) + tuple(
    f'simulator_{c}' for c in CHANNELS)
FIGURE_KEY = 'perception'
FIGURE_FILE = 'perception.png'
_CSV_BLOCK = 8192  # rows formatted per call


def _clean(value: Any) -> Any:
    """Return ``value`` JSON-ready: numpy scalars as Python numbers, NaN/inf as None."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(float(value)) else None
    return value


def compare(recording: Recording, params: MotionCueingParams
            ) -> tuple[PerceivedPair, PerceptionComparison, str] | None:
    """Return (pair, comparison, airplane source) of a recording, or None without imu.

    Raises :class:`~motion_cueing.perception.vestibular.PerceptionError` if the signals do not
    allow it (no overlap in time, too few samples).
    """
    imu = recording.signal('imu')
    if imu is None or recording.samples_used < 3:
        return None
    p = params.perception
    psf = recording.signal('pilot_specific_force')
    acc = recording.signal('angular_acceleration')
    if psf is not None and psf[0].size < 2:
        psf = None
    if acc is not None and acc[0].size < 2:
        acc = None
    tilt = recording.signal('tilt_rate')
    if tilt is not None and tilt[0].size < 2:
        tilt = None
    pair = perceived_pair(recording.time_s, recording.pose, imu[0], imu[1], p=p,
                          lever_arm_m=params.input.lever_arm_m,
                          gravity_mps2=params.gravity_mps2, pilot_specific_force=psf,
                          angular_acceleration=acc, tilt_rate=tilt)
    if psf is not None:
        source = 'aircraft/pilot_specific_force'
    else:
        source = ('eq. 2-9 from the cg along input.lever_arm_m + perception.head_position_m'
                  + (', aircraft/angular_acceleration' if acc is not None
                     else ', angular acceleration differentiated from the rates'))
    cmp = comparison_of(pair, p)
    return pair, cmp, source


def write_perception_csv(path: Path, pair: PerceivedPair) -> Path:
    """Write ``perception.csv`` (columns :data:`CSV_COLUMNS`) and return its path."""
    with path.open('w', encoding='utf-8') as stream:
        stream.write(','.join(CSV_COLUMNS) + '\n')
        _write_rows(stream, pair.time_s, pair.airplane, pair.simulator)
    return path


def _write_rows(stream: TextIO, t: FloatArray, airplane: FloatArray, simulator: FloatArray
                ) -> None:
    """Write rows of ``perception.csv``: the text of ``np.savetxt(fmt='%.10g')``."""
    # Formatted a block of rows per call (np.savetxt formats row by row in Python:
    # seconds for an hour).
    n = t.size
    row = ','.join(['%.10g'] * len(CSV_COLUMNS)) + '\n'
    for start in range(0, n, _CSV_BLOCK):
        stop = min(start + _CSV_BLOCK, n)
        block = np.concatenate([t[start:stop, None], airplane[start:stop],
                                simulator[start:stop]], axis=1)
        stream.write((row * (stop - start)) % tuple(block.ravel().tolist()))


def _settings(p: Any) -> dict[str, Any]:
    """Return the perception settings the summary records."""
    return {
        'head_position_m': p.head_position_m.tolist(),
        'otolith_gain': p.otolith_gain.tolist(),
        'otolith_tau_a_s': p.otolith_tau_a_s.tolist(),
        'otolith_tau_l_s': p.otolith_tau_l_s.tolist(),
        'otolith_tau_s_s': p.otolith_tau_s_s.tolist(),
        'canal_tau_l_s': p.canal_tau_l_s.tolist(),
        'canal_tau_s_s': p.canal_tau_s_s.tolist(),
        'canal_tau_a_s': p.canal_tau_a_s.tolist(),
        'differentiation_window_s': p.differentiation_window_s,
        'differentiation_polyorder': p.differentiation_polyorder,
        'lag_search_s': p.lag_search_s, 'cue_lag_max_s': p.cue_lag_max_s,
        'cue_lag_min_correlation': p.cue_lag_min_correlation,
        'min_duration_s': p.min_duration_s,
    }


class PerceptionSection:
    """The perception section fed chunk by chunk: :meth:`add` each chunk, then :meth:`finish`.

    What :func:`add_perception` adds and writes, in memory that does not grow with the
    recording: the perceived rows of each chunk
    (:class:`~motion_cueing.perception.chunked.ChunkedPerception`) go to
    ``perception.csv`` as they come (written as ``perception.csv.partial``, renamed
    by :meth:`finish`), into the running metrics and findings
    (:class:`~workspace_limits.criteria.perception_running.RunningComparison`) and into
    a min/max envelope for ``perception.png``. ``grid``: the perception grid
    (:func:`~motion_cueing.perception.chunked.grid_basis` of the pose and aircraft
    times, or the PerceptionError it raised); None: from ``info``'s pose steps, exact
    when the aircraft signals cover every pose or the steps are even (otherwise the
    section is skipped with a message saying so).
    """

    def __init__(self, info: RecordingInfo, params: MotionCueingParams, out_dir: Path, *,
                 figures: bool = True, grid: GridBasis | PerceptionError | None = None
                 ) -> None:
        """Prepare for ``info``'s chunks; nothing is written before the first rows."""
        self.info = info
        self.params = params
        self.out_dir = Path(out_dir)
        self.figures = figures
        counts = info.signal_samples
        self.active = 'imu' in counts and info.samples_used >= 3
        self.use_force = counts.get('pilot_specific_force', 0) >= 2
        self.use_acc = counts.get('angular_acceleration', 0) >= 2
        self.use_tilt = counts.get('tilt_rate', 0) >= 2
        self.error: PerceptionError | None = grid if isinstance(grid, PerceptionError) else None
        if grid is None or isinstance(grid, PerceptionError):
            grid = grid_basis_of_steps(info.first_time_s, info.last_time_s, info.median_dt_s,
                                       info.min_dt_s, info.max_dt_s)
        self.perception = ChunkedPerception(
            params.perception, gravity_mps2=params.gravity_mps2,
            lever_arm_m=params.input.lever_arm_m, basis=grid, pilot_force=self.use_force,
            angular_acceleration=self.use_acc and not self.use_force, tilt=self.use_tilt)
        self.comparison: RunningComparison | None = None
        self.envelope = Envelope(12, columns=ENVELOPE_COLUMNS)
        self._csv: TextIO | None = None
        self.csv_path = self.out_dir / 'perception.csv'
        self._partial = self.out_dir / 'perception.csv.partial'
        self.samples = 0

    def add(self, chunk: Recording) -> None:
        """Feed the next chunk (pose rows and the signals cut around them)."""
        if not self.active or self.error is not None:
            return
        for block in self.perception.add(chunk.time_s, chunk.pose, chunk.signals, chunk.span_s):
            self._consume(block)

    def _consume(self, block: tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]
                 ) -> None:
        t, air, sim, tilt = block
        if t.size == 0:
            return
        if self.comparison is None:
            assert self.perception.dt is not None
            self.comparison = RunningComparison(self.params.perception,
                                                self.params.gravity_mps2,
                                                self.perception.dt, tilt is not None)
            self._csv = self._partial.open('w', encoding='utf-8')
            self._csv.write(','.join(CSV_COLUMNS) + '\n')
        self.comparison.add(t, air, sim, tilt)
        assert self._csv is not None
        _write_rows(self._csv, t, air, sim)
        rest = self.comparison.rest
        self.envelope.add(t, np.concatenate([air - rest, sim - rest], axis=1))
        self.samples += t.size

    def _discard(self) -> None:
        if self._csv is not None:
            self._csv.close()
            self._csv = None
        self._partial.unlink(missing_ok=True)

    def finish(self, summary: dict[str, Any]) -> dict[str, str]:
        """Add the section to ``summary`` as :func:`add_perception` does; return the figures."""
        if not self.active:
            return {}
        try:
            if self.error is not None:
                raise self.error
            for block in self.perception.finish():
                self._consume(block)
        except PerceptionError as exc:
            self._discard()
            summary['perception_skipped'] = str(exc)
            return {}
        assert self.comparison is not None and self._csv is not None
        self._csv.close()
        self._csv = None
        self._partial.replace(self.csv_path)
        rc = self.comparison
        metrics = rc.metrics()
        findings = rc.findings(metrics)
        p = self.params.perception
        section: dict[str, Any] = {}
        section['samples'] = int(self.samples)
        section['rate_hz'] = 1.0 / rc.dt if rc.dt > 0.0 else None
        section['resampled'] = self.perception.basis.resampled
        section['airplane_source'] = _airplane_source(self.use_force, self.use_acc)
        section['simulator_source'] = self.info.source
        section['tilt_source'] = 'motion/diagnostics/tilt_rate' if rc.tilt else None
        section['settings'] = _settings(p)
        _add_to_summary(summary, metrics, findings, section)
        written: dict[str, str] = {}
        if self.figures:
            from workspace_limits.report.perception_figures import plot_perception_series

            te, both = self.envelope.result()
            plot_perception_series(te, both[:, 0:6], both[:, 6:12], rc.threshold, rc.dt,
                                   findings, self.out_dir / FIGURE_FILE,
                                   title=f'{self.info.name}: perceived by the airplane and '
                                   'the simulator pilot')
            written[FIGURE_KEY] = FIGURE_FILE
        return written


def _airplane_source(pilot_force: bool, angular_acceleration: bool) -> str:
    if pilot_force:
        return 'aircraft/pilot_specific_force'
    return ('eq. 2-9 from the cg along input.lever_arm_m + perception.head_position_m'
            + (', aircraft/angular_acceleration' if angular_acceleration
               else ', angular acceleration differentiated from the rates'))


def _add_to_summary(summary: dict[str, Any], metrics: dict[str, dict[str, Any]],
                    findings: list[dict[str, Any]], section: dict[str, Any]) -> None:
    section['finding_counts'] = {kind: sum(1 for f in findings if f['kind'] == kind)
                                 for kind in PERCEPTION_FINDING_KINDS}
    # 'perception' holds exactly one entry per channel; the rest goes beside it.
    summary['perception'] = _clean({name: metrics[name] for name in CHANNELS})
    summary['perception_details'] = _clean(section)
    summary.setdefault('findings', []).extend(_clean(findings))
    summary.setdefault('finding_counts', {}).update(section['finding_counts'])


def perception_grid(recording: Recording) -> GridBasis | PerceptionError | None:
    """Return the perception grid of a whole recording (or its error); None without imu."""
    grid: GridBasis | PerceptionError | None = WholeSource(recording).perception_grid()
    return grid


def add_perception(recording: Recording, params: MotionCueingParams, out_dir: Path,
                   summary: dict[str, Any], *, figures: bool = True) -> dict[str, str]:
    """Add the perception section to ``summary`` and write its files into ``out_dir``.

    Adds ``summary['perception']`` (the metrics, one entry per channel),
    ``summary['perception_details']`` (samples, sources, settings, finding counts) and
    the perception findings to ``summary['findings']`` / ``['finding_counts']``. Returns
    the figures written ({key: file name}). Without ``aircraft/imu`` nothing is added.
    The whole recording through :class:`PerceptionSection`, chunk by chunk.
    """
    source = WholeSource(recording)
    section = PerceptionSection(source.info, params, out_dir, figures=figures,
                                grid=perception_grid(recording))
    if section.active:
        for chunk in source.chunks():
            section.add(chunk)
    return section.finish(summary)


def add_perception_whole(recording: Recording, params: MotionCueingParams, out_dir: Path,
                         summary: dict[str, Any], *, figures: bool = True) -> dict[str, str]:
    """Return :func:`add_perception` computed on the whole arrays at once (the reference).

    :func:`compare`, :func:`channel_metrics`, :func:`perception_findings` and
    :func:`plot_perception` over the whole recording: what the chunked section is
    tested against.
    """
    try:
        found = compare(recording, params)
    except PerceptionError as exc:
        summary['perception_skipped'] = str(exc)
        return {}
    if found is None:
        return {}
    pair, cmp, source = found
    metrics = channel_metrics(cmp)
    findings = perception_findings(cmp, metrics)
    write_perception_csv(out_dir / 'perception.csv', pair)
    section: dict[str, Any] = {}
    section['samples'] = int(pair.time_s.size)
    section['rate_hz'] = 1.0 / cmp.dt_s if cmp.dt_s > 0.0 else None
    section['resampled'] = pair.resampled
    section['airplane_source'] = source
    section['simulator_source'] = recording.source
    section['tilt_source'] = ('motion/diagnostics/tilt_rate' if pair.simulator_tilt is not None
                              else None)
    section['settings'] = _settings(params.perception)
    _add_to_summary(summary, metrics, findings, section)
    written: dict[str, str] = {}
    if figures:
        from workspace_limits.report.perception_figures import plot_perception

        plot_perception(cmp, findings, out_dir / FIGURE_FILE,
                        title=f'{recording.name}: perceived by the airplane and the '
                        'simulator pilot')
        written[FIGURE_KEY] = FIGURE_FILE
    return written


def _num(value: Any, digits: int = 3) -> str:
    if value is None:
        return 'n/a'
    if abs(value) < 1e-12:  # rounding noise of a channel that did not move
        return '0'
    return f'{value:.{digits}g}'


def markdown_lines(summary: dict[str, Any]) -> list[str]:
    """Return report.md's perception section (empty without one)."""
    per_channel = summary.get('perception')
    sec = summary.get('perception_details')
    if not per_channel or not sec:
        return []
    lines = ['', '## Perception (airplane pilot against simulator pilot)', '',
             f'Vestibular models (otoliths, semicircular canals; docs/perception.md) applied '
             f'to the airplane pilot ({sec["airplane_source"]}) and to the simulator pilot '
             f'(specific force and rotation at the head, from `{sec["simulator_source"]}`), '
             f'{sec["samples"]} samples at {_num(sec["rate_hz"], 4)} Hz'
             + (' (poses resampled onto a uniform grid)' if sec['resampled'] else '')
             + '. Difference = simulator - airplane; lag > 0: the simulator is late. '
             'Findings of kinds ' + ', '.join(f'`{k}`' for k in PERCEPTION_FINDING_KINDS)
             + ' are in the findings table above; values per sample in `perception.csv`. '
             + ('A felt rotation is `tilt_perceived` when the tilt coordination '
                f'(`{sec["tilt_source"]}`) explains it.' if sec.get('tilt_source') else
                'The recording has no tilt rate (`motion/diagnostics/tilt_rate`): a felt '
                'rotation the airplane pilot does not feel is a `spurious_cue`, never '
                '`tilt_perceived`.'),
             '', '| channel | unit | threshold | RMS difference | peak difference (t) | '
             'correlation | lag [s] | time over threshold | airplane peak | simulator peak |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for name in CHANNELS:
        m = per_channel[name]
        frac = m['fraction_over_threshold']
        lines.append(
            f'| {name} | {m["unit"]} | {_num(m["threshold"])} | {_num(m["rms_error"])} | '
            f'{_num(m["peak_error"])} ({_num(m["peak_error_t_s"], 4)} s) | '
            f'{_num(m["correlation"])} | {_num(m["lag_s"])} | '
            + (f'{frac:.1%}' if frac is not None else 'n/a')
            + f' | {_num(m["airplane_peak"])} | {_num(m["simulator_peak"])} |')
    return lines
