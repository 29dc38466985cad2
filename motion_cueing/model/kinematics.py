# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Platform kinematics: rotations, actuator extension transformation, inverse.

Seed 2.2.2.2 (eq. 2-15 .. 2-17: B = B_psi B_theta B_phi), 2.2.3 (eq. 2-67 .. 2-72:
actuator extensions), 3.3.1 (eq. 3-1 .. 3-14: Newton-Raphson pose from measured
extensions). Pose vectors are ``[x, y, z, roll, pitch, yaw]`` (m, rad) of the
platform centroid in ``motion_base_ned`` (docs/interfaces.md), whatever order the
seed writes them in. All functions take leading batch dimensions ``(..., 6)``.

The inverse transformation returns only poses on the physical branch
(:func:`on_physical_branch`): six lengths are also met by the platform mirrored
below the base joints, by other assembly modes and by angles off by whole turns,
and Newton-Raphson converges to those from a poor start (docs/limits.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.model.params import PlatformGeometry

FloatArray = NDArray[np.float64]


#: Default bound on the change of the solved pose between consecutive samples, m and
#: rad (``inverse_kinematics.max_jump_*`` in the parameters file). A warm-started
#: solution further from the previous pose is discarded for a restart from the null
#: pose: no motion base moves that far in one sample at >= 10 Hz.
MAX_JUMP_M = 0.25
MAX_JUMP_RAD = 0.25


class KinematicsError(ValueError):
    """A kinematic computation has no valid answer (unreachable lengths, no solution)."""


# ------------------------------------------------------------------------- rotations

def rotation_base_platform(roll_rad: ArrayLike, pitch_rad: ArrayLike,
                           yaw_rad: ArrayLike) -> FloatArray:
    """Return R_base_platform = B_psi B_theta B_phi (eq. 2-17), shape (..., 3, 3).

    Maps platform-frame vectors into motion_base_ned (the seed's T^t = B).
    """
    phi = np.asarray(roll_rad, dtype=np.float64)
    theta = np.asarray(pitch_rad, dtype=np.float64)
    psi = np.asarray(yaw_rad, dtype=np.float64)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    shape = np.broadcast(phi, theta, psi).shape
    r = np.empty(shape + (3, 3))
    r[..., 0, 0] = ct * cp
    r[..., 0, 1] = sf * st * cp - cf * sp
    r[..., 0, 2] = cf * st * cp + sf * sp
    r[..., 1, 0] = ct * sp
    r[..., 1, 1] = sf * st * sp + cf * cp
    r[..., 1, 2] = cf * st * sp - sf * cp
    r[..., 2, 0] = -st
    r[..., 2, 1] = sf * ct
    r[..., 2, 2] = cf * ct
    return r


def rotation_derivatives(roll_rad: ArrayLike, pitch_rad: ArrayLike,
                         yaw_rad: ArrayLike) -> FloatArray:
    """Return dR/d(roll), dR/d(pitch), dR/d(yaw), shape (..., 3, 3, 3).

    Index ``[..., k, :, :]`` is the derivative with respect to angle k (roll,
    pitch, yaw) of :func:`rotation_base_platform`.
    """
    phi = np.asarray(roll_rad, dtype=np.float64)
    theta = np.asarray(pitch_rad, dtype=np.float64)
    psi = np.asarray(yaw_rad, dtype=np.float64)
    shape = np.broadcast(phi, theta, psi).shape
    phi, theta, psi = (np.broadcast_to(a, shape) for a in (phi, theta, psi))
    zero, one = np.zeros(shape), np.ones(shape)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)

    def mat(rows: list[list[FloatArray]]) -> FloatArray:
        return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)

    rx = mat([[one, zero, zero], [zero, cf, -sf], [zero, sf, cf]])
    ry = mat([[ct, zero, st], [zero, one, zero], [-st, zero, ct]])
    rz = mat([[cp, -sp, zero], [sp, cp, zero], [zero, zero, one]])
    drx = mat([[zero, zero, zero], [zero, -sf, -cf], [zero, cf, -sf]])
    dry = mat([[-st, zero, ct], [zero, zero, zero], [-ct, zero, -st]])
    drz = mat([[-sp, -cp, zero], [cp, -sp, zero], [zero, zero, zero]])
    d_roll = rz @ ry @ drx
    d_pitch = rz @ dry @ rx
    d_yaw = drz @ ry @ rx
    return np.stack([d_roll, d_pitch, d_yaw], axis=-3)


