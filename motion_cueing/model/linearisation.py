# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
What the model-predictive cueing re-linearises at every step (numba kernels).

- :func:`legs_and_jacobian`: the actuator extensions of eq. 2-69/2-70 and their exact
  derivative with respect to the pose, for a batch of poses (the leg constraints of
  :mod:`motion_cueing.model.mpc` are these, linearised about the previous plan);
- :func:`cab_signals`: the simulator pilot's exact inputs, the specific force at the head
  minus the 1 g rest and the cab's body rates, for the kinematics
  ``K = [pose, pose rate, pose acceleration]`` (18,) of the perceived body. It is
  :func:`motion_cueing.perception.cab_motion.cab_specific_force` and
  ``body_rates_from_euler_rates`` written as scalar code (the model layer cannot import
  the perception layer; tests compare the two);
- :func:`signal_correction`: ``cab_signals(K) - L K``, the part of the exact map that
  the MPC's linear model ``L`` lacks (g sin(theta) against g theta, the lightness
  1 - cos of a tilt, accelerations rotated into the cab, Euler -> body rates).

Rotation ``R = R_z(psi) R_y(theta) R_x(phi)`` as :func:`motion_cueing.model.kinematics.
rotation_base_platform` (eq. 2-17). Compiled once (``cache=True``).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _rotation(phi: float, theta: float, psi: float, r: FloatArray) -> None:
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    r[0, 0] = ct * cp
    r[0, 1] = sf * st * cp - cf * sp
    r[0, 2] = cf * st * cp + sf * sp
    r[1, 0] = ct * sp
    r[1, 1] = sf * st * sp + cf * cp
    r[1, 2] = cf * st * sp - sf * cp
    r[2, 0] = -st
    r[2, 1] = sf * ct
    r[2, 2] = cf * ct


