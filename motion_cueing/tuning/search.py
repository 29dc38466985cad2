# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Tuning of cueing parameters against objective criteria: the parameters, the optimiser.

The seed's evaluation (3.4.2, 4.1) tells the engineer what is wrong; this module closes
the loop and proposes parameters. It holds the part that knows nothing of motion:

- :class:`TunedParameter` / :func:`parse_spec`: which parameters vary and in what
  bounds (a dotted key of the parameters file, an element of a list-valued key written
  ``scaling.scale[0]``);
- :func:`optimise`: a seeded, deterministic global search (scipy's differential
  evolution, the usual choice for a dozen bounded, non-smooth parameters) over any
  objective that is a pure function of the parameter vector, evaluated through any
  ``map`` (a process pool), with a hard evaluation budget, progress reports and a stop
  flag so that Ctrl-C keeps the best result found so far.

The motion-specific objective (closed loop, perception, workspace) is in
:mod:`motion_cueing.tuning.objective`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import re
import time
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Smallest budget: differential evolution needs a first population of at least 5.
MIN_BUDGET = 5

_NAME_RE = re.compile(r'^([A-Za-z_][A-Za-z0-9_.]*?)(?:\[(\d+)\])?$')


class TuningError(ValueError):
    """A tuning specification or run cannot be used (bad key, bounds, budget)."""


@dataclass(frozen=True)
class TunedParameter:
    """One tuned parameter: dotted ``key``, list ``index`` (or None), bounds."""

    key: str
    index: int | None
    lower: float
    upper: float

    @property
    def name(self) -> str:
        """Return the spec name, ``key`` or ``key[index]``."""
        return self.key if self.index is None else f'{self.key}[{self.index}]'

    def value_in(self, flat: Mapping[str, Any]) -> float:
        """Return this parameter's value in a flat parameter map."""
        value = flat[self.key]
        return float(value if self.index is None else value[self.index])


def parse_name(name: str, defaults_flat: Mapping[str, Any]) -> tuple[str, int | None]:
    """Split ``key`` / ``key[i]`` and check it names a double (or a list of doubles)."""
    match = _NAME_RE.match(name.strip())
    if not match:
        raise TuningError(f'bad parameter name {name!r} (write key or key[index])')
    key, idx = match.group(1), match.group(2)
    if key not in defaults_flat:
        import difflib

        near = difflib.get_close_matches(key, list(defaults_flat), n=1)
        hint = f' (did you mean {near[0]}?)' if near else ''
        raise TuningError(f'unknown parameter {key!r}{hint}')
    ref = defaults_flat[key]
    if idx is None:
        if isinstance(ref, bool) or not isinstance(ref, float):
            raise TuningError(f'{key} is not a double parameter; only doubles can be tuned'
                              + (' (give an index: key[i])' if isinstance(ref, list) else ''))
        return key, None
    if not (isinstance(ref, list) and ref and isinstance(ref[0], float)):
        raise TuningError(f'{key} is not a list of doubles; {name} has no meaning')
    index = int(idx)
    if index >= len(ref):
        raise TuningError(f'{name}: {key} has {len(ref)} values (index 0..{len(ref) - 1})')
    return key, index