def body_rates_from_euler_rates(euler_rates_radps: ArrayLike, roll_rad: ArrayLike,
                                pitch_rad: ArrayLike) -> FloatArray:
    """Return body rates [P, Q, R] = T_E [roll, pitch, yaw rates] (eq. 2-24, 2-25), (..., 3).

    The inverse of :func:`euler_rates_from_body_rates`; defined at every attitude
    (T_E has no secant), rad/s.
    """
    d = np.asarray(euler_rates_radps, dtype=np.float64)
    phi = np.asarray(roll_rad, dtype=np.float64)
    theta = np.asarray(pitch_rad, dtype=np.float64)
    phi_dot, theta_dot, psi_dot = d[..., 0], d[..., 1], d[..., 2]
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.stack([phi_dot - st * psi_dot,
                     cf * theta_dot + sf * ct * psi_dot,
                     -sf * theta_dot + cf * ct * psi_dot], axis=-1)


def euler_rates_from_body_rates(omega_radps: ArrayLike, roll_rad: ArrayLike,
                                pitch_rad: ArrayLike) -> FloatArray:
    """Return [roll, pitch, yaw] rates = T_E^-1 omega (eq. 2-26, 2-27), shape (..., 3)."""
    w = np.asarray(omega_radps, dtype=np.float64)
    phi = np.asarray(roll_rad, dtype=np.float64)
    theta = np.asarray(pitch_rad, dtype=np.float64)
    p, q, r = w[..., 0], w[..., 1], w[..., 2]
    cf, sf = np.cos(phi), np.sin(phi)
    tt, sec = np.tan(theta), 1.0 / np.cos(theta)
    return np.stack([p + sf * tt * q + cf * tt * r,
                     cf * q - sf * r,
                     sf * sec * q + cf * sec * r], axis=-1)


# --------------------------------------------------------- actuator transformation

def actuator_vectors(pose: ArrayLike, geometry: PlatformGeometry) -> FloatArray:
    """Return the actuator vectors l_i = B A_i,c + S - B_i (eq. 2-69), shape (..., 6, 3)."""
    pose = np.asarray(pose, dtype=np.float64)
    r = rotation_base_platform(pose[..., 3], pose[..., 4], pose[..., 5])
    a_base = np.einsum('...jk,ik->...ij', r, geometry.upper_joints_platform_m)
    return a_base + pose[..., None, 0:3] - geometry.lower_joints_base_m


def actuator_lengths(pose: ArrayLike, geometry: PlatformGeometry) -> FloatArray:
    """Return the actuator lengths |l_i|, m, shape (..., 6)."""
    vec = actuator_vectors(pose, geometry)
    return np.sqrt(np.einsum('...ij,...ij->...i', vec, vec))


def actuator_extensions(pose: ArrayLike, geometry: PlatformGeometry) -> FloatArray:
    """Return the extensions |l_i| - L (eq. 2-70), m from mid-stroke, shape (..., 6)."""
    return actuator_lengths(pose, geometry) - geometry.neutral_length_m


def normalised_extensions(extensions_m: ArrayLike, geometry: PlatformGeometry) -> FloatArray:
    """Return l_i,n = l_i / stroke * D/A scale factor (eq. 2-72)."""
    return (np.asarray(extensions_m, dtype=np.float64) / geometry.stroke_m
            * geometry.da_scale_factor)


