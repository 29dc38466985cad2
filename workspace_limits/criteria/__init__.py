# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Finding criteria of the limit report, one small function per kind (seed 3.4.2, 4.1).

Every criterion is a pure function ``find_<kind>(ctx) -> list[finding dict]`` of an
:class:`~workspace_limits.criteria.context.EvaluationContext` (no I/O, no plotting),
so the offline report and a live monitor over a sliding window
(:meth:`EvaluationContext.window`) run the same code. A finding dict has ``kind``,
``dof`` (None when it concerns no single DOF), ``t_s`` and ``t_end_s`` (the span it
covers, s of the context's time axis) and a ``message`` that reads on its own, plus
keys of its kind (docs/report.md). A new criterion is one function registered in
:data:`CRITERIA`, with the signals it needs: a criterion whose signals are missing
is listed as not evaluated, never silently passed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from workspace_limits.criteria.context import (context_from_recording, EvaluationContext,
                                               SIGNAL_SOURCES, Thresholds)
from workspace_limits.criteria.near_limit import find_near_limit, NearLimit
from workspace_limits.criteria.outside_stroke import find_outside_stroke, OutsideStroke
from workspace_limits.criteria.range_restricted import find_range_restricted, RangeRestricted
from workspace_limits.criteria.tilt import find_tilt, TiltSegments
from workspace_limits.criteria.tracking import find_tracking_error, MIN_SAMPLES, TrackingStats

Finding = dict[str, Any]


@dataclass(frozen=True)
class Criterion:
    """One criterion: its name, the kinds it raises, what it needs, its function."""

    name: str
    kinds: tuple[str, ...]
    find: Callable[[EvaluationContext], list[Finding]]
    requires: tuple[str, ...] = ()  # SIGNAL_SOURCES keys
    min_samples: int = 1
    #: The same criterion over a recording fed in chunks: a class with ``add(ctx)`` and
    #: ``findings()`` (the findings of ``find`` over the whole), memory not growing with
    #: the length. None: the criterion is run on the whole context.
    stream: Callable[[], Any] | None = None


#: The registered criteria, in report order.
CRITERIA: tuple[Criterion, ...] = (
    Criterion('tilt', ('tilt_target_not_reached', 'tilt_command_short', 'near_limit'),
              find_tilt, requires=('tilt_target',), min_samples=2, stream=TiltSegments),
    Criterion('near_limit', ('near_limit',), find_near_limit, stream=NearLimit),
    Criterion('range_restricted', ('range_restricted',), find_range_restricted,
              stream=RangeRestricted),
    Criterion('tracking', ('tracking_error',), find_tracking_error,
              requires=('pose_command',), min_samples=MIN_SAMPLES, stream=TrackingStats),
    Criterion('outside_stroke', ('outside_stroke',), find_outside_stroke,
              stream=OutsideStroke),
)

#: Every finding kind, in the order findings are sorted.
FINDING_KINDS: tuple[str, ...] = tuple(dict.fromkeys(k for c in CRITERIA for k in c.kinds))


def _not_evaluated(crit: Criterion, signals: frozenset[str], n: int
                   ) -> dict[str, Any] | None:
    """Return why ``crit`` is not evaluated on ``n`` samples with ``signals``, or None."""
    missing = [s for s in crit.requires if s not in signals]
    if missing:
        return {'criterion': crit.name, 'kinds': list(crit.kinds), 'missing': missing,
                'reason': 'no ' + '; no '.join(SIGNAL_SOURCES.get(s, s) for s in missing)}
    if n < crit.min_samples:
        return {'criterion': crit.name, 'kinds': list(crit.kinds), 'missing': [],
                'reason': f'needs at least {crit.min_samples} samples, the input has {n}'}
    return None


def _sorted(findings: list[Finding], criteria: tuple[Criterion, ...]) -> list[Finding]:
    kinds = list(dict.fromkeys(k for c in criteria for k in c.kinds))
    return sorted(findings, key=lambda f: (kinds.index(f['kind']) if f['kind'] in kinds
                                           else len(kinds), f['t_s']))


def run_criteria(ctx: EvaluationContext, criteria: tuple[Criterion, ...] = CRITERIA
                 ) -> tuple[list[Finding], list[dict[str, Any]]]:
    """Return (findings sorted by kind then time, criteria not evaluated and why).

    A not-evaluated entry: ``criterion``, ``kinds``, ``missing`` (signal names, may
    be empty) and ``reason`` (one line).
    """
    findings: list[Finding] = []
    skipped: list[dict[str, Any]] = []
    for crit in criteria:
        why = _not_evaluated(crit, ctx.signals, ctx.n)
        if why is not None:
            skipped.append(why)
        else:
            findings.extend(crit.find(ctx))
    return _sorted(findings, criteria), skipped


class CriteriaRun:
    """:func:`run_criteria` over a recording fed as consecutive contexts (chunks).

    Every criterion needs its ``stream`` accumulator. The chunks carry the same
    signals; what is held does not grow with the length (see each accumulator).
    ``accumulators`` {criterion name: accumulator}, e.g. for the figures of the
    tracking and the tilt segments.
    """

    def __init__(self, criteria: tuple[Criterion, ...] = CRITERIA) -> None:
        """Start before the first chunk."""
        missing = [c.name for c in criteria if c.stream is None]
        if missing:
            raise ValueError(f'criteria without a chunked form: {", ".join(missing)}')
        self.criteria = criteria
        self.accumulators = {c.name: c.stream() for c in criteria}  # type: ignore[misc]
        self.n = 0
        self.signals: frozenset[str] = frozenset()

    def add(self, ctx: EvaluationContext) -> None:
        """Feed the next chunk."""
        if self.n == 0:
            self.signals = ctx.signals
        self.n += ctx.n
        for acc in self.accumulators.values():
            acc.add(ctx)

    def result(self) -> tuple[list[Finding], list[dict[str, Any]]]:
        """Return what :func:`run_criteria` returns for the whole recording."""
        findings: list[Finding] = []
        skipped: list[dict[str, Any]] = []
        for crit in self.criteria:
            why = _not_evaluated(crit, self.signals, self.n)
            if why is not None:
                skipped.append(why)
            else:
                findings.extend(self.accumulators[crit.name].findings())
        return _sorted(findings, self.criteria), skipped


__all__ = ['CRITERIA', 'CriteriaRun', 'Criterion', 'EvaluationContext', 'FINDING_KINDS',
           'Finding', 'SIGNAL_SOURCES', 'Thresholds', 'context_from_recording', 'run_criteria']
