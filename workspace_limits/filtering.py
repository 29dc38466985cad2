# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""First-order low-pass of limit signals for plots (seed 3.4.2, Fig. 3.1 step 29).

The seed filters the upper and lower limit signals "to smooth steps in the signals
caused by the constant step size", for display only; the CSV keeps the raw limits.
The filter is ``tau dy/dt = u - y``, discretised exactly for an input held
constant from each sample to the next (zero-order hold), so uneven sample times
are handled exactly: ``y_k = a_k y_(k-1) + (1 - a_k) u_(k-1)``,
``a_k = exp(-(t_k - t_(k-1)) / tau)``. The output starts at the first input value
(no start-up transient). A NaN input sample gives a NaN output sample and the
filter restarts at the next finite sample, so one bad pose does not poison the
rest of the trace.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class FilterError(ValueError):
    """Invalid input to the low-pass filter (shapes, time base, time constant)."""


def _run_py(alpha: FloatArray, u: FloatArray, y: FloatArray) -> None:  # pragma: no cover
    """Run the recursion over time for every column: alpha (N,), u, y (N, M)."""
    n, m = u.shape
    for j in range(m):
        prev_u = math.nan
        prev_y = math.nan
        for k in range(n):
            uk = u[k, j]
            if math.isnan(uk):
                y[k, j] = math.nan
            elif math.isnan(prev_u):
                y[k, j] = uk  # (re)start at the input
            else:
                a = alpha[k]
                y[k, j] = a * prev_y + (1.0 - a) * prev_u
            prev_u = uk
            prev_y = y[k, j]


_run: Any = _run_py
try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    pass
else:
    _run = numba.njit(cache=True)(_run_py)


def low_pass(t_s: ArrayLike, values: ArrayLike, tau_s: float) -> FloatArray:
    """Return the first-order low-pass of ``values`` sampled at ``t_s``.

    ``t_s`` (N,): sample times, s, non-decreasing (uneven spacing allowed).
    ``values`` (N, ...): signals, filtered independently along the first axis.
    ``tau_s``: time constant, s (``params.limits.filter_tau_s``, 0.5 s in the seed);
    0 returns a copy. Returns float64 of the shape of ``values``. Raises
    :class:`FilterError` for mismatched shapes, non-finite or decreasing times or
    a negative / non-finite ``tau_s``.
    """
    t = np.asarray(t_s, dtype=np.float64)
    u = np.asarray(values, dtype=np.float64)
    if t.ndim != 1 or u.ndim < 1 or u.shape[0] != t.shape[0]:
        raise FilterError(f'values must have shape (N, ...) with N = len(t_s); got t_s '
                          f'{t.shape}, values {u.shape}')
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0.0):
        raise FilterError('t_s must be finite and non-decreasing')
    tau = float(tau_s)
    if not (math.isfinite(tau) and tau >= 0.0):
        raise FilterError(f'tau_s must be finite and >= 0, got {tau_s}')
    if tau == 0.0 or u.shape[0] == 0:
        return np.array(u, dtype=np.float64)
    flat = np.ascontiguousarray(u.reshape(u.shape[0], -1))
    alpha = np.empty(t.shape[0])
    alpha[0] = 0.0
    alpha[1:] = np.exp(-np.diff(t) / tau)
    out = np.empty_like(flat)
    _run(alpha, flat, out)
    return out.reshape(u.shape)