def clamp_extensions(extensions_m: ArrayLike, half_stroke_m: float
                     ) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Clamp extensions to [-S, +S]; return (clamped, which were clamped).

    Non-finite values become NaN and count as clamped; callers must not send them.
    """
    ext = np.asarray(extensions_m, dtype=np.float64)
    clamped = np.clip(ext, -half_stroke_m, half_stroke_m)
    hit = ~(np.abs(ext) <= half_stroke_m)
    return clamped, hit


def quiescent_extension(geometry: PlatformGeometry) -> FloatArray:
    """Return the actuator extensions at the null pose, m, shape (6,) (docs/errata.md item 8)."""
    return actuator_extensions(np.zeros(6), geometry)


def lower_joint_z_for_quiescent(geometry: PlatformGeometry,
                                quiescent_extension_m: float) -> float:
    """Return the B_i,z (m, all equal) that gives the desired quiescent extension.

    Requires every actuator to have nearly the same horizontal joint offset at the
    null pose (Table 2.2's agree to 1e-5 m, rounding of the table); the mean offset
    is used. Raises :class:`KinematicsError` otherwise.
    """
    horiz = geometry.upper_joints_platform_m[:, :2] - geometry.lower_joints_base_m[:, :2]
    h2 = np.einsum('ij,ij->i', horiz, horiz)
    if np.ptp(h2) > 1e-3 * max(1.0, float(np.max(h2))):
        raise KinematicsError('actuators differ in horizontal offset: no common B_i,z')
    length = geometry.neutral_length_m + quiescent_extension_m
    vert2 = length ** 2 - float(np.mean(h2))
    if vert2 <= 0.0:
        raise KinematicsError(f'quiescent extension {quiescent_extension_m} m is too short '
                              'for the joint layout')
    a_z = float(np.mean(geometry.upper_joints_platform_m[:, 2]))
    return a_z + float(np.sqrt(vert2))  # base below the platform: +z in NED


# ------------------------------------------------------------- physical branch

def wrap_angle(angle_rad: ArrayLike) -> FloatArray:
    """Return angles in (-pi, pi], same shape."""
    a = np.asarray(angle_rad, dtype=np.float64)
    return a - 2.0 * np.pi * np.ceil((a - np.pi) / (2.0 * np.pi))


def canonical_pose(pose: ArrayLike) -> FloatArray:
    """Return poses (..., 6) with roll, yaw in (-pi, pi] and pitch in [-pi/2, pi/2].

    The same rotation: (roll + pi, pi - pitch, yaw + pi) equals (roll, pitch, yaw)
    under eq. 2-17, and whole turns change nothing.
    """
    out = np.array(pose, dtype=np.float64)
    pitch = wrap_angle(out[..., 4])
    flip = np.abs(pitch) > 0.5 * np.pi
    out[..., 4] = np.where(flip, np.where(pitch > 0.0, np.pi, -np.pi) - pitch, pitch)
    out[..., 3] = wrap_angle(out[..., 3] + np.where(flip, np.pi, 0.0))
    out[..., 5] = wrap_angle(out[..., 5] + np.where(flip, np.pi, 0.0))
    return out


def on_physical_branch(pose: ArrayLike, geometry: PlatformGeometry) -> NDArray[np.bool_]:
    """Return whether each pose (..., 6) is on the physical branch, shape (...).

    The physical branch: every upper joint above its lower joint along the actuator
    (l_i,z < 0 in motion_base_ned, z down, eq. 2-69), roll and yaw in (-pi, pi],
    |pitch| < pi/2. Non-finite poses are off it. The platform mirrored below the
    base joints has every l_i,z > 0.
    """
    p = np.asarray(pose, dtype=np.float64)
    finite = np.all(np.isfinite(p), axis=-1)
    safe = np.where(finite[..., None], p, 0.0)
    up = np.all(actuator_vectors(safe, geometry)[..., 2] < 0.0, axis=-1)
    angles = ((np.abs(safe[..., 4]) < 0.5 * np.pi) & (safe[..., 3] > -np.pi)
              & (safe[..., 3] <= np.pi) & (safe[..., 5] > -np.pi) & (safe[..., 5] <= np.pi))
    return np.asarray(finite & up & angles)


# ------------------------------------------------------- inverse transformation

@dataclass(frozen=True)
class PoseSolution:
    """Result of the inverse transformation for one or many samples.

    ``pose`` (..., 6): solved pose on the physical branch (NaN where not
    converged); ``converged`` (...): bool; ``iterations`` (...): Newton steps
    taken; ``residual_m`` (...): max |length - measured length| at the last
    iterate; ``restarts``: how many samples had their warm-started solution
    discarded (off the branch or beyond the jump bound) and were solved again from
    the null pose.
    """

    pose: FloatArray
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    residual_m: FloatArray
    restarts: int = 0


def _residual_and_jacobian(pose: FloatArray, geometry: PlatformGeometry,
                           lengths2: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return f (N, 6) of eq. 3-3, the Jacobian (N, 6, 6) of 3-8 .. 3-13, lengths (N, 6).

    Jacobian columns follow the pose order [x, y, z, roll, pitch, yaw].
    """
    r = rotation_base_platform(pose[:, 3], pose[:, 4], pose[:, 5])
    dr = rotation_derivatives(pose[:, 3], pose[:, 4], pose[:, 5])
    a_c = geometry.upper_joints_platform_m
    vec = (np.einsum('njk,ik->nij', r, a_c) + pose[:, None, 0:3]
           - geometry.lower_joints_base_m)
    sq = np.einsum('nij,nij->ni', vec, vec)
    f = sq - lengths2  # eq. 3-3
    jac = np.empty(pose.shape[:1] + (6, 6))
    jac[:, :, 0:3] = 2.0 * vec  # eq. 3-8 .. 3-10
    da = np.einsum('nkjl,il->nikj', dr, a_c)  # d(B A_i,c)/d angle_k
    jac[:, :, 3:6] = 2.0 * np.einsum('nij,nikj->nik', vec, da)  # eq. 3-11 .. 3-13
    return f, jac, np.sqrt(sq)


def _newton_poses(pose: FloatArray, lengths2: FloatArray, valid: NDArray[np.bool_],
                  geometry: PlatformGeometry, tolerance_m: float, max_iterations: int
                  ) -> tuple[NDArray[np.bool_], NDArray[np.int64], FloatArray]:
    """Iterate eq. 3-2 on pose (N, 6) in place; return converged, iterations, residual."""
    n = pose.shape[0]
    converged = np.zeros(n, dtype=bool)
    iterations = np.zeros(n, dtype=np.int64)
    residual = np.full(n, np.inf)
    active = valid.copy()
    for _ in range(max_iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        f, jac, cur = _residual_and_jacobian(pose[idx], geometry, lengths2[idx])
        res = np.max(np.abs(cur - np.sqrt(lengths2[idx])), axis=1)
        residual[idx] = res
        done = res <= tolerance_m
        converged[idx[done]] = True
        active[idx[done]] = False
        todo = ~done & (iterations[idx] < max_iterations)
        active[idx[~todo]] = False
        idx, f, jac = idx[todo], f[todo], jac[todo]
        if idx.size == 0:
            break
        det_ok = np.abs(np.linalg.det(jac)) > 1e-300
        step = np.zeros_like(f)
        if np.any(det_ok):
            step[det_ok] = np.linalg.solve(jac[det_ok], f[det_ok][..., None])[..., 0]
        active[idx[~det_ok]] = False
        pose[idx] -= step  # eq. 3-2 / 3-14
        iterations[idx] += 1
        bad = ~np.all(np.isfinite(pose[idx]), axis=1)
        active[idx[bad]] = False
    return converged, iterations, residual


def solve_poses(extensions_m: ArrayLike, geometry: PlatformGeometry,
                initial_pose: ArrayLike | None = None, *, tolerance_m: float = 1e-11,
                max_iterations: int = 30, max_jump_m: float = MAX_JUMP_M,
                max_jump_rad: float = MAX_JUMP_RAD) -> PoseSolution:
    """Newton-Raphson pose from measured extensions (eq. 3-2, 3-3), vectorised.

    ``extensions_m`` (N, 6) or (6,). ``initial_pose`` broadcastable to the same
    shape (default: the null pose), normally the previous solution. A sample
    converges when every actuator length matches its measurement within
    ``tolerance_m`` at a pose on the physical branch (:func:`on_physical_branch`;
    the angles are first brought into range, :func:`canonical_pose`). A solution
    from ``initial_pose`` that is off the branch or further than ``max_jump_m`` /
    ``max_jump_rad`` from it is discarded and the sample solved again from the null
    pose (counted in ``restarts``). Extensions outside [-stroke, +stroke],
    non-finite input, a singular Jacobian or no convergence within
    ``max_iterations`` give ``converged = False`` and a NaN pose: never a guess.
    """
    ext = np.asarray(extensions_m, dtype=np.float64)
    single = ext.ndim == 1
    ext = np.atleast_2d(ext)
    n = ext.shape[0]
    warm = initial_pose is not None
    if initial_pose is None:
        pose = np.zeros((n, 6))
    else:
        pose = np.array(np.broadcast_to(np.asarray(initial_pose, dtype=np.float64),
                                        (n, 6)))
    start = pose.copy()
    lengths = ext + geometry.neutral_length_m
    valid = (np.all(np.isfinite(ext), axis=1) & np.all(np.abs(ext) <= geometry.stroke_m, axis=1)
             & np.all(np.isfinite(pose), axis=1))
    pose[~valid] = 0.0
    lengths2 = np.where(valid[:, None], lengths, geometry.neutral_length_m) ** 2
    converged, iterations, residual = _newton_poses(pose, lengths2, valid, geometry,
                                                    tolerance_m, max_iterations)
    pose[converged] = canonical_pose(pose[converged])
    converged &= on_physical_branch(pose, geometry)
    restarts = 0
    if warm:
        jump = (np.any(np.abs(pose[:, 0:3] - start[:, 0:3]) > max_jump_m, axis=1)
                | np.any(np.abs(wrap_angle(pose[:, 3:6] - start[:, 3:6])) > max_jump_rad,
                         axis=1))
        again = valid & (~converged | jump) & np.any(start != 0.0, axis=1)
        if np.any(again):
            idx = np.flatnonzero(again)
            restarts = idx.size
            cold = np.zeros((idx.size, 6))
            conv2, its2, res2 = _newton_poses(cold, lengths2[idx], np.ones(idx.size, bool),
                                              geometry, tolerance_m, max_iterations)
            cold[conv2] = canonical_pose(cold[conv2])
            conv2 &= on_physical_branch(cold, geometry)
            pose[idx] = cold
            converged[idx] = conv2
            iterations[idx] += its2
            residual[idx] = res2
    out = np.where(converged[:, None], pose, np.nan)
    if single:
        return PoseSolution(out[0], converged[0], iterations[0], residual[0], restarts)
    return PoseSolution(out, converged, iterations, residual, restarts)


def solve_pose(extensions_m: ArrayLike, geometry: PlatformGeometry,
               initial_pose: ArrayLike | None = None, *, tolerance_m: float = 1e-11,
               max_iterations: int = 30, max_jump_m: float = MAX_JUMP_M,
               max_jump_rad: float = MAX_JUMP_RAD) -> tuple[FloatArray, int]:
    """Solve one pose (6,) from six extensions; raise :class:`KinematicsError` on failure.

    Returns ``(pose, iterations)``, the pose on the physical branch. Warm-start with
    the previous pose for speed (a solution off the branch or beyond the jump bound
    restarts from the null pose, as in :func:`solve_poses`).
    """
    sol = solve_poses(np.asarray(extensions_m, dtype=np.float64).reshape(6), geometry,
                      initial_pose, tolerance_m=tolerance_m, max_iterations=max_iterations,
                      max_jump_m=max_jump_m, max_jump_rad=max_jump_rad)
    if not bool(sol.converged):
        raise KinematicsError('inverse transformation did not converge to the physical '
                              f'branch (iterations {int(sol.iterations)}, residual '
                              f'{float(sol.residual_m):.3g} m)')
    return sol.pose, int(sol.iterations)
