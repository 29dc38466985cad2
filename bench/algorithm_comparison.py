# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The three cueing algorithms compared on inputs the MPC was not designed on (issue 23).

``python -m bench.algorithm_comparison --out DIR [--budget N] [--workers N]
[--figure-scenario NAME] [--scenarios LIST] [--no-tuning] [--no-recorded]
[--variants] [--tables-only]`` (``make compare``) writes

- DIR/comparison.json and DIR/comparison.md: per scenario and algorithm (adaptive,
  classical, mpc), each with the packaged defaults and after tuning: the perceived
  error in threshold units (the tuner's metric: mean over the six channels of the RMS
  difference of the perceived signals over the threshold), the objective, the
  workspace margin, clamped samples, the largest true actuator extension of the
  commands and of the achieved pose against the usable stroke, the MPC's solver
  failures and fallbacks; and per scenario whether the MPC met the goal (perceived
  error >= 10 % below both filters', never clamped, never beyond the usable stroke);
- DIR/tune_<algorithm>/: ``motion_cueing_tune`` of each algorithm on the design
  scenarios (1A, b737_takeoff) with the same budget and seed (its default parameter
  spec, no OMCT, no figures);
- with ``--variants``: the MPC's design variants (held or decaying input, reference
  scale, horizon, blocks, weights, model terms) on the design scenarios;
- DIR/comparison_perceived.png and DIR/comparison_workspace.png: one held-out
  maneuver (``--figure-scenario``), the three algorithms' perceived signals against
  the airplane pilot's, and their workspace use.

Scenarios: the design ones (case 1A, the 737 take-off; reported, not counted), the
other eight JSBSim 737 maneuvers, and one recorded input (unless ``--no-recorded``): a
rosbag2 that ``motion_cueing_sim`` records of a severe-turbulence cruise (a scenario
file written here, another seed and severity than the packaged maneuver) at 60 Hz,
read back as ``cueing_node`` takes it. The MPC runs with ``mpc.time_budget_s`` 0 (the
packaged value): no wall-clock limit, so the tables do not depend on the machine's load.
Minutes to an hour on two shared cores: not part of ``make test``.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time
from typing import Any, Sequence

import numpy as np

ALGORITHMS = ('adaptive', 'classical', 'mpc')
DESIGN = ('1A', 'b737_takeoff')
HELD_OUT = ('b737_v1_cut', 'b737_go_around', 'b737_steady_turn', 'b737_turbulence',
            'b737_config_change', 'b737_cruise_doublets', 'b737_landing',
            'b737_rejected_takeoff')
RECORDED_RATE_HZ = 60.0
GOAL_FRACTION = 0.9  # the MPC's perceived error at most 90 % of the better filter's
SETTINGS = ('default', 'tuned')
#: Design variants of the MPC (``--variants``), flown on the design scenarios.
VARIANTS = {
    'packaged': {},
    'specific force held (force_decay_s .inf)': {'mpc.force_decay_s': math.inf},
    'rates held (rate_decay_s .inf)': {'mpc.rate_decay_s': math.inf},
    'reference scaled 0.5 (the filters\' scale)': {'mpc.reference_scale': 0.5},
    'horizon 3 s': {'mpc.horizon_s': 3.0},
    'horizon 1.5 s': {'mpc.horizon_s': 1.5},
    '8 blocks': {'mpc.blocks': 8},
    'uniform perceived weights': {'mpc.perceived_weight': [1.0] * 6},
    'no nonlinear correction': {'mpc.nonlinear_correction': False},
    'no actuator lag in the model': {'mpc.actuator_lag': False},
}

_RECORDED_SCENARIO = """\
# Written by bench/algorithm_comparison.py: a cruise in severe turbulence (another seed
# and severity than the packaged b737_turbulence), recorded through motion_cueing_sim.
description: cruise at 10 000 ft, 250 kt in severe turbulence (MIL-F-8785C Dryden, seed 7)
duration_s: 60.0
initial:
  on_ground: false
  altitude_agl_ft: 10000.0
  airspeed_kt: 250.0
  heading_deg: 90.0
  gear_down: false
  trim: full
turbulence:
  model: dryden
  windspeed_20ft_kt: 45.0
  severity_index: 5
  seed: 7
schedule:
  - at_s: 0.0
    label: attitude, heading and speed held
    hold: {pitch_deg: current, wings_level: true, heading_deg: 90.0, airspeed_kt: 250.0}
"""


