# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Write ``report.md``: one readable page of an evaluation (seed 4.1).

The seed asks that an evaluation record the airplane motion, the pilot's
sensation, the simulator motion and the platform positions together with the
workspace limits. This page gathers what the report computed: the input and its
duration, the settings, the findings, the per-DOF figures and the figures, so it
can be attached to a qualification record as it is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from workspace_limits.io.timeline import timeline_warning

FIGURE_CAPTIONS = {
    'trajectory_limits': ('Platform trajectory and dynamic workspace limits',
                          'Each DOF (black) between its lower (blue) and upper (red) limit, '
                          'the limits low-pass filtered for display, the unfiltered ones '
                          'faint; dashed green: the coordinated-tilt target. A trace that '
                          'meets a limit has no workspace left in that direction; a tilt '
                          'below its target with the limit beyond it is a fault, not the '
                          'workspace (seed Figs. 3.13, 3.18). For a single pose: the range '
                          'of each DOF around the pose beside the neutral range '
                          '(seed Figs. 3.6 .. 3.8).'),
    'workspace_use': ('Workspace use',
                      'Top: range available to each DOF, in % of its range at the neutral '
                      'pose (the other DOF take the rest, seed case 1A; above 100 % they have '
                      'moved the platform to where this DOF has more room). Bottom: headroom '
                      'to the nearer limit; below the dashed line the DOF is near a limit.'),
    'command_vs_achieved': ('Commanded and achieved pose',
                            'Dashed: pose commanded by the cueing; solid: pose solved from '
                            'the actuator feedback. A gap or delay is a tracking problem.'),
    'actuator_extensions': ('Actuator extensions',
                            'Each actuator against the physical, the usable and the '
                            'limits\' stroke. Commands held at a lower bound than these '
                            'point to a stroke limiting or calibration fault (seed case 1B).'),
    'perception': ('What the pilots feel',
                   'Per channel the airplane pilot\'s (blue) and the simulator pilot\'s '
                   '(orange) perceived change from the 1 g rest after the vestibular models, '
                   'the band below the perception threshold (grey: not felt) and the '
                   'perception findings shaded (docs/perception.md).'),
    'animation': ('The platform over the recording',
                  'The scene of the live 3D view (docs/view.md) at evenly spaced samples: '
                  'legs green at mid-stroke to red at the usable stroke, the commanded '
                  'platform as a ghost, a bar per DOF (grey: its range at the neutral pose; '
                  'colour: the range reachable at that sample, red when little room is '
                  'left; white: its value) and the findings active at that time.'),
    'animation_still': ('The moment of the largest stroke use',
                        'The frame of the animation in which a leg is closest to its '
                        'usable stroke.'),
    'inputs': ('Inputs and platform acceleration',
               'Specific force of the aircraft, after scaling and limiting (dashed), and '
               'the washout filter\'s platform acceleration (seed Fig. 3.12); on the z '
               'panel the specific force is shown as f_z + g, its deviation from level '
               'flight.'),
}


def _num(value: Any, digits: int = 4) -> str:
    if value is None:
        return 'n/a'
    if isinstance(value, float):
        if abs(value) < 1e-12:  # rounding noise of a DOF that did not move
            return '0'
        return f'{value:.{digits}g}'
    return str(value)


def _span(finding: dict[str, Any]) -> str:
    start, end = finding.get('t_s'), finding.get('t_end_s')
    if end is None or start is None or end == start:
        return _num(start)
    return f'{_num(start)} .. {_num(end)}'


