# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
The linear vestibular models as transfer functions (seed 4.1; docs/perception.md).

- **Otolith organs**, per axis: specific force -> perceived specific force,
  ``K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1))``.
- **Semicircular canals**, per axis: angular velocity -> perceived angular velocity,
  ``tau_L tau_a s^2 / ((tau_L s + 1)(tau_s s + 1)(tau_a s + 1))``.

They sit in the model layer because two sides need them: the perception evaluation
(:mod:`motion_cueing.perception.vestibular`, which re-exports them) and the
model-predictive cueing (:mod:`motion_cueing.model.mpc`), whose prediction model holds
the simulator pilot's and the airplane pilot's perception. Parameters
``perception.*`` (:class:`motion_cueing.model.params.PerceptionParams`). Polynomials
in descending powers of s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.model.params import PerceptionParams

FloatArray = NDArray[np.float64]


def otolith_tf(gain: float, tau_a_s: float, tau_l_s: float, tau_s_s: float
               ) -> tuple[FloatArray, FloatArray]:
    """Return (num, den) of K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1)), powers of s."""
    num = gain * np.array([tau_a_s, 1.0])
    den = np.polymul([tau_l_s, 1.0], [tau_s_s, 1.0])
    return np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)


def canal_tf(tau_l_s: float, tau_s_s: float, tau_a_s: float
             ) -> tuple[FloatArray, FloatArray]:
    """Return (num, den) of tau_L tau_a s^2 / ((tau_L s + 1)(tau_s s + 1)(tau_a s + 1))."""
    num = np.array([tau_l_s * tau_a_s, 0.0, 0.0])
    den = np.polymul(np.polymul([tau_l_s, 1.0], [tau_s_s, 1.0]), [tau_a_s, 1.0])
    return num, np.asarray(den, dtype=np.float64)


def channel_tfs(p: PerceptionParams) -> list[tuple[FloatArray, FloatArray]]:
    """Return the six (num, den) of the channels f_x, f_y, f_z (otolith), p, q, r (canal)."""
    tfs = [otolith_tf(float(p.otolith_gain[i]), float(p.otolith_tau_a_s[i]),
                      float(p.otolith_tau_l_s[i]), float(p.otolith_tau_s_s[i]))
           for i in range(3)]
    tfs += [canal_tf(float(p.canal_tau_l_s[i]), float(p.canal_tau_s_s[i]),
                     float(p.canal_tau_a_s[i])) for i in range(3)]
    return tfs


def frequency_response(num: ArrayLike, den: ArrayLike, omega_radps: ArrayLike
                       ) -> NDArray[np.complex128]:
    """Return H(j omega) of a transfer function (num, den in powers of s)."""
    s = 1j * np.asarray(omega_radps, dtype=np.float64)
    n = np.asarray(num, dtype=np.float64)
    d = np.asarray(den, dtype=np.float64)
    return np.asarray(np.polyval(n, s) / np.polyval(d, s),  # type: ignore[arg-type]
                      dtype=np.complex128)


__all__ = ['canal_tf', 'channel_tfs', 'frequency_response', 'otolith_tf']
