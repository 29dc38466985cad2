# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Running statistics fed in chunks against the same numbers of the whole arrays (issue 24)."""

from __future__ import annotations

import numpy as np
import pytest

from workspace_limits.filtering import low_pass, LowPass
from workspace_limits.running import Envelope, HeadTail, LaggedProducts, RunningMedian


def _chunks(n, size):
    return [slice(s, s + size) for s in range(0, n, size)]


def test_running_median_is_numpy_median_while_exact_and_bounded_after():
    rng = np.random.default_rng(1)
    steps = np.round(rng.normal(0.01, 1e-4, 5001), 7)  # few distinct values
    steps[17] = np.nan
    med = RunningMedian()
    for part in _chunks(steps.size, 333):
        med.add(steps[part])
    assert med.exact and med.median() == np.nanmedian(steps)
    assert med.minimum() == np.nanmin(steps) and med.maximum() == np.nanmax(steps)
    assert med.count_above(0.0101) == (int(np.sum(steps > 0.0101)),
                                       pytest.approx(np.sum(steps[steps > 0.0101]), rel=1e-12))
    wide = rng.lognormal(0.0, 2.0, 20_000)  # every value distinct: grouped
    grouped = RunningMedian(max_distinct=1000)
    for part in _chunks(wide.size, 999):
        grouped.add(wide[part])
    assert not grouped.exact
    # At most max_distinct groups, or 2**9 per binary exponent at the coarsest grouping.
    exponents = np.unique(np.frexp(wide)[1]).size
    assert grouped.values.size <= max(1000, 2**9 * exponents)
    exact = float(np.median(wide))
    assert abs(grouped.median() - exact) <= grouped.error_bound * exact * 2.0
    assert np.isnan(RunningMedian().median())


def test_lagged_products_are_the_brute_force_sums():
    rng = np.random.default_rng(2)
    n, k = 700, 40
    x, y = rng.normal(size=n), rng.normal(size=n)
    brute = np.array([sum(x[i] * y[i + m] for i in range(max(0, -m), min(n, n - m)))
                      for m in range(-(k + 1), k + 2)])
    for size in (1, 13, 41, 700):
        lp = LaggedProducts(k)
        for part in _chunks(n, size):
            lp.add(x[part], y[part])
        np.testing.assert_allclose(lp.products(), brute, rtol=0, atol=1e-11)
        assert lp.sxx == pytest.approx(x @ x) and lp.syy1 == pytest.approx(y[:-1] @ y[1:])
    big = LaggedProducts(300)  # many lags: the FFT branch
    for part in _chunks(n, 350):
        big.add(x[part], y[part])
    m = 250
    assert big.products()[301 + m] == pytest.approx(x[:n - m] @ y[m:], abs=1e-10)


def test_envelope_keeps_every_extreme_in_bounded_buckets():
    rng = np.random.default_rng(3)
    n = 50_000
    t = np.arange(n) * 0.01
    v = rng.normal(size=(n, 2))
    v[123, 0], v[40_000, 1] = 50.0, -60.0
    v[5, 1] = np.nan
    env = Envelope(2, columns=100)
    for part in _chunks(n, 777):
        env.add(t[part], v[part])
    te, ve = env.result()
    assert 200 <= te.size <= 400 + 2 and np.all(np.diff(te) >= 0.0)
    lo, hi = env.extremes()
    np.testing.assert_array_equal(lo, np.nanmin(v, axis=0))
    np.testing.assert_array_equal(hi, np.nanmax(v, axis=0))
    short = Envelope(2, columns=100)
    short.add(t[:150], v[:150])
    np.testing.assert_array_equal(short.result()[1], v[:150])  # short inputs as they are
    ends = HeadTail(3, 2)
    for part in _chunks(n, 2):
        ends.add(v[part])
    np.testing.assert_array_equal(ends.tail, v[-3:])
    np.testing.assert_array_equal(ends.head, v[:3])


def test_low_pass_in_parts_is_the_low_pass_of_the_whole():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.005, 0.02, 1000))
    u = rng.normal(size=(1000, 3))
    u[100:110, 1] = np.nan  # a gap restarts the filter
    whole = low_pass(t, u, 0.3)
    for size in (1, 9, 1000):
        lp = LowPass(0.3, 3)
        parts = np.concatenate([lp.run(t[p], u[p]) for p in _chunks(t.size, size)])
        np.testing.assert_array_equal(parts, whole)