def render(summary: dict[str, Any], figures: dict[str, str]) -> str:
    """Return the markdown text of the report."""
    inp = summary['input']
    st = summary['settings']
    lines = [f'# Workspace-limit report: {inp["name"]}', '']
    lines += [f'- Input: `{inp["name"]}` ({inp["kind"]}), poses from `{inp["source"]}`',
              f'- Duration: {_num(summary["duration_s"])} s, '
              f'{summary["samples_used"]} samples used of {summary["samples_total"]} '
              f'({summary["samples_skipped"]} skipped: '
              + ', '.join(f'{k} {v}' for k, v in summary['skipped_by_reason'].items())
              + f'; {summary["samples_outside_stroke"]} outside the stroke)',
              f'- Sample rate: {_num(summary["rate_hz"])} Hz',
              *([f'- **Time line warning**: {warning}']
                if (warning := timeline_warning(summary.get('timeline') or {})) else []),
              f'- Limits: method `{st["method"]}`, half stroke {st["stroke_m"]} m'
              + (f', step {st["step"]}' if st['method'] == 'steepest_descent' else '')
              + f'; display filter time constant {st["filter_tau_s"]} s',
              '- Thresholds: ' + ', '.join(f'{k} = {v}' for k, v in st['thresholds'].items()),
              f'- Cueing algorithm (parameters file): `{st.get("cueing_algorithm", "adaptive")}`',
              '']
    if inp.get('signals'):
        lines += ['- Signals recorded besides the pose: '
                  + ', '.join(f'`{s}`' for s in inp['signals']), '']
    findings = summary['findings']
    not_evaluated = summary.get('not_evaluated', [])
    lines += ['## Findings', '']
    if findings:
        lines += ['| kind | DOF | t [s] | finding |', '|---|---|---|---|']
        for f in findings:
            lines.append(f'| {f["kind"]} | {f["dof"] or "-"} | {_span(f)} | '
                         f'{f["message"]} |')
    else:
        done = summary.get('criteria_evaluated', [])
        lines.append('None: the evaluated criteria (' + ', '.join(done) + ') found nothing '
                     'beyond their thresholds.')
    if not_evaluated:
        lines += ['', '**Not evaluated** (the input lacks what they need):', '']
        for n in not_evaluated:
            lines.append(f'- {n["criterion"]} ({", ".join(n["kinds"])}): {n["reason"]}')
    lines += ['', '## Per DOF', '',
              '| DOF | unit | range used | limits at the neutral pose | min headroom lower (t) '
              '| min headroom upper (t) | time near a limit | smallest available range '
              '(of neutral, t) |',
              '|---|---|---|---|---|---|---|---|']
    for name, d in summary['dofs'].items():
        used = d['range_used']
        lines.append(
            f'| {name} | {d["unit"]} | {_num(used[0])} .. {_num(used[1])} | '
            f'{_num(d["neutral_lower"])} .. {_num(d["neutral_upper"])} | '
            f'{_num(d["min_headroom_lower"])} ({_num(d["min_headroom_lower_t_s"])} s) | '
            f'{_num(d["min_headroom_upper"])} ({_num(d["min_headroom_upper_t_s"])} s) | '
            + (f'{d["fraction_of_time_near_limit"]:.1%}'
               if d['fraction_of_time_near_limit'] is not None else 'n/a')
            + ' | '
            + (f'{_num(d["min_available_range"])} ({d["min_available_range_relative"]:.0%}, '
               f'{_num(d["min_available_range_t_s"])} s)'
               if d['min_available_range'] is not None else 'n/a')
            + ' |')
    tracked = {n: d['tracking'] for n, d in summary['dofs'].items() if 'tracking' in d}
    if tracked:
        lines += ['', '## Tracking (achieved against commanded)', '',
                  '| DOF | unit | commanded peak | achieved peak | ratio | lag [s] | RMS error |',
                  '|---|---|---|---|---|---|---|']
        for name, tr in tracked.items():
            unit = summary['dofs'][name]['unit']
            lines.append(f'| {name} | {unit} | {_num(tr["command_peak"])} '
                         f'| {_num(tr["achieved_peak"])} '
                         f'| {_num(tr["peak_ratio"], 3)} | {_num(tr["lag_s"], 3)} '
                         f'| {_num(tr["rms_error"])} |')
    from workspace_limits.report.perception import markdown_lines

    lines += markdown_lines(summary)
    lines += ['', '## Figures', '']
    for key, name in figures.items():
        title, caption = FIGURE_CAPTIONS.get(key, (key, ''))
        if name.endswith('.mp4'):  # a video is linked, not shown
            lines += [f'The same as a video: [{name}]({name}).', '']
            continue
        lines += [f'### {title}', '', f'![{title}]({name})', '', caption, '']
    lines += ['Files: `limits.csv` (unfiltered limits of every sample), `summary.json` '
              '(these figures as data). Keys and thresholds: docs/report.md.', '']
    return '\n'.join(lines)


def write_report_md(path: Path, summary: dict[str, Any], figures: dict[str, str]) -> Path:
    """Write ``report.md`` at ``path``; return it."""
    path.write_text(render(summary, figures), encoding='utf-8')
    return path
