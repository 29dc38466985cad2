# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Tests of the CueingPipeline API (seed 2.2.1 .. 2.2.3 chained)."""

from __future__ import annotations

import numpy as np
import pytest

from motion_cueing.cueing import CueingInputError, CueingPipeline, GAIN_NAMES
from motion_cueing.kinematics import quiescent_extension
from motion_cueing.params import load_params


@pytest.fixture(scope='module')
def params():
    return load_params()


def test_zero_input_stays_exactly_quiescent(params):
    pipe = CueingPipeline(params)
    g = params.gravity_mps2
    q = quiescent_extension(params.platform)
    for _ in range(300):
        out = pipe.step([0.0, 0.0, -g], [0.0, 0.0, 0.0], 1.0 / 30.0)
        assert np.array_equal(out.pose_command, np.zeros(6))
        assert np.array_equal(out.extensions_command_m, q)
        assert not out.extensions_clamped.any()
    gains0 = [1.0, 0.5, 0.8, 0.3, 0.25, 1.0]
    assert np.array_equal(out.gains, gains0)
    assert len(GAIN_NAMES) == 6


def test_bad_input_raises_and_leaves_state_unchanged(params):
    pipe = CueingPipeline(params)
    g = params.gravity_mps2
    for _ in range(20):
        pipe.step([1.0, 0.3, -g + 0.5], [0.05, 0.02, 0.01], 1.0 / 30.0)
    before = pipe.state
    for args in (([np.nan, 0, -g], [0, 0, 0], 0.03), ([0, 0, -g], [0, np.inf, 0], 0.03),
                 ([0, 0, -g], [0, 0, 0], 0.0), ([0, 0, -g], [0, 0, 0], -1.0),
                 ([0, 0, -g], [0, 0, 0], float('nan')), ([0, 0], [0, 0, 0], 0.03)):
        with pytest.raises(CueingInputError):
            pipe.step(*args)
        assert np.array_equal(pipe.state, before)
    with pytest.raises(CueingInputError):
        pipe.step([0, 0, -g], [0, 0, 0], 0.03, omega_dot_body_radps2=[0, np.nan, 0])
    assert np.array_equal(pipe.state, before)
    assert issubclass(CueingInputError, ValueError)
    assert pipe.state_is_finite
