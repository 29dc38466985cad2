# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Console script ``motion_cueing_tune``: propose cueing parameters for a set of maneuvers.

Flies every scenario with each candidate parameter set through the offline closed loop,
scores it (:mod:`motion_cueing.tuning.objective`: perceived-motion error, hard stroke
and workspace-margin constraints, false-cue and perceived-tilt penalties) and searches
the parameters with seeded differential evolution (:mod:`motion_cueing.tuning.search`) on a
pool of worker processes. Writes DIR/tuned.yaml (a complete parameters file),
DIR/tuning.json, DIR/tuning.md and figures. Ctrl-C stops the search and writes the best
result so far (exit 130; a second Ctrl-C while that is written leaves DIR as it was).
Bad arguments: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
from pathlib import Path
import sys
import time
from typing import Any, NoReturn, Sequence

import numpy as np

from motion_cueing.console.interrupt import EXIT_USAGE, keep, rearm, run_cli
from motion_cueing.console.outputs import Staged
from motion_cueing.console.workers import ignore_sigint, sigint_blocked
from motion_cueing.model.params import (default_flat_parameters, params_from_flat, ParamsError,
                                        parse_set_values, read_ros_parameters_yaml)

PROG = 'motion_cueing_tune'


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message}\n')


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog=PROG,
        description=('Tune motion cueing parameters over a set of maneuvers: minimise the '
                     'perceived-motion error between the airplane pilot and the simulator '
                     'pilot (vestibular models), with no actuator command beyond the '
                     'stroke and a minimum workspace margin as hard constraints, and '
                     'false cues and perceived tilt as penalties. Seeded differential '
                     'evolution, evaluated on worker processes.'),
        epilog=('Scenarios: the seed cases (1, 1A, 1B), the JSBSim 737 maneuvers '
                '(b737_*), or recorded inputs (a CSV file of time_s,f_x,f_y,f_z,p,q,r). '
                'Outputs in DIR: tuned.yaml, tuning.json, tuning.md, convergence.png, '
                'before_after.png, omct_tuned.png/.json. See docs/tuning.md.'))
    p.add_argument('--scenarios', required=True, metavar='LIST',
                   help='comma-separated scenarios to tune on')
    p.add_argument('--holdout', default='', metavar='LIST',
                   help='comma-separated scenarios evaluated before and after but not '
                        'tuned on (the check that the result generalises)')
    p.add_argument('--out', required=True, metavar='DIR', type=Path,
                   help='output directory (created if missing)')
    p.add_argument('--config', metavar='FILE', type=Path, default=None,
                   help='parameters file to start from (default: the packaged defaults)')
    p.add_argument('--set', metavar='KEY=VALUE', action='append', default=[],
                   help='override one parameter of the starting configuration (repeatable), '
                        'e.g. --set cases.command_stroke_m=[0.0,0.0,0.0]')
    p.add_argument('--algorithm', choices=('adaptive', 'classical', 'mpc'), default=None,
                   help='cueing algorithm to tune (default: the one in the config)')
    p.add_argument('--parameters', metavar='SPEC', type=Path, default=None,
                   help='YAML file {parameters: {key or key[i]: [lower, upper]}} '
                        '(default: the scaling factors and main washout parameters)')
    p.add_argument('--budget', type=int, default=200, metavar='N',
                   help='number of parameter sets to evaluate (default %(default)s)')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1, metavar='N',
                   help='worker processes (default: the core count, %(default)s)')
    p.add_argument('--scheduler', metavar='ADDRESS', default=None,
                   help='evaluate on the Dask cluster of this scheduler (e.g. tcp://host:8786; '
                        'docs/cluster.md) instead of --workers local processes; the same seed '
                        'gives the same result')
    p.add_argument('--seed', type=int, default=0, metavar='S',
                   help='random seed of the search (default %(default)s)')
    p.add_argument('--margin-min', type=float, default=0.02, metavar='F',
                   help='minimum workspace margin, fraction of each DOF\'s neutral range '
                        '(default %(default)s)')
    p.add_argument('--weights', default='1,1,1,1,1,1', metavar='W',
                   help='channel weights f_x,f_y,f_z,p,q,r (default %(default)s)')
    p.add_argument('--duration-s', type=float, default=None, metavar='T',
                   help='fly only the first T seconds of every scenario (quick trials)')
    p.add_argument('--no-figures', action='store_true', help='skip the figures')
    p.add_argument('--no-omct', action='store_true',
                   help='skip the OMCT sheet of the starting against the tuned parameters '
                        '(omct_tuned.png / .json; 240 frequency-response runs)')
    return p