def parse_spec(doc: Any, defaults_flat: Mapping[str, Any]) -> tuple[TunedParameter, ...]:
    """Parse a parameters spec ``{'parameters': {name: [lower, upper], ...}}``."""
    if not isinstance(doc, Mapping) or set(doc) != {'parameters'}:
        raise TuningError("a parameters spec is a mapping with one key 'parameters': "
                          '{name: [lower, upper], ...}')
    entries = doc['parameters']
    if not isinstance(entries, Mapping) or not entries:
        raise TuningError("'parameters' must map at least one name to [lower, upper]")
    out = []
    for name, bounds in entries.items():
        key, index = parse_name(str(name), defaults_flat)
        if (not isinstance(bounds, (list, tuple)) or len(bounds) != 2
                or not all(isinstance(b, (int, float)) and not isinstance(b, bool)
                           for b in bounds)):
            raise TuningError(f'{name}: bounds must be [lower, upper], got {bounds!r}')
        lo, hi = float(bounds[0]), float(bounds[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise TuningError(f'{name}: need finite lower < upper, got [{lo}, {hi}]')
        out.append(TunedParameter(key, index, lo, hi))
    names = [p.name for p in out]
    if len(set(names)) != len(names):
        raise TuningError('a parameter is named twice in the spec')
    return tuple(out)


def load_spec(path: str | Path, defaults_flat: Mapping[str, Any]
              ) -> tuple[TunedParameter, ...]:
    """Read a parameters spec YAML file (see :func:`parse_spec`)."""
    import yaml

    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise TuningError(f'cannot read parameters spec {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise TuningError(f'{path} is not valid YAML: '
                          f'{str(exc).splitlines()[0]}') from None
    try:
        return parse_spec(doc, defaults_flat)
    except TuningError as exc:
        raise TuningError(f'{path}: {exc}') from None


def overrides_for(spec: Sequence[TunedParameter], x: Iterable[float],
                  base_flat: Mapping[str, Any]) -> dict[str, Any]:
    """Return the flat overrides that set ``spec`` to the vector ``x`` on ``base_flat``."""
    out: dict[str, Any] = {}
    for par, value in zip(spec, x, strict=True):
        if par.index is None:
            out[par.key] = float(value)
        else:
            current = list(out.get(par.key, base_flat[par.key]))
            current[par.index] = float(value)
            out[par.key] = current
    return out


def vector_of(spec: Sequence[TunedParameter], flat: Mapping[str, Any]) -> FloatArray:
    """Return the values of ``spec`` in ``flat`` as a vector."""
    return np.array([p.value_in(flat) for p in spec], dtype=np.float64)


# --------------------------------------------------------------------------- optimiser

@dataclass
class OptimiseResult:
    """Outcome of :func:`optimise`.

    ``x_best`` (D,), ``f_best``: the best point and value evaluated; ``history``: one
    row per evaluation ``(evaluation number, value, best so far)``; ``evaluations``;
    ``stopped``: why it ended (``'budget'``, ``'converged'``, ``'interrupted'``).
    """

    x_best: FloatArray
    f_best: float
    evaluations: int
    stopped: str
    history: list[tuple[int, float, float]] = field(default_factory=list)
    wall_s: float = 0.0


class _Budgeted:
    """Objective wrapper: counts, remembers the best, refuses work past the budget."""

    def __init__(self, fn: Callable[[Sequence[FloatArray]], list[float]], budget: int,
                 progress: Callable[[int, int, float, float], None] | None,
                 should_stop: Callable[[], bool]) -> None:
        self.fn, self.budget = fn, budget
        self.progress, self.should_stop = progress, should_stop
        self.count = 0
        self.best_f = math.inf
        self.best_x: FloatArray | None = None
        self.history: list[tuple[int, float, float]] = []
        self.start = time.perf_counter()
        self.exhausted = False

    def evaluate(self, xs: Sequence[FloatArray]) -> list[float]:
        room = self.budget - self.count
        if room <= 0 or self.should_stop():
            self.exhausted = True
            return [math.inf] * len(xs)
        values = list(self.fn([np.asarray(x, dtype=np.float64) for x in xs[:room]]))
        values += [math.inf] * (len(xs) - len(values))
        for x, v in zip(xs[:room], values):
            self.count += 1
            v = float(v) if math.isfinite(v) else math.inf
            if v < self.best_f:
                self.best_f, self.best_x = v, np.array(x, dtype=np.float64)
            self.history.append((self.count, v, self.best_f))
        if self.count >= self.budget:
            self.exhausted = True
        if self.progress is not None:
            self.progress(self.count, self.budget, self.best_f,
                          time.perf_counter() - self.start)
        return values


def population_size(budget: int, dims: int) -> int:
    """Return the population size for ``budget`` evaluations of ``dims`` parameters.

    About ten generations fit the budget, between 5 and 15 members per parameter
    (scipy's default is 15 per parameter, which a small budget cannot afford).
    """
    return int(min(max(5, budget // 10), 15 * dims))


def optimise(objective: Callable[[Sequence[FloatArray]], list[float]],
             lower: Sequence[float], upper: Sequence[float], *, budget: int, seed: int,
             x0: Sequence[float] | FloatArray | None = None,
             progress: Callable[[int, int, float, float], None] | None = None,
             should_stop: Callable[[], bool] = lambda: False) -> OptimiseResult:
    """Minimise ``objective`` over the box [lower, upper] with at most ``budget`` calls.

    ``objective`` maps a list of points (each (D,)) to their values, so that the caller
    decides how they are evaluated (in order, or on a process pool); a non-finite value
    marks an infeasible point. The first population is a seeded Latin hypercube with
    ``x0`` (the current parameters) as one member, so the result is never worse than
    ``x0``. Differential evolution (scipy, ``updating='deferred'``: a whole generation
    is evaluated at once) runs until the budget is spent, it converges, or
    ``should_stop()`` returns True. Same seed, same objective: same result, whatever
    the number of workers. A Ctrl-C (KeyboardInterrupt) keeps the best so far; before
    any evaluation finished it is raised again.
    """
    from scipy.optimize import differential_evolution

    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    if lo.shape != hi.shape or lo.ndim != 1 or not np.all(lo < hi):
        raise TuningError('bounds must be two equal-length vectors with lower < upper')
    if budget < MIN_BUDGET:
        raise TuningError(f'the budget must be at least {MIN_BUDGET} evaluations (the '
                          f'smallest population of the search), got {budget}')
    dims = lo.size
    pop = min(population_size(budget, dims), budget)
    rng = np.random.default_rng(seed)
    # Latin hypercube: one point in each of `pop` strata per dimension.
    u = (np.argsort(rng.random((dims, pop)), axis=1).T + rng.random((pop, dims))) / pop
    init = lo + u * (hi - lo)
    if x0 is not None:
        init[0] = np.clip(np.asarray(x0, dtype=np.float64), lo, hi)
    wrapped = _Budgeted(objective, budget, progress, should_stop)
    start = time.perf_counter()

    def vector_map(func: Callable[[Any], float], xs: Iterable[Any]) -> list[float]:
        # scipy hands the whole generation to the `workers` map; evaluate it at once.
        return wrapped.evaluate([np.asarray(x) for x in xs])

    def callback(*_args: Any, **_kw: Any) -> bool:
        return wrapped.exhausted or should_stop()

    interrupted = False
    try:
        differential_evolution(
            _unused_scalar, list(zip(lo, hi)), init=init,
            maxiter=max(1, budget // pop), seed=int(seed), workers=vector_map,
            updating='deferred', polish=False, callback=callback, tol=1e-8, atol=0.0)
    except KeyboardInterrupt:
        interrupted = True
    stopped = ('interrupted' if interrupted or should_stop()
               else 'budget' if wrapped.exhausted else 'converged')
    if wrapped.best_x is None:
        if stopped == 'interrupted':
            raise KeyboardInterrupt  # stopped before any result: the caller says so
        raise TuningError('no evaluation finished')
    return OptimiseResult(x_best=wrapped.best_x, f_best=wrapped.best_f,
                          evaluations=wrapped.count, stopped=stopped,
                          history=wrapped.history, wall_s=time.perf_counter() - start)


def _unused_scalar(x: Any) -> float:  # pragma: no cover - the map evaluates instead
    raise AssertionError('evaluated through the vector map only')


__all__ = ['MIN_BUDGET', 'OptimiseResult', 'TunedParameter', 'TuningError', 'load_spec',
           'optimise', 'overrides_for', 'parse_name', 'parse_spec', 'population_size',
           'vector_of']
