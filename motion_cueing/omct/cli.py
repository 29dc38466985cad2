# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Console script ``motion_cueing_omct``: the Objective Motion Cueing Test (docs/omct.md).

``motion_cueing_omct --out DIR [--config FILE] [--algorithm adaptive|classical|mpc|both|all]
[--tests LIST] [--amplitude-scale X] [--through-nodes]`` writes DIR/omct.json,
DIR/omct.csv, DIR/omct.png (the sheet) and DIR/omct_distortion.png. Bad arguments:
one line on stderr, exit status 2; Ctrl-C: one line, exit 130, DIR's outputs complete
or absent (:mod:`motion_cueing.console`).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
from pathlib import Path
import sys
import time
from typing import Any, Mapping, NoReturn, Sequence

from motion_cueing.console.interrupt import EXIT_USAGE, keep, run_cli
from motion_cueing.console.outputs import Staged

PROG = 'motion_cueing_omct'
CSV_COLUMNS = ('algorithm', 'test', 'name', 'frequency_radps', 'input_amplitude', 'gain',
               'phase_deg', 'distortion', 'nonperiodic_residual', 'max_extension_m',
               'clamped', 'gain_units')


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message}\n')


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG,
                description=('Objective Motion Cueing Test: the frequency response of the '
                             'complete motion system (cueing, actuator transformation, '
                             'actuators, inverse transformation) in the ten OMCT tests at '
                             'the twelve OMCT frequencies.'),
                epilog=('Outputs in DIR: omct.json, omct.csv, omct.png (gain and phase per '
                        'test), omct_distortion.png. Tests: 1 pitch, 2 roll, 3 yaw, '
                        '4 surge, 5 sway, 6 heave, 7 pitch->surge, 8 roll->sway, '
                        '9 surge->pitch, 10 sway->roll.'))
    p.add_argument('--out', required=True, metavar='DIR', type=Path,
                   help='output directory (created if missing)')
    p.add_argument('--config', metavar='FILE', type=Path, default=None,
                   help='ROS 2 parameters YAML (default: the packaged defaults)')
    p.add_argument('--algorithm', choices=('adaptive', 'classical', 'mpc', 'both', 'all'),
                   default=None, help='cueing algorithm to test (default: cueing.algorithm '
                   'of the config); both: adaptive and classical on one sheet; all: the '
                   'three')
    p.add_argument('--tests', metavar='LIST', default=None,
                   help='comma-separated test numbers 1..10 (default: all)')
    p.add_argument('--amplitude-scale', metavar='X', type=float, default=1.0,
                   help='multiply every input amplitude (nonlinearity: 0.1, 1, 3 ...)')
    p.add_argument('--through-nodes', action='store_true',
                   help='run through the ROS 2 nodes (cueing, platform, inverse '
                   'kinematics) instead of the offline core; 4 to 8 ms per sample')
    p.add_argument('--frequencies', metavar='LIST', default=None,
                   help='comma-separated frequencies, rad/s (default: the twelve OMCT '
                   'frequencies 10^(k/5), k = -5..6)')
    p.add_argument('--workers', metavar='N', type=int, default=min(2, os.cpu_count() or 1),
                   help='processes for the offline runs (default: 2)')
    p.add_argument('--scheduler', metavar='ADDRESS', default=None,
                   help='run the offline runs on the Dask cluster of this scheduler '
                   '(e.g. tcp://host:8786; docs/cluster.md) instead of local processes')
    return p


def _fail(message: str) -> int:
    print(f'{PROG}: error: {message}', file=sys.stderr)
    return EXIT_USAGE


def _numbers(text: str, kind: type, what: str) -> list[Any]:
    try:
        values = [kind(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise ValueError(f'{what} must be a comma-separated list, got {text!r}') from None
    if not values:
        raise ValueError(f'{what} is empty')
    return values


def write_csv(result: Mapping[str, Any], path: Path) -> Path:
    """Write one row per algorithm, test and frequency."""
    with path.open('w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for alg, per in result.items():
            for number, e in sorted(per.items(), key=lambda kv: int(kv[0])):
                for i, omega in enumerate(e['frequencies_radps']):
                    w.writerow([alg, number, e['name'], repr(omega), repr(e['input_amplitude'][i]),
                                repr(e['gain'][i]), repr(e['phase_deg'][i]),
                                repr(e['distortion'][i]), repr(e['nonperiodic_residual'][i]),
                                repr(e['max_extension_m'][i]), int(e['clamped'][i]),
                                e['gain_units']])
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit status (0 ok, 2 bad arguments or input, 130 Ctrl-C)."""
    return run_cli(PROG, _main, argv)


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    from motion_cueing.omct.analysis import OmctError, run_omct
    from motion_cueing.model.params import load_params, ParamsError

    try:
        tests = None if args.tests is None else _numbers(args.tests, int, '--tests')
        freqs = (None if args.frequencies is None
                 else _numbers(args.frequencies, float, '--frequencies'))
    except ValueError as exc:
        return _fail(str(exc))
    if args.workers < 1:
        return _fail(f'--workers must be >= 1, got {args.workers}')
    try:
        params = load_params(args.config)
    except ParamsError as exc:
        return _fail(str(exc))
    if args.out.exists() and not args.out.is_dir():
        return _fail(f'--out {args.out} exists and is not a directory')
    keep(f'nothing written to {args.out}')
    algorithm = args.algorithm or params.cueing.algorithm
    if args.scheduler is not None and args.through_nodes:
        return _fail('--scheduler runs the offline core; it does not go with --through-nodes')
    system = None
    if args.through_nodes:
        from motion_cueing.nodes.omct_nodes import NodesSystem
        system = NodesSystem(None if args.config is None else str(args.config))
    try:
        # Written beside DIR and moved in when complete: a stop leaves no half sheet.
        staged = Staged(args.out)
    except OSError as exc:
        return _fail(f'cannot create {args.out}: {exc.strerror}')
    from motion_cueing.cluster import ClusterError
    with staged:
        out = staged.path
        t0 = time.monotonic()
        try:
            result = run_omct(params, algorithm, tests, args.amplitude_scale,
                              frequencies_radps=freqs, workers=args.workers, system=system,
                              scheduler=args.scheduler)
        except (OmctError, ParamsError, ClusterError) as exc:
            staged.discard()
            return _fail(str(exc))
        elapsed = time.monotonic() - t0
        from motion_cueing.omct.sheet import plot_distortion, plot_sheet

        (out / 'omct.json').write_text(json.dumps(result, indent=1) + '\n')
        write_csv(result, out / 'omct.csv')
        how = 'through the ROS 2 nodes' if args.through_nodes else 'offline core'
        plot_sheet(result, out / 'omct.png',
                   title=(f'OMCT, {" vs ".join(result)} ({how}, amplitude scale '
                          f'{args.amplitude_scale:g})'))
        plot_distortion(result, out / 'omct_distortion.png')
    names = ('omct.json', 'omct.csv', 'omct.png', 'omct_distortion.png')
    keep(', '.join(str(args.out / n) for n in names) + ' complete')
    runs = sum(len(e['gain']) for per in result.values() for e in per.values())
    print(f'{PROG}: {runs} runs ({how}) in {elapsed:.1f} s; wrote '
          + ', '.join(str(args.out / n) for n in names))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