def _fail(message: str) -> int:
    print(f'{PROG}: error: {message}', file=sys.stderr)
    return EXIT_USAGE


# ---------------------------------------------------------------- worker processes

_WORKER: dict[str, Any] = {}


def _worker_init(scenarios: list[Any], settings: Any) -> None:
    _WORKER['scenarios'] = scenarios
    _WORKER['settings'] = settings


def _worker_eval(job: tuple[dict[str, Any], int]) -> dict[str, Any]:
    from motion_cueing.tuning.objective import evaluate_scenario

    overrides, k = job
    return evaluate_scenario(overrides, _WORKER['scenarios'][k],
                             _WORKER['settings']).as_dict()


def _mean_objective(scores: Sequence[dict[str, Any]]) -> float:
    return float(np.mean([s['objective'] for s in scores]))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit status (0 ok, 2 bad arguments or input, 130 Ctrl-C)."""
    return run_cli(PROG, _main, argv)


def screen_parameters(spec: Sequence[Any], x0: Any, start_scores: Sequence[dict[str, Any]],
                      evaluate: Any) -> list[bool]:
    """Return, per parameter, whether moving it changes any tuned scenario's score.

    Each parameter alone is set to the bound farther from its start value (one
    evaluation per parameter over the tuned scenarios, not counted in the budget); a
    parameter whose every score stays exactly the start's is not excited: no input
    reaches its channel in these scenarios.
    """
    points = []
    for i, par in enumerate(spec):
        x = np.array(x0, dtype=np.float64)
        x[i] = par.lower if abs(x0[i] - par.lower) > abs(par.upper - x0[i]) else par.upper
        points.append(x)
    moved = evaluate(points) if points else []
    keys = ('objective', 'perceived_error', 'workspace_margin', 'stroke_use')
    out = []
    for scores in moved:
        same = all(_same(a.get(k), b.get(k)) for a, b in zip(scores, start_scores)
                   for k in keys)
        out.append(not same)
    return out


def _same(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is b
    return bool(abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(b))))


def _pool(ctx: Any, workers: int, initargs: tuple[Any, ...]) -> Any:
    """Return a worker pool whose processes leave Ctrl-C to this one."""
    with sigint_blocked():  # the workers start with SIGINT blocked, then ignore it
        return ctx.Pool(workers, initializer=ignore_sigint, initargs=(_worker_init, *initargs))


def _cluster_eval(shared: tuple[list[Any], Any], job: tuple[dict[str, Any], int]
                  ) -> dict[str, Any]:
    from motion_cueing.tuning.objective import evaluate_scenario

    scenarios, settings = shared
    overrides, k = job
    return evaluate_scenario(overrides, scenarios[k], settings).as_dict()


class _LocalPool:
    """The search's evaluations on local spawn processes (numba threads do not fork)."""

    def __init__(self, workers: int, all_inputs: list[Any], settings: Any) -> None:
        self._ctx = multiprocessing.get_context('spawn')
        self._initargs = (all_inputs, settings)
        self.workers = workers
        self._pool = _pool(self._ctx, workers, self._initargs)

    def map(self, jobs: list[tuple[dict[str, Any], int]]) -> list[dict[str, Any]]:
        return list(self._pool.map(_worker_eval, jobs, chunksize=1))

    def restart(self) -> None:
        # A pool interrupted mid-map may be broken: a fresh one for what follows.
        self._pool.terminate()
        self._pool = _pool(self._ctx, self.workers, self._initargs)

    def terminate(self) -> None:
        self._pool.terminate()


