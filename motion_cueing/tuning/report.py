# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Outputs of a tuning run: tuned.yaml, tuning.json, tuning.md and the figures."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from motion_cueing.tuning.search import OptimiseResult, overrides_for, TunedParameter

HEADER = ('# motion_cueing parameters proposed by motion_cueing_tune (see tuning.md).\n'
          '# A complete parameters file: nodes take it with --ros-args --params-file,\n'
          '# the offline tools with --config.\n')


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Nest dotted keys back into mappings (the inverse of ``params.flatten``)."""
    tree: dict[str, Any] = {}
    for key, value in flat.items():
        node = tree
        *parents, leaf = key.split('.')
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return tree


def parameters_yaml(flat: Mapping[str, Any]) -> str:
    """Return a complete ROS 2 parameters file (``/**: ros__parameters:``) for ``flat``."""
    import yaml

    doc = {'/**': {'ros__parameters': unflatten(flat)}}
    return HEADER + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None,
                                   width=100)


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        return _clean(value.item())
    return value


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.{digits}g}'
    return str(value)


def write_outputs(out: Path, *, spec: Sequence[TunedParameter], base_flat: Mapping[str, Any],
                  x_before: np.ndarray, result: OptimiseResult, names: Sequence[str],
                  holdout: Sequence[str], before: Sequence[dict[str, Any]],
                  after: Sequence[dict[str, Any]], settings: Any, algorithm: str, seed: int,
                  budget: int, workers: int, wall_s: float, inputs: Sequence[Any],
                  figures: bool = True, omct: bool = True, scheduler: str | None = None,
                  excited: Sequence[bool] | None = None) -> dict[str, Any]:
    """Write every output of a tuning run into ``out``; return the tuning.json content.

    ``scheduler``: the Dask scheduler the search ran on (None: local processes); the
    OMCT sheet runs there too. ``excited`` (one per spec parameter): whether any tuned
    scenario moves it (a parameter that is not was left at its start value); None: all
    were searched.
    """
    excited = [True] * len(spec) if excited is None else list(excited)
    tuned_flat = {**base_flat, **overrides_for(spec, result.x_best, base_flat)}
    (out / 'tuned.yaml').write_text(parameters_yaml(tuned_flat), encoding='utf-8')
    n_tuned = len(names)
    all_names = list(names) + list(holdout)
    summary: dict[str, Any] = {
        'objective_before': float(np.mean([s['objective'] for s in before[:n_tuned]])),
        'objective_after': float(np.mean([s['objective'] for s in after[:n_tuned]])),
        'holdout_objective_before': (float(np.mean([s['objective'] for s in before[n_tuned:]]))
                                     if holdout else None),
        'holdout_objective_after': (float(np.mean([s['objective'] for s in after[n_tuned:]]))
                                    if holdout else None),
        'algorithm': algorithm,
        'tuned_on': list(names),
        'holdout': list(holdout),
        'parameters': {p.name: {'before': float(b), 'after': float(a),
                                'lower': p.lower, 'upper': p.upper, 'excited': bool(e)}
                       for p, b, a, e in zip(spec, x_before, result.x_best, excited)},
        'scenarios': {n: {'role': 'tuned' if i < n_tuned else 'holdout',
                          'before': before[i], 'after': after[i]}
                      for i, n in enumerate(all_names)},
        'search': {'method': 'differential evolution (scipy.optimize), Latin hypercube '
                             'start with the starting parameters as one member',
                   'budget': budget, 'evaluations': result.evaluations,
                   'stopped': result.stopped, 'seed': seed, 'workers': workers,
                   'scheduler': scheduler,
                   'wall_s': wall_s,
                   'history': [[i, v, b] for i, v, b in result.history]},
        'settings': {'weights': list(settings.weights), 'margin_min': settings.margin_min,
                     'false_cue_weight': settings.false_cue_weight,
                     'tilt_perceived_weight': settings.tilt_perceived_weight},
        'figures': [],
    }
    if figures:
        from motion_cueing.tuning.figures import save_tuning_figures

        summary['figures'] = save_tuning_figures(out, summary, base_flat, tuned_flat,
                                                 inputs)
    if omct:
        from motion_cueing.tuning.figures import save_omct_sheet

        names, sheets = save_omct_sheet(out, base_flat, tuned_flat, algorithm, workers,
                                        scheduler=scheduler)
        summary['figures'] += names
        summary['omct'] = sheets
        (out / 'omct_tuned.json').write_text(json.dumps(_clean(sheets), indent=1) + '\n',
                                             encoding='utf-8')
    record = {k: v for k, v in summary.items() if k != 'omct'}  # omct_tuned.json has it
    (out / 'tuning.json').write_text(json.dumps(_clean(record), indent=2, allow_nan=False)
                                     + '\n', encoding='utf-8')
    (out / 'tuning.md').write_text(tuning_md(summary), encoding='utf-8')
    return summary


def tuning_md(summary: Mapping[str, Any]) -> str:
    """Return the human-readable tuning report (Markdown)."""
    lines = ['# Tuning report', '',
             f"Algorithm: {summary['algorithm']}. Tuned on: "
             f"{', '.join(summary['tuned_on'])}."
             + (f" Held out: {', '.join(summary['holdout'])}." if summary['holdout'] else ''),
             '',
             f"Objective (mean over the tuned scenarios, lower is better): "
             f"{summary['objective_before']:.4f} -> {summary['objective_after']:.4f}.",
             '']
    if summary['holdout']:
        lines += [f"Held-out scenarios: {summary['holdout_objective_before']:.4f} -> "
                  f"{summary['holdout_objective_after']:.4f}.", '']
    search = summary['search']
    lines += [f"Search: {search['evaluations']} of {search['budget']} evaluations "
              f"({search['stopped']}), seed {search['seed']}, {search['workers']} workers, "
              f"{search['wall_s']:.1f} s.", '',
              '## Parameters', '',
              '| parameter | before | after | bounds | searched |', '|---|---|---|---|---|']
    for name, p in summary['parameters'].items():
        lines.append(f"| `{name}` | {_fmt(p['before'])} | {_fmt(p['after'])} | "
                     f"[{_fmt(p['lower'])}, {_fmt(p['upper'])}] | "
                     + ('yes' if p.get('excited', True) else 'no: not excited') + ' |')
    idle = [name for name, p in summary['parameters'].items() if not p.get('excited', True)]
    if idle:
        lines += ['', 'Not excited by the tuned scenarios (moving it alone to a bound left '
                  'every tuned score unchanged: no input reaches its channel), so left at '
                  'the start value and unconstrained by this tuning: '
                  + ', '.join(f'`{n}`' for n in idle) + '.']
    lines += ['', '## Scenarios, before -> after', '',
              '| scenario | role | objective | feasible | perceived error | '
              'RMS f_x / f_y / f_z (m/s^2) | RMS p / q / r (rad/s) | false cue (time '
              'fraction) | tilt perceived (time fraction) | workspace margin | '
              'stroke use | tilt reached | reason |',
              '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for name, sc in summary['scenarios'].items():
        b, a = sc['before'], sc['after']

        def pair(key: str, b: Mapping[str, Any] = b, a: Mapping[str, Any] = a) -> str:
            return f'{_fmt(b.get(key))} -> {_fmt(a.get(key))}'

        def rms(keys: Sequence[str], s: Mapping[str, Any]) -> str:
            return ' / '.join(_fmt((s.get('rms_error') or {}).get(k), 3) for k in keys)

        lines.append(
            f"| {name} | {sc['role']} | {pair('objective')} | {pair('feasible')} | "
            f"{pair('perceived_error')} | {rms(('f_x', 'f_y', 'f_z'), b)} -> "
            f"{rms(('f_x', 'f_y', 'f_z'), a)} | {rms(('p', 'q', 'r'), b)} -> "
            f"{rms(('p', 'q', 'r'), a)} | {pair('false_cue_fraction')} | "
            f"{pair('tilt_perceived_fraction')} | {pair('workspace_margin')} | "
            f"{pair('stroke_use')} | {pair('tilt_reached')} | "
            f"{(a.get('reason') or b.get('reason') or '-')} |")
    if summary['figures']:
        lines += ['', '## Figures', '']
        lines += [f'![{f}]({f})' for f in summary['figures']]
    return '\n'.join(lines) + '\n'