@_jit
def _rotation_derivatives(phi: float, theta: float, psi: float, d: FloatArray) -> None:
    """d[k] = dR / d(angle k), k = roll, pitch, yaw."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    d[0, 0, 0] = 0.0
    d[0, 0, 1] = cf * st * cp + sf * sp
    d[0, 0, 2] = -sf * st * cp + cf * sp
    d[0, 1, 0] = 0.0
    d[0, 1, 1] = cf * st * sp - sf * cp
    d[0, 1, 2] = -sf * st * sp - cf * cp
    d[0, 2, 0] = 0.0
    d[0, 2, 1] = cf * ct
    d[0, 2, 2] = -sf * ct
    d[1, 0, 0] = -st * cp
    d[1, 0, 1] = sf * ct * cp
    d[1, 0, 2] = cf * ct * cp
    d[1, 1, 0] = -st * sp
    d[1, 1, 1] = sf * ct * sp
    d[1, 1, 2] = cf * ct * sp
    d[1, 2, 0] = -ct
    d[1, 2, 1] = -sf * st
    d[1, 2, 2] = -cf * st
    d[2, 0, 0] = -ct * sp
    d[2, 0, 1] = -sf * st * sp - cf * cp
    d[2, 0, 2] = -cf * st * sp + sf * cp
    d[2, 1, 0] = ct * cp
    d[2, 1, 1] = sf * st * cp - cf * sp
    d[2, 1, 2] = cf * st * cp + sf * sp
    d[2, 2, 0] = 0.0
    d[2, 2, 1] = 0.0
    d[2, 2, 2] = 0.0


@_jit
def legs_and_jacobian(poses: FloatArray, upper: FloatArray, lower: FloatArray,
                      neutral_length_m: float, ext: FloatArray, jac: FloatArray) -> None:
    """
    Write the extensions and their pose Jacobian of ``poses`` (n, 6).

    ``ext`` (n, 6) = |R A_i + S - B_i| - L (eq. 2-69, 2-70), m; ``jac`` (n, 6, 6) =
    d ext_i / d pose_j (m/m, m/rad). ``upper`` (6, 3) A_i,c, ``lower`` (6, 3) B_i.
    """
    r = np.empty((3, 3))
    d = np.empty((3, 3, 3))
    v = np.empty(3)
    for n in range(poses.shape[0]):
        _rotation(poses[n, 3], poses[n, 4], poses[n, 5], r)
        _rotation_derivatives(poses[n, 3], poses[n, 4], poses[n, 5], d)
        for i in range(6):
            for a in range(3):
                v[a] = (r[a, 0] * upper[i, 0] + r[a, 1] * upper[i, 1] + r[a, 2] * upper[i, 2]
                        + poses[n, a] - lower[i, a])
            length = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            ext[n, i] = length - neutral_length_m
            for a in range(3):
                jac[n, i, a] = v[a] / length
            for k in range(3):
                s = 0.0
                for a in range(3):
                    s += v[a] * (d[k, a, 0] * upper[i, 0] + d[k, a, 1] * upper[i, 1]
                                 + d[k, a, 2] * upper[i, 2])
                jac[n, i, 3 + k] = s / length


@_jit
def _cab_signal(k: FloatArray, head: FloatArray, g: float, r: FloatArray,
                out: FloatArray) -> None:
    """Write [f - (0, 0, -g) at the head, body rates] (6,) of one K (18,)."""
    phi, theta, psi = k[3], k[4], k[5]
    _rotation(phi, theta, psi, r)
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    df, dt, dp = k[9], k[10], k[11]
    ddf, ddt, ddp = k[15], k[16], k[17]
    w0 = df - st * dp  # omega = T_E (Euler rates)
    w1 = cf * dt + sf * ct * dp
    w2 = -sf * dt + cf * ct * dp
    a0 = ddf - ct * dt * dp - st * ddp  # its time derivative
    a1 = -sf * df * dt + cf * ddt + cf * df * ct * dp - sf * st * dt * dp + sf * ct * ddp
    a2 = -cf * df * dt - sf * ddt - sf * df * ct * dp - cf * st * dt * dp + cf * ct * ddp
    ax, ay, az = k[12], k[13], k[14] - g  # S'' - g_base
    f0 = r[0, 0] * ax + r[1, 0] * ay + r[2, 0] * az  # R^T (S'' - g_base)
    f1 = r[0, 1] * ax + r[1, 1] * ay + r[2, 1] * az
    f2 = r[0, 2] * ax + r[1, 2] * ay + r[2, 2] * az
    c0 = w1 * head[2] - w2 * head[1]  # omega x r
    c1 = w2 * head[0] - w0 * head[2]
    c2 = w0 * head[1] - w1 * head[0]
    out[0] = f0 + a1 * head[2] - a2 * head[1] + w1 * c2 - w2 * c1  # + alpha x r + w x (w x r)
    out[1] = f1 + a2 * head[0] - a0 * head[2] + w2 * c0 - w0 * c2
    out[2] = f2 + a0 * head[1] - a1 * head[0] + w0 * c1 - w1 * c0 + g
    out[3] = w0
    out[4] = w1
    out[5] = w2


@_jit
def cab_signals(kinematics: FloatArray, head: FloatArray, g: float, out: FloatArray) -> None:
    """Write the exact cab signals (n, 6) of ``kinematics`` (n, 18) into ``out``.

    Columns: specific force at ``head`` (3,) (platform axes FRD, m) minus the rest
    (0, 0, -g), m/s^2, then the body rates p, q, r, rad/s.
    """
    r = np.empty((3, 3))
    row = np.empty(6)
    for n in range(kinematics.shape[0]):
        _cab_signal(kinematics[n], head, g, r, row)
        for c in range(6):
            out[n, c] = row[c]


@_jit
def signal_correction(kinematics: FloatArray, head: FloatArray, g: float,
                      linear: FloatArray, out: FloatArray) -> None:
    """Write ``cab_signals(K) - linear @ K`` (n, 6) for ``kinematics`` K (n, 18)."""
    r = np.empty((3, 3))
    row = np.empty(6)
    for n in range(kinematics.shape[0]):
        _cab_signal(kinematics[n], head, g, r, row)
        for c in range(6):
            s = 0.0
            for j in range(18):
                s += linear[c, j] * kinematics[n, j]
            out[n, c] = row[c] - s


def warm_up() -> None:
    """Compile (or load) every kernel now, not in the first control step."""
    z: Any = np.zeros((1, 6))
    legs_and_jacobian(z, np.ones((6, 3)), np.zeros((6, 3)), 1.0, np.empty((1, 6)),
                      np.empty((1, 6, 6)))
    k = np.zeros((1, 18))
    cab_signals(k, np.zeros(3), 9.8, np.empty((1, 6)))
    signal_correction(k, np.zeros(3), 9.8, np.zeros((6, 18)), np.empty((1, 6)))


__all__ = ['cab_signals', 'legs_and_jacobian', 'signal_correction', 'warm_up']