class _ClusterPool:
    """The search's evaluations on a Dask cluster: the scenarios sent once to every worker."""

    def __init__(self, address: str, all_inputs: list[Any], settings: Any) -> None:
        from motion_cueing.cluster import DaskJobs

        self._jobs = DaskJobs(address, shared=(all_inputs, settings))
        self.workers = self._jobs.workers

    def map(self, jobs: list[tuple[dict[str, Any], int]]) -> list[dict[str, Any]]:
        return list(self._jobs.map_shared(_cluster_eval, jobs))

    def restart(self) -> None:
        self._jobs.cancel_pending()

    def terminate(self) -> None:
        self._jobs.close()


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    from motion_cueing.tuning.search import load_spec, MIN_BUDGET, TuningError
    from motion_cueing.tuning.objective import default_spec, ObjectiveSettings

    if args.budget < MIN_BUDGET:
        return _fail(f'--budget must be at least {MIN_BUDGET} (the smallest population of '
                     f'the search), got {args.budget}')
    if args.duration_s is not None and not (0.0 < args.duration_s < 1e5):
        return _fail(f'--duration-s must be > 0, got {args.duration_s}')
    if args.workers < 1:
        return _fail(f'--workers must be at least 1, got {args.workers}')
    try:
        weights = tuple(float(w) for w in args.weights.split(','))
        settings = ObjectiveSettings(weights=weights, margin_min=args.margin_min)
    except ValueError as exc:
        return _fail(f'--weights/--margin-min: {exc}')
    names = [n.strip() for n in args.scenarios.split(',') if n.strip()]
    holdout = [n.strip() for n in args.holdout.split(',') if n.strip()]
    if not names:
        return _fail('--scenarios names no scenario')
    both = [n for n in names if n in holdout]
    if both:
        return _fail(f'{", ".join(both)} in both --scenarios and --holdout: a held-out '
                     'scenario must not be tuned on')
    try:
        base_flat = {**default_flat_parameters(),
                     **(read_ros_parameters_yaml(args.config) if args.config else {}),
                     **parse_set_values(args.set)}
        if args.algorithm is not None:
            if 'cueing.algorithm' not in base_flat:
                if args.algorithm != 'adaptive':
                    return _fail('this build has only the adaptive algorithm')
            else:
                base_flat['cueing.algorithm'] = args.algorithm
        params = params_from_flat(base_flat, source=str(args.config or '<defaults>'))
        algorithm = str(base_flat.get('cueing.algorithm', 'adaptive'))
        spec = (load_spec(args.parameters, base_flat) if args.parameters
                else default_spec(algorithm, base_flat))
    except (ParamsError, TuningError) as exc:
        return _fail(str(exc))
    if args.out.exists() and not args.out.is_dir():
        return _fail(f'--out {args.out} exists and is not a directory')
    try:
        # Written beside DIR and moved in when complete: a stop leaves no half result.
        staged = Staged(args.out)
    except OSError as exc:
        return _fail(f'cannot create {args.out}: {exc.strerror or exc}')
    keep(f'nothing written to {args.out}')
    with staged:  # an exception (a stop) discards it
        status = _search(args, staged, names, holdout, spec, base_flat, params, settings,
                         algorithm)
        if not staged.done:  # a bad scenario: nothing to keep
            staged.discard()
    return status