def record_input(out: Path) -> Path:
    """Record the turbulence scenario through the simulator at 60 Hz; return the bag."""
    from domain_coordinator import domain_id

    bag = out / 'recorded_severe_turbulence_60hz'
    if (bag / 'metadata.yaml').is_file():
        return bag
    scenario = out / 'severe_turbulence.yaml'
    scenario.write_text(_RECORDED_SCENARIO)
    params = out / 'rate_60hz.yaml'
    params.write_text(f'/**:\n  ros__parameters:\n    rate_hz: {RECORDED_RATE_HZ}\n')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    for _attempt in range(2):  # a loaded machine can make the simulator miss an answer
        shutil.rmtree(bag, ignore_errors=True)
        with domain_id() as did:
            env['ROS_DOMAIN_ID'] = str(did)
            proc = subprocess.run([sys.executable, '-m', 'motion_cueing.nodes.sim',
                                   '--scenario-file', str(scenario), '--params-file',
                                   str(params), '--out', str(bag)],
                                  env=env, capture_output=True, text=True)
        if proc.returncode == 0:
            return bag
        # say why (the simulator names what it was still waiting for)
        print(f'recording attempt {_attempt + 1} failed: {proc.stderr.strip()[-300:]}',
              flush=True)
    shutil.rmtree(bag, ignore_errors=True)
    raise RuntimeError(f'motion_cueing_sim failed: {proc.stderr.strip()[-300:]}')


def scenario_inputs(names: Sequence[str], recorded: Path | None) -> dict[str, Any]:
    """Return {name: ScenarioInput} of the scenarios compared (and the recorded one)."""
    from motion_cueing.model.params import params_from_flat
    from motion_cueing.tuning.objective import scenario_input

    params = params_from_flat({})
    out = {n: scenario_input(n, params) for n in names}
    if recorded is not None:
        rec = scenario_input(str(recorded), params_from_flat({'rate_hz': RECORDED_RATE_HZ}))
        out[rec.name] = rec
    return out


