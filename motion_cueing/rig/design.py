# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A six-actuator rig from the numbers a builder knows: joints, checks, ranges.

The layout is the seed's (Table 2.2, Fig. 2.13): the six upper joints A_i,c lie on a
circle of radius ``platform_radius_m`` in the platform plane (A_i,z = 0, the
centroid in that plane), in three pairs centred at 0, -120 and +120 deg; the six
lower joints B_i lie on a circle of radius ``base_radius_m``, ``platform_height_m``
below (z down, motion_base_ned), in three pairs centred at +60, -60 and 180 deg.
Angles are measured from x (forward) towards y (right); the two joints of a pair
are ``*_pair_angle_deg`` apart. Actuator i joins upper joint i and lower joint i
and is numbered as in Table 2.2: 1 and 2 share the front platform pair, 1 and 6
the front-right base pair. Table 2.2 itself is radius 2.4863 m / 14.34 deg (base)
and 2.1131 m / 4.133 deg (platform), height 2.58064 m, L = 3.38 m.

Either ``neutral_length_m`` (L of eq. 2-70, the mid-stroke length) or
``platform_height_m`` may be left out (None): then the null pose is at mid-stroke
(every quiescent extension 0) and the missing one follows. The checks: the null
pose inside the usable stroke, on the physical branch and recovered by the inverse
transformation (seed 3.3.1) from its own extensions, a Jacobian far from singular,
and no two legs closer than ``leg_clearance_m`` at the null pose or at any of the
twelve single-DOF limits (the exact limits of seed 3.3.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.kinematics import (actuator_extensions, actuator_vectors,
                                            on_physical_branch, solve_poses)
from motion_cueing.model.params import ParamsError, PlatformGeometry
from workspace_limits.exact import dynamic_limits

FloatArray = NDArray[np.float64]

#: Centres of the joint pairs, deg (Table 2.2's layout).
PLATFORM_PAIR_CENTRES_DEG = (0.0, -120.0, 120.0)
BASE_PAIR_CENTRES_DEG = (60.0, -60.0, 180.0)
DOF_NAMES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')


class RigError(ValueError):
    """The rig's numbers cannot make a working six-actuator platform."""


def joint_angles_deg(pair_angle_deg: float, base: bool) -> FloatArray:
    """Return the angle of joint i (i = 1..6, index i - 1) on its circle, deg, shape (6,).

    Platform: pair k = (i - 1) // 2 centred at -120 k, the odd-numbered actuator on
    the larger angle. Base: actuators (6, 1), (2, 3), (4, 5) share a pair, centred at
    +60, -60, 180 deg; the lower-numbered of 1 and 2, 3 and 4, 5 and 6 sits
    on the side of the pair nearer its platform partner.
    """
    half = 0.5 * pair_angle_deg
    i = np.arange(6)
    if base:
        centre = 60.0 - 120.0 * ((i + 1) // 2)
        return np.asarray(centre + np.where(i % 2 == 0, -half, half), dtype=np.float64)
    return np.asarray(-120.0 * (i // 2) + np.where(i % 2 == 0, half, -half), dtype=np.float64)


@dataclass(frozen=True)
class RigDesign:
    """The builder's numbers (SI, angles in degrees); see the module docstring."""

    base_radius_m: float
    platform_radius_m: float
    base_pair_angle_deg: float
    platform_pair_angle_deg: float
    stroke_m: float
    usable_stroke_m: float
    neutral_length_m: float | None = None
    platform_height_m: float | None = None

    def __post_init__(self) -> None:
        """Check each number on its own (the layout is checked by :func:`check`)."""
        for name in ('base_radius_m', 'platform_radius_m', 'stroke_m', 'usable_stroke_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise RigError(f'{name} must be > 0, got {value}')
        for name in ('base_pair_angle_deg', 'platform_pair_angle_deg'):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < 120.0):
                raise RigError(f'{name} must be in (0, 120) deg, got {value}')
        if self.usable_stroke_m > self.stroke_m:
            raise RigError('usable_stroke_m must not exceed stroke_m')
        if self.neutral_length_m is None and self.platform_height_m is None:
            raise RigError('give neutral_length_m or platform_height_m (or both)')
        for name in ('neutral_length_m', 'platform_height_m'):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise RigError(f'{name} must be > 0, got {value}')

    def upper_joints_m(self) -> FloatArray:
        """Return A_i,c in the platform frame, m, shape (6, 3)."""
        a = np.radians(joint_angles_deg(self.platform_pair_angle_deg, base=False))
        r = self.platform_radius_m
        return np.stack([r * np.cos(a), r * np.sin(a), np.zeros(6)], axis=1)

    def _horizontal_m(self) -> FloatArray:
        """Return the horizontal joint distance of each actuator at the null pose, (6,)."""
        b = np.radians(joint_angles_deg(self.base_pair_angle_deg, base=True))
        lower = np.stack([self.base_radius_m * np.cos(b), self.base_radius_m * np.sin(b)], 1)
        return np.linalg.norm(self.upper_joints_m()[:, :2] - lower, axis=1)

    def height_m(self) -> float:
        """Return the platform height (lower joint plane below the upper one), m."""
        if self.platform_height_m is not None:
            return self.platform_height_m
        assert self.neutral_length_m is not None
        d = float(np.max(self._horizontal_m()))
        if self.neutral_length_m <= d:
            raise RigError(f'neutral_length_m {self.neutral_length_m} m cannot span the '
                           f'horizontal joint distance {d:.4f} m: no platform height')
        return math.sqrt(self.neutral_length_m ** 2 - d ** 2)

    def length_m(self) -> float:
        """Return L of eq. 2-70, m (given, or the null-pose leg length)."""
        if self.neutral_length_m is not None:
            return self.neutral_length_m
        d = float(np.max(self._horizontal_m()))
        return math.hypot(d, self.height_m())

    def lower_joints_m(self) -> FloatArray:
        """Return B_i in motion_base_ned, m, shape (6, 3) (z down: +height)."""
        b = np.radians(joint_angles_deg(self.base_pair_angle_deg, base=True))
        r = self.base_radius_m
        return np.stack([r * np.cos(b), r * np.sin(b), np.full(6, self.height_m())], axis=1)

    def geometry(self, *, da_scale_factor: float = 1.0,
                 actuator_bandwidth_radps: float = 15.71) -> PlatformGeometry:
        """Return the PlatformGeometry of the parameters file's ``platform.*`` keys."""
        try:
            return PlatformGeometry(
                upper_joints_platform_m=self.upper_joints_m(),
                lower_joints_base_m=self.lower_joints_m(), neutral_length_m=self.length_m(),
                stroke_m=self.stroke_m, usable_stroke_m=self.usable_stroke_m,
                da_scale_factor=da_scale_factor,
                actuator_bandwidth_radps=actuator_bandwidth_radps)
        except ParamsError as exc:
            raise RigError(str(exc)) from None


@dataclass(frozen=True)
class RigReport:
    """What :func:`check` found. Ranges (6,) in pose order, m / rad, at the null pose."""

    quiescent_extension_m: FloatArray
    lower_m: FloatArray
    upper_m: FloatArray
    min_leg_distance_m: float
    closest_legs: tuple[int, int]
    jacobian_condition: float
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Return whether no check failed."""
        return not self.problems


def segment_distance_m(p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray
                       ) -> float:
    """Return the shortest distance between segments p0-p1 and q0-q1 (3,), m."""
    u, v, w = p1 - p0, q1 - q0, p0 - q0
    a, b, c, d, e = u @ u, u @ v, v @ v, u @ w, v @ w
    den = a * c - b * b
    candidates: list[tuple[float, float]] = []
    if den > 1e-15:
        candidates.append((float(np.clip((b * e - c * d) / den, 0.0, 1.0)),
                           float(np.clip((a * e - b * d) / den, 0.0, 1.0))))
    # The ends against the other segment (covers parallel segments and clipping).
    for end in (0.0, 1.0):
        candidates.append((end, float(np.clip((e + b * end) / c, 0.0, 1.0))))
        candidates.append((float(np.clip((b * end - d) / a, 0.0, 1.0)), end))
    return min(float(np.linalg.norm(w + s * u - t * v)) for s, t in candidates)


def leg_distances_m(pose: FloatArray, geometry: PlatformGeometry) -> tuple[float, tuple[int, int]]:
    """Return the smallest distance between two legs at ``pose`` and which (1-based)."""
    lower = geometry.lower_joints_base_m
    upper = lower + actuator_vectors(pose, geometry)
    best = (math.inf, (0, 0))
    for i in range(6):
        for j in range(i + 1, 6):
            dist = segment_distance_m(lower[i], upper[i], lower[j], upper[j])
            best = min(best, (dist, (i + 1, j + 1)))
    return best


def _jacobian_condition(geometry: PlatformGeometry) -> float:
    """Return the condition number of d(extensions)/d(pose) at the null pose."""
    h = 1e-6
    jac = np.empty((6, 6))
    for k in range(6):
        step = np.zeros(6)
        step[k] = h
        jac[:, k] = (actuator_extensions(step, geometry)
                     - actuator_extensions(-step, geometry)) / (2 * h)
    return float(np.linalg.cond(jac))


def check(g: PlatformGeometry, leg_clearance_m: float = 0.05) -> RigReport:
    """Check a rig (module docstring) and return the single-DOF ranges at the null pose."""
    null = np.zeros(6)
    problems = []
    q = actuator_extensions(null, g)
    if np.max(np.abs(q)) > g.usable_stroke_m:
        problems.append(f'the null pose needs extensions up to {np.max(np.abs(q)):.4f} m, '
                        f'beyond the usable stroke {g.usable_stroke_m} m')
    if not bool(on_physical_branch(null, g)):
        problems.append('the null pose is not on the physical branch (an upper joint not '
                        'above its lower joint)')
    sol = solve_poses(q, g)
    if not (bool(sol.converged) and np.max(np.abs(sol.pose)) < 1e-9):
        problems.append('the inverse transformation does not return the null pose from its '
                        'own extensions')
    cond = _jacobian_condition(g)
    if not cond < 1e6:
        problems.append(f'the layout is (nearly) singular at the null pose: Jacobian '
                        f'condition {cond:.3g}')
    limits = dynamic_limits(null, g)
    lower, upper = np.asarray(limits.lower), np.asarray(limits.upper)
    poses = [null]
    if bool(limits.feasible):
        for k in range(6):
            for value in (lower[k], upper[k]):
                pose = null.copy()
                pose[k] = value
                poses.append(pose)
    dist, pair = min(leg_distances_m(p, g) for p in poses)
    if dist < leg_clearance_m:
        problems.append(f'legs {pair[0]} and {pair[1]} come within {dist:.4f} m of each other '
                        f'(leg clearance {leg_clearance_m} m)')
    return RigReport(quiescent_extension_m=q, lower_m=lower, upper_m=upper,
                     min_leg_distance_m=dist, closest_legs=pair, jacobian_condition=cond,
                     problems=problems)