def _search(args: argparse.Namespace, staged: Staged, names: list[str], holdout: list[str],
            spec: Any, base_flat: dict[str, Any], params: Any, settings: Any,
            algorithm: str) -> int:
    """Build the inputs, search, write the outputs into ``staged``; return the status."""
    from motion_cueing.tuning.search import OptimiseResult, optimise, overrides_for, vector_of
    from motion_cueing.tuning.objective import scenario_input, ScenarioError

    print(f'{PROG}: building {len(names) + len(holdout)} scenario inputs', flush=True)
    try:
        tuned_inputs = [scenario_input(n, params) for n in names]
        held_inputs = [scenario_input(n, params) for n in holdout]
    except ScenarioError as exc:
        return _fail(str(exc))
    if args.duration_s is not None:
        tuned_inputs = [s.cut(args.duration_s) for s in tuned_inputs]
        held_inputs = [s.cut(args.duration_s) for s in held_inputs]
    all_inputs = tuned_inputs + held_inputs
    x0 = vector_of(spec, base_flat)
    base_overrides = {k: v for k, v in base_flat.items()}
    searched = list(range(len(spec)))  # the parameters the search varies (set below)

    def full(x: Any) -> Any:
        """Return the whole spec's vector with the searched entries from ``x``."""
        out = np.array(x0, dtype=np.float64)
        out[searched] = np.asarray(x, dtype=np.float64)
        return out

    def overrides(x: Any) -> dict[str, Any]:
        return {**base_overrides, **overrides_for(spec, full(x), base_flat)}

    from motion_cueing.cluster import ClusterError
    try:
        pool: _LocalPool | _ClusterPool = (
            _LocalPool(args.workers, all_inputs, settings) if args.scheduler is None
            else _ClusterPool(args.scheduler, all_inputs, settings))
    except ClusterError as exc:
        staged.discard()
        return _fail(str(exc))
    if args.scheduler is not None:
        print(f'{PROG}: evaluating on the Dask cluster at {args.scheduler} '
              f'({pool.workers} worker threads)', flush=True)
    t_start = time.perf_counter()

    def evaluate(points: Sequence[Any], which: Sequence[int]) -> list[list[dict[str, Any]]]:
        jobs = [(overrides(x), k) for x in points for k in which]
        flat = pool.map(jobs)
        m = len(which)
        return [flat[i * m:(i + 1) * m] for i in range(len(points))]

    def objective(points: Sequence[Any]) -> list[float]:
        return [_mean_objective(s) for s in evaluate(points, range(len(tuned_inputs)))]

    def progress(done: int, budget: int, best: float, elapsed: float) -> None:
        left = elapsed / done * (budget - done) if done else math.nan
        print(f'{PROG}: {done}/{budget} evaluations, best objective {best:.4f}, '
              f'{elapsed:.0f} s elapsed, about {left:.0f} s left', flush=True)

    try:
        before_scores = evaluate([x0], range(len(all_inputs)))[0]
        print(f'{PROG}: objective of the starting parameters '
              f'{_mean_objective(before_scores[:len(tuned_inputs)]):.4f}', flush=True)
        # A parameter that changes nothing on any tuned scenario (its channel gets no
        # input) is left at its start value: the search would only move it at random.
        excited = screen_parameters(spec, x0, before_scores[:len(tuned_inputs)],
                                    lambda points: evaluate(points, range(len(tuned_inputs))))
        searched[:] = [i for i, e in enumerate(excited) if e]
        if len(searched) < len(spec):
            print(f'{PROG}: not excited by the tuned scenarios, left at their start values: '
                  + ', '.join(p.name for p, e in zip(spec, excited) if not e), flush=True)
        if searched:
            # optimise ends the search on Ctrl-C (stopped 'interrupted') with the best so
            # far (before any result it raises KeyboardInterrupt again: the stop rule).
            found = optimise(objective, [spec[i].lower for i in searched],
                             [spec[i].upper for i in searched], budget=args.budget,
                             seed=args.seed, x0=x0[searched], progress=progress)
            result = OptimiseResult(x_best=full(found.x_best), f_best=found.f_best,
                                    evaluations=found.evaluations, stopped=found.stopped,
                                    history=found.history, wall_s=found.wall_s)
        else:
            result = OptimiseResult(x_best=np.array(x0), f_best=_mean_objective(
                before_scores[:len(tuned_inputs)]), evaluations=0, stopped='nothing to tune')
        searched[:] = list(range(len(spec)))  # evaluate whole vectors from here on
        if result.stopped == 'interrupted':
            print(f'{PROG}: search stopped after {result.evaluations} evaluations; writing '
                  f'the best result so far (Ctrl-C again: nothing written)', flush=True)
            keep(f'nothing written to {args.out} (stopped again while writing the best '
                 'result so far)')
            rearm()  # a second Ctrl-C abandons the writing
            pool.restart()  # a pool interrupted mid-map may be broken: evaluate afresh
        after_scores = evaluate([result.x_best], range(len(all_inputs)))[0]
    finally:
        pool.terminate()
    from motion_cueing.tuning.report import write_outputs

    summary = write_outputs(
        staged.path, spec=spec, base_flat=base_flat, x_before=x0, result=result,
        names=names, holdout=holdout, before=before_scores, after=after_scores,
        settings=settings, algorithm=algorithm, seed=args.seed, budget=args.budget,
        workers=pool.workers, wall_s=time.perf_counter() - t_start,
        inputs=all_inputs, figures=not args.no_figures,
        omct=not (args.no_omct or args.no_figures), scheduler=args.scheduler,
        excited=excited)
    staged.commit()
    written = [args.out / name for name in (
        'tuned.yaml', 'tuning.json', 'tuning.md', *summary['figures'],
        *(['omct_tuned.json'] if 'omct' in summary else []))]
    keep(f'wrote the best result after {result.evaluations} evaluations: '
         f'{args.out}/ complete ("stopped": "interrupted" in tuning.json)')
    print(f'{PROG}: objective {summary["objective_before"]:.4f} -> '
          f'{summary["objective_after"]:.4f} on {", ".join(names)} '
          f'({result.evaluations} evaluations, {result.stopped})')
    for path in written:
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
