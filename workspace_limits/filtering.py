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


def _run_py(alpha: FloatArray, u: FloatArray, y: FloatArray, prev_u: FloatArray,
            prev_y: FloatArray) -> None:  # pragma: no cover - compiled
    """Run the recursion over time for every column: alpha (N,), u, y (N, M).

    ``prev_u``, ``prev_y`` (M,): the last input and output before ``u`` (NaN: none),
    updated in place, so a signal filtered in parts gives the output of the whole.
    """
    n, m = u.shape
    for j in range(m):
        pu = prev_u[j]
        py = prev_y[j]
        for k in range(n):
            uk = u[k, j]
            if math.isnan(uk):
                y[k, j] = math.nan
            elif math.isnan(pu):
                y[k, j] = uk  # (re)start at the input
            else:
                a = alpha[k]
                y[k, j] = a * py + (1.0 - a) * pu
            pu = uk
            py = y[k, j]
        prev_u[j] = pu
        prev_y[j] = py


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
    _run(alpha, flat, out, np.full(flat.shape[1], np.nan), np.full(flat.shape[1], np.nan))
    return out.reshape(u.shape)


class LowPass:
    """:func:`low_pass` of a signal fed in parts: the state carried, the output of the whole.

    ``width`` columns, time constant ``tau_s`` (0: the input is returned).
    """

    def __init__(self, tau_s: float, width: int) -> None:
        """Start with no sample."""
        tau = float(tau_s)
        if not (math.isfinite(tau) and tau >= 0.0):
            raise FilterError(f'tau_s must be finite and >= 0, got {tau_s}')
        self.tau_s = tau
        self._prev_t = math.nan
        self._prev_u = np.full(int(width), np.nan)
        self._prev_y = np.full(int(width), np.nan)

    def run(self, t_s: ArrayLike, values: ArrayLike) -> FloatArray:
        """Return the filtered ``values`` (N, width) at the next times ``t_s`` (N,)."""
        t = np.asarray(t_s, dtype=np.float64).reshape(-1)
        u = np.ascontiguousarray(np.asarray(values, dtype=np.float64).reshape(t.size, -1))
        if self.tau_s == 0.0 or t.size == 0:
            return u.copy()
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0.0) or t[0] < self._prev_t:
            raise FilterError('t_s must be finite and non-decreasing')
        # One np.exp over the steps, as low_pass does (math.exp may round differently).
        alpha = np.exp(-np.diff(np.concatenate([[self._prev_t], t])) / self.tau_s)
        if math.isnan(self._prev_t):
            alpha[0] = 0.0
        out = np.empty_like(u)
        _run(alpha, u, out, self._prev_u, self._prev_y)
        self._prev_t = float(t[-1])
        return out