def tune(algorithm: str, out: Path, budget: int, workers: int) -> dict[str, Any]:
    """Run ``motion_cueing_tune`` of one algorithm on the design scenarios."""
    from motion_cueing.model.params import read_ros_parameters_yaml

    tune_dir = out / f'tune_{algorithm}'
    if not (tune_dir / 'tuned.yaml').is_file():
        start = time.monotonic()
        proc = subprocess.run([sys.executable, '-m', 'motion_cueing.tuning.cli',
                               '--scenarios', ','.join(DESIGN), '--algorithm', algorithm,
                               '--budget', str(budget), '--workers', str(workers),
                               '--seed', '0', '--no-figures', '--no-omct',
                               '--out', str(tune_dir)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f'motion_cueing_tune --algorithm {algorithm} failed: '
                               f'{proc.stderr.strip()[-400:]}')
        (tune_dir / 'wall_s.txt').write_text(f'{time.monotonic() - start:.1f}\n')
    summary = json.loads((tune_dir / 'tuning.json').read_text())
    return {'overrides': read_ros_parameters_yaml(tune_dir / 'tuned.yaml'),
            'objective_before': summary.get('objective_before'),
            'objective_after': summary.get('objective_after'),
            'evaluations': summary['search']['evaluations'],
            'parameters': {k: v['after'] for k, v in summary['parameters'].items()},
            'wall_s': float((tune_dir / 'wall_s.txt').read_text())}


def evaluate(job: tuple[str, str, str, dict[str, Any], Any]) -> dict[str, Any]:
    """Fly one scenario with one algorithm and parameter set; return its figures."""
    from motion_cueing.model.kinematics import actuator_extensions
    from motion_cueing.model.params import params_from_flat
    from motion_cueing.tuning.objective import (ObjectiveSettings, run_scenario,
                                                score_result)

    name, algorithm, setting, overrides, scenario = job
    params = params_from_flat({**overrides, 'cueing.algorithm': algorithm})
    start = time.process_time()
    result = run_scenario(params, scenario)
    run_cpu_s = time.process_time() - start
    score = score_result(result, scenario, params, ObjectiveSettings()).as_dict()
    thr = np.concatenate([params.perception.specific_force_threshold_mps2,
                          params.perception.rate_threshold_radps])
    usable = params.platform.usable_stroke_m
    ext_cmd = float(np.max(np.abs(actuator_extensions(result.pose_command, params.platform))))
    ext_fb = float(np.max(np.abs(result.extensions_feedback)))
    diag = result.cueing_diagnostics
    return {'scenario': name, 'algorithm': algorithm, 'setting': setting,
            'perceived_error': score['perceived_error'], 'objective': score['objective'],
            'feasible': score['feasible'], 'reason': score['reason'],
            'rms_error_threshold_units': {c: (None if v is None else v / t) for (c, v), t
                                          in zip(score['rms_error'].items(), thr)},
            'false_cue_fraction': score['false_cue_fraction'],
            'tilt_perceived_fraction': score['tilt_perceived_fraction'],
            'workspace_margin': score['workspace_margin'],
            'clamped_samples': score['clamped_samples'],
            'max_extension_command_m': ext_cmd, 'max_extension_achieved_m': ext_fb,
            'usable_stroke_m': usable, 'beyond_usable_stroke': max(ext_cmd, ext_fb) > usable,
            'mpc_failures': diag.get('mpc_failures'), 'mpc_fallbacks': diag.get('mpc_fallbacks'),
            'mpc_mode_at_end': diag.get('mpc_mode'), 'run_cpu_s': run_cpu_s,
            'samples': int(result.time_s.size)}


def goals(rows: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """Return, per setting, the MPC against the better filter on this scenario."""
    out = {}
    for setting in SETTINGS:
        r = {a: rows[a].get(setting) for a in ALGORITHMS}
        if any(v is None for v in r.values()):
            continue
        best = min(r['adaptive']['perceived_error'], r['classical']['perceived_error'])
        mpc = r['mpc']
        out[setting] = {
            'vs_adaptive': mpc['perceived_error'] / r['adaptive']['perceived_error'] - 1.0,
            'vs_classical': mpc['perceived_error'] / r['classical']['perceived_error'] - 1.0,
            'error_goal_met': mpc['perceived_error'] <= GOAL_FRACTION * best,
            'never_clamped': mpc['clamped_samples'] == 0,
            'within_usable_stroke': not mpc['beyond_usable_stroke'],
        }
        out[setting]['goal_met'] = all(out[setting][k] for k in (
            'error_goal_met', 'never_clamped', 'within_usable_stroke'))
    return out


def _margin(value: float | None) -> str:
    """Format a workspace margin; None is a non-finite one (a pose with no limits)."""
    return '-inf' if value is None else f'{value:.3f}'


def markdown(report: dict[str, Any]) -> str:
    """Return the tables of ``report`` as markdown."""
    lines = ['# Adaptive, classical and MPC cueing compared', '',
             f'Command: `{report["command"]}`; load average (1 min) '
             f'{report["load_average_start"]} -> {report["load_average_end"]}; '
             f'{report["wall_s"]:.0f} s. Perceived error: mean over f_x, f_y, f_z, p, q, r '
             'of the RMS difference of the perceived signals in threshold units '
             '(`motion_cueing_tune`\'s metric). Goal: MPC <= 0.9 x the better filter, '
             'never clamped, never beyond the usable stroke.', '']
    for setting in SETTINGS:
        lines += [f'## {setting.capitalize()} parameters', '',
                  '| scenario | adaptive | classical | mpc | mpc vs adaptive / classical | '
                  'margin a / c / m | clamped a / c / m | max ext. mpc (usable) | '
                  'mpc failures | goal |', '|---|---|---|---|---|---|---|---|---|---|']
        for name, sc in report['scenarios'].items():
            r = {a: sc['results'][a].get(setting) for a in ALGORITHMS}
            if any(v is None for v in r.values()):
                continue
            g = sc['goals'].get(setting, {})
            tag = ' (design)' if sc['design'] else ''

            def err(x: dict[str, Any]) -> str:
                return f'{x["perceived_error"]:.3f}' + ('' if x['feasible'] else ' (inf.)')
            lines.append(
                f'| {name}{tag} | {err(r["adaptive"])} | {err(r["classical"])} | '
                f'{err(r["mpc"])} | {g["vs_adaptive"]:+.1%} / {g["vs_classical"]:+.1%} | '
                + ' / '.join(_margin(r[a]['workspace_margin']) for a in ALGORITHMS) + ' | '
                + ' / '.join(str(r[a]['clamped_samples']) for a in ALGORITHMS) + ' | '
                f'{r["mpc"]["max_extension_command_m"]:.4f} ({r["mpc"]["usable_stroke_m"]}) | '
                f'{r["mpc"]["mpc_failures"]} | {"met" if g["goal_met"] else "not met"} |')
        held = [sc['goals'][setting] for sc in report['scenarios'].values()
                if not sc['design'] and setting in sc['goals']]
        lines += ['', f'Held-out scenarios meeting the goal: '
                  f'{sum(g["goal_met"] for g in held)} of {len(held)}.', '']
    if report.get('variants'):
        lines += ['## MPC design variants (design scenarios)', '',
                  '| variant | ' + ' | '.join(DESIGN) + ' | clamped | failures |',
                  '|---|' + '---|' * (len(DESIGN) + 2)]
        for label, per in report['variants'].items():
            cells = [f'{per[n]["perceived_error"]:.3f}' if n in per else '-' for n in DESIGN]
            lines.append(f'| {label} | ' + ' | '.join(cells) + ' | '
                         + str(sum(r['clamped_samples'] for r in per.values())) + ' | '
                         + str(sum(r['mpc_failures'] or 0 for r in per.values())) + ' |')
        lines.append('')
    lines += ['## Tuning (same budget and seed, design scenarios)', '',
              '| algorithm | objective before | after | evaluations | wall s |',
              '|---|---|---|---|---|']
    for alg, t in report.get('tuning', {}).items():
        lines.append(f'| {alg} | {t["objective_before"]:.3f} | {t["objective_after"]:.3f} | '
                     f'{t["evaluations"]} | {t["wall_s"]:.0f} |')
    return '\n'.join(lines) + '\n'


def figures(out: Path, name: str, scenario: Any) -> list[str]:
    """Draw one maneuver: perceived signals and workspace use of the three algorithms."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from motion_cueing.model.kinematics import actuator_extensions
    from motion_cueing.model.params import params_from_flat
    from motion_cueing.perception.vestibular import CHANNELS, CHANNEL_UNITS
    from motion_cueing.tuning.objective import perceived_pair_of, run_scenario

    colors = {'adaptive': 'tab:blue', 'classical': 'tab:red', 'mpc': 'tab:green'}
    runs = {}
    for alg in ALGORITHMS:
        params = params_from_flat({'cueing.algorithm': alg})
        res = run_scenario(params, scenario)
        runs[alg] = (params, res, perceived_pair_of(res, scenario, params))
    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for k, ax in enumerate(axes.T.ravel()):
        pair = runs['mpc'][2]
        scale = 1.0 if k < 3 else 180.0 / math.pi
        ax.plot(pair.time_s, pair.airplane[:, k] * scale, color='k', lw=1.6,
                label='airplane pilot')
        for alg in ALGORITHMS:
            p = runs[alg][2]
            ax.plot(p.time_s, p.simulator[:, k] * scale, color=colors[alg], lw=0.9, label=alg)
        unit = CHANNEL_UNITS[k] if k < 3 else 'deg/s'
        ax.set_ylabel(f'perceived {CHANNELS[k]}, {unit}')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel('time, s')
    fig.suptitle(f'{name}: perceived motion, airplane pilot and simulator pilot '
                 '(packaged parameters)')
    fig.tight_layout()
    fig.savefig(out / 'comparison_perceived.png', dpi=110)
    plt.close(fig)

    fig, (ax, ax_p) = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    for alg in ALGORITHMS:
        params, res, _ = runs[alg]
        use = np.max(np.abs(actuator_extensions(res.pose_command, params.platform)), axis=1)
        ax.plot(res.time_s, use, color=colors[alg], lw=1.0, label=alg)
        ax_p.plot(res.time_s, res.pose[:, 0], color=colors[alg], lw=1.0, label=f'{alg} surge, m')
        ax_p.plot(res.time_s, res.pose[:, 4] * 180.0 / math.pi / 10.0, color=colors[alg],
                  lw=1.0, ls='--', label=f'{alg} pitch, deg / 10')
    params = runs['mpc'][0]
    ax.axhline(params.platform.usable_stroke_m, color='k', lw=1.2, label='usable stroke')
    assert params.mpc is not None
    ax.axhline(params.platform.usable_stroke_m - params.mpc.stroke_margin_m, color='k',
               lw=0.8, ls=':', label='mpc inner stroke')
    ax.set_ylabel('largest |actuator extension|, m')
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    ax_p.set_ylabel('achieved pose')
    ax_p.set_xlabel('time, s')
    ax_p.legend(fontsize=7, ncol=3)
    ax_p.grid(alpha=0.3)
    fig.suptitle(f'{name}: workspace use of the three algorithms (packaged parameters)')
    fig.tight_layout()
    fig.savefig(out / 'comparison_workspace.png', dpi=110)
    plt.close(fig)
    return ['comparison_perceived.png', 'comparison_workspace.png']


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; return 0."""
    parser = argparse.ArgumentParser(prog='python -m bench.algorithm_comparison',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=Path('out/comparison'))
    parser.add_argument('--budget', type=int, default=60,
                        help='tuning budget of every algorithm (default %(default)s)')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--figure-scenario', default='b737_go_around')
    parser.add_argument('--no-tuning', action='store_true')
    parser.add_argument('--no-recorded', action='store_true')
    parser.add_argument('--variants', action='store_true',
                        help='also fly the MPC design variants on the design scenarios')
    parser.add_argument('--tables-only', action='store_true',
                        help='only rewrite DIR/comparison.md from DIR/comparison.json')
    parser.add_argument('--scenarios', default=','.join(DESIGN + HELD_OUT),
                        help='comma-separated subset (default: the design and held-out '
                             'maneuvers)')
    args = parser.parse_args(argv)
    out = args.out
    if args.tables_only:
        report = json.loads((out / 'comparison.json').read_text())
        (out / 'comparison.md').write_text(markdown(report))
        print((out / 'comparison.md').read_text(), flush=True)
        return 0
    out.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    load0 = round(os.getloadavg()[0], 2)
    recorded, notes = None, []
    if not args.no_recorded:
        try:
            recorded = record_input(out)
        except (RuntimeError, OSError) as exc:
            notes.append(f'recorded input skipped: {exc}')
            print(notes[-1], flush=True)
    inputs = scenario_inputs([n for n in args.scenarios.split(',') if n], recorded)
    print(f'{len(inputs)} scenarios: {", ".join(inputs)}', flush=True)
    tuning: dict[str, Any] = {}
    if not args.no_tuning:
        for alg in ALGORITHMS:
            print(f'tuning {alg} (budget {args.budget})', flush=True)
            tuning[alg] = tune(alg, out, args.budget, args.workers)
    jobs = []
    for name, scenario in inputs.items():
        for alg in ALGORITHMS:
            jobs.append((name, alg, 'default', {}, scenario))
            if alg in tuning:
                jobs.append((name, alg, 'tuned', tuning[alg]['overrides'], scenario))
    n_main = len(jobs)
    if args.variants:
        for label, over in VARIANTS.items():
            for name in DESIGN:
                if name in inputs:
                    jobs.append((name, 'mpc', label, over, inputs[name]))
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        done = list(pool.map(evaluate, jobs))
    variants: dict[str, Any] = {}
    for row in done[n_main:]:
        variants.setdefault(row['setting'], {})[row['scenario']] = row
    scenarios: dict[str, Any] = {}
    for row in done[:n_main]:
        sc = scenarios.setdefault(row['scenario'], {
            'design': row['scenario'] in DESIGN,
            'rate_hz': float(inputs[row['scenario']].rate_hz),
            'duration_s': float(inputs[row['scenario']].duration_s),
            'results': {a: {} for a in ALGORITHMS}})
        sc['results'][row['algorithm']][row['setting']] = row
    for sc in scenarios.values():
        sc['goals'] = goals(sc['results'])
    figs = figures(out, args.figure_scenario, inputs[args.figure_scenario])
    report = {
        'command': 'python -m bench.algorithm_comparison ' + ' '.join(argv or sys.argv[1:]),
        'budget': args.budget, 'design_scenarios': list(DESIGN),
        'held_out_scenarios': [n for n in inputs if n not in DESIGN],
        'tuning': {a: {k: v for k, v in t.items() if k != 'overrides'}
                   for a, t in tuning.items()},
        'scenarios': scenarios, 'variants': variants, 'figures': figs, 'notes': notes,
        'load_average_start': load0, 'load_average_end': round(os.getloadavg()[0], 2),
        'wall_s': time.monotonic() - start}
    (out / 'comparison.json').write_text(json.dumps(report, indent=1, default=float) + '\n')
    (out / 'comparison.md').write_text(markdown(report))
    print((out / 'comparison.md').read_text(), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
