# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Motion actuator model component (seed 2.2.4, eq. 2-73).

Each actuator is the first-order lag G(s) = w / (s + w), w = 15.71 rad/s (2.5 Hz).
With the command held over a step (zero-order hold) the discretisation is exact:
x(t + dt) = c + (x(t) - c) exp(-w dt), for any dt.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.params import PlatformGeometry

FloatArray = NDArray[np.float64]


class ActuatorModelError(ValueError):
    """Bad command or step given to the actuator model."""


class ActuatorModel:
    """Six first-order actuators (eq. 2-73), discretised exactly per step."""

    def __init__(self, geometry: PlatformGeometry, initial_extensions_m: ArrayLike) -> None:
        """Start the actuators at ``initial_extensions_m`` (6,), m from mid-stroke."""
        ext = np.array(initial_extensions_m, dtype=np.float64).reshape(6)
        if not np.all(np.isfinite(ext)):
            raise ActuatorModelError('initial extensions must be finite')
        self.bandwidth_radps = float(geometry.actuator_bandwidth_radps)
        self.extensions_m: FloatArray = ext

    def step(self, command_m: ArrayLike, dt_s: float) -> FloatArray:
        """Advance by ``dt_s`` with ``command_m`` (6,) held; return the new extensions."""
        cmd = np.asarray(command_m, dtype=np.float64).reshape(6)
        if not np.all(np.isfinite(cmd)):
            raise ActuatorModelError('actuator command must be finite')
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ActuatorModelError(f'dt_s must be finite and > 0, got {dt_s}')
        decay = math.exp(-self.bandwidth_radps * dt_s)  # eq. 2-73, exact ZOH
        self.extensions_m = cmd + (self.extensions_m - cmd) * decay
        return self.extensions_m.copy()
