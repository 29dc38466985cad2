# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The scene of the motion base: plates, legs coloured by stroke use, ghost, limit bars.

Seed 2.2.3: the lower joints B_i (motion_base_ned) and upper joints A_i,c (platform
frame) of Table 2.2, the upper joints in the base frame B A_i,c + S and the extension
|B A_i,c + S - B_i| - L of each leg (eq. 2-69, 2-70); 3.3.2: the single-DOF dynamic
limits, drawn as one bar per DOF. Everything is in ``motion_base_ned`` (x forward, y
right, z down; docs/interfaces.md), metres, so a marker, a Foxglove primitive and a
frame of the report's animation are the same numbers.

A :class:`Scene` is a tuple of drawable items (line sets, triangle sets, texts), each
in a ``group`` (a marker namespace, a Foxglove entity) with an ``index`` inside it.
Groups: ``base`` (lower-joint plate and hexagon), ``platform`` (upper-joint plate,
hexagon and axes), ``legs`` (one line list of the 12 points lower joint, upper joint
of actuators 1..6, in order), ``ghost`` (the commanded platform, faint), ``limits``
(track, reachable range and value of each DOF), ``limit_labels`` and ``findings``.
A pose that is not finite or not on the physical branch
(:func:`motion_cueing.model.kinematics.on_physical_branch`) raises
:class:`BadPoseError`: it is never drawn.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
from typing import Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motion_cueing.model.kinematics import (canonical_pose, on_physical_branch,
                                            rotation_base_platform)
from motion_cueing.model.params import DOF_NAMES, PlatformGeometry

FloatArray = NDArray[np.float64]

#: Frame of every item (docs/interfaces.md): x forward, y right, z down.
BASE_FRAME = 'motion_base_ned'
#: A z-up frame for viewers that draw +z up (RViz, Foxglove): x forward, y left, z up.
DISPLAY_FRAME = 'motion_base_display'
#: Rotation of motion_base_ned in motion_base_display, (x, y, z, w): pi about x, so
#: (x, y, z) in NED is (x, -y, -z) in the display frame (a rotation, not a mirror).
DISPLAY_FROM_BASE_XYZW = (1.0, 0.0, 0.0, 0.0)

LINE_LIST = 'list'    # pairs of points, one segment each
LINE_STRIP = 'strip'  # a polyline
LINE_LOOP = 'loop'    # a closed polyline (the last point joins the first)

#: DOF whose bar is drawn upside down (z: heave up is -z, drawn up).
BAR_FLIPPED = np.array([False, False, True, False, False, False])

GROUPS = ('base', 'platform', 'legs', 'ghost', 'limits', 'limit_labels', 'findings')

# Colours, RGBA in [0, 1].
BASE_FILL = (0.42, 0.42, 0.46, 0.85)
BASE_EDGE = (0.75, 0.75, 0.78, 1.0)
PLATFORM_FILL = (0.22, 0.45, 0.85, 0.85)
PLATFORM_EDGE = (0.65, 0.8, 1.0, 1.0)
GHOST_FILL = (1.0, 1.0, 1.0, 0.12)
GHOST_EDGE = (1.0, 1.0, 1.0, 0.45)
TRACK = (0.55, 0.55, 0.58, 0.7)
TICK = (1.0, 1.0, 1.0, 1.0)
LABEL = (0.9, 0.9, 0.9, 1.0)
FINDING = (1.0, 0.6, 0.2, 1.0)
QUIET = (0.7, 0.7, 0.7, 1.0)
AXES = ((0.9, 0.15, 0.15, 1.0), (0.15, 0.8, 0.15, 1.0), (0.2, 0.4, 1.0, 1.0))
# Stroke use 0 (mid-stroke), 0.5, 1 (the usable stroke): green, yellow, red.
_USE_RGB = np.array([[0.1, 0.8, 0.2], [0.95, 0.85, 0.1], [0.9, 0.1, 0.1]])


class BadPoseError(ValueError):
    """A pose that must not be drawn: not finite or not on the physical branch."""


# ----------------------------------------------------------------------- items

@dataclass(frozen=True)
class Lines:
    """Line segments (``kind`` LINE_LIST), a polyline (LINE_STRIP) or a loop (LINE_LOOP).

    ``points_m`` (N, 3), ``colours`` (N, 4) RGBA, one per point; ``width_m`` line width.
    """

    group: str
    index: int
    kind: str
    points_m: FloatArray
    colours: FloatArray
    width_m: float


@dataclass(frozen=True)
class Triangles:
    """Filled triangles: ``points_m`` (3K, 3), three per triangle, one ``colour`` (4,)."""

    group: str
    index: int
    points_m: FloatArray
    colour: tuple[float, float, float, float]


@dataclass(frozen=True)
class Text:
    """A text facing the viewer at ``position_m`` (3,), ``height_m`` high."""

    group: str
    index: int
    position_m: FloatArray
    text: str
    colour: tuple[float, float, float, float]
    height_m: float


Item = Union[Lines, Triangles, Text]


@dataclass(frozen=True)
class PlatformState:
    """A drawable platform pose.

    ``pose`` (6,): canonical ``[x, y, z, roll, pitch, yaw]`` (m, rad);
    ``rotation`` (3, 3): B of eq. 2-17 (platform -> base); ``upper_joints_m`` (6, 3):
    B A_i,c + S in motion_base_ned; ``extensions_m`` (6,): |l_i| - L (eq. 2-70);
    ``stroke_use`` (6,): |extension| / usable stroke (0 at mid-stroke, 1 at the
    usable stroke).
    """

    pose: FloatArray
    rotation: FloatArray
    upper_joints_m: FloatArray
    extensions_m: FloatArray
    stroke_use: FloatArray


@dataclass(frozen=True)
class DofLimits:
    """Dynamic limits of one sample: ``value``, ``lower``, ``upper`` (6,), m and rad.

    ``value`` is the pose the limits belong to (the bar's tick); NaN limits (a pose
    outside the stroke) draw no reachable range.
    """

    value: FloatArray
    lower: FloatArray
    upper: FloatArray


@dataclass(frozen=True)
class Scene:
    """What to draw, in ``frame_id``; ``achieved`` / ``command``: the states drawn.

    The first ``static_count`` items are the builder's fixed parts (base, bar tracks,
    labels), the same objects in every scene of one builder.
    """

    frame_id: str
    items: tuple[Item, ...]
    achieved: PlatformState | None = None
    command: PlatformState | None = None
    static_count: int = 0  # leading items that are the same objects in every scene

    def keys(self) -> set[tuple[str, int]]:
        """Return the (group, index) of every item."""
        return {(it.group, it.index) for it in self.items}

    def group(self, name: str) -> list[Item]:
        """Return the items of group ``name`` in index order."""
        return sorted((it for it in self.items if it.group == name), key=lambda it: it.index)

    def groups(self) -> set[str]:
        """Return the names of the groups present."""
        return {it.group for it in self.items}

    def all_finite(self) -> bool:
        """Return whether every coordinate and size is finite (nothing else is drawn).

        The fixed parts were checked when they were made.
        """
        for it in self.items[self.static_count:]:
            arr = it.position_m if isinstance(it, Text) else it.points_m
            if not np.all(np.isfinite(arr)):
                return False
            if isinstance(it, Lines) and not (np.isfinite(it.width_m)
                                              and np.all(np.isfinite(it.colours))):
                return False
        return True


@dataclass(frozen=True)
class ViewLayout:
    """Where the limit bars and the texts go, and line widths (m, motion_base_ned).

    The bars stand in a row along x behind the base, DOF x first (rearmost), on the
    centre line: ``bars_x_m`` is where the yaw bar stands (None: 1.2 m behind the
    rearmost lower joint); ``bar_bottom_z_m`` None: the level of the lower joints.
    """

    bars_x_m: float | None = None
    bar_spacing_m: float = 0.8
    bar_height_m: float = 2.0
    bar_bottom_z_m: float | None = None
    findings_z_m: float = -1.4
    text_height_m: float = 0.22
    leg_width_m: float = 0.06
    edge_width_m: float = 0.03
    bar_width_m: float = 0.14
    track_width_m: float = 0.06
    tick_half_length_m: float = 0.22
    axes_length_m: float = 0.6
    max_findings: int = 6


# ----------------------------------------------------------------------- colours

def stroke_use_colour(use: ArrayLike, alpha: float = 1.0) -> FloatArray:
    """Return RGBA (..., 4) of a stroke use (...): green at 0, yellow at 0.5, red at >= 1.

    Linear between the three. Non-finite uses are red (a leg whose extension is
    unknown is not at ease).
    """
    u = np.asarray(use, dtype=np.float64)
    u = np.where(np.isfinite(u), np.clip(u, 0.0, 1.0), 1.0)[..., None]
    low = _USE_RGB[0] + (_USE_RGB[1] - _USE_RGB[0]) * (2.0 * u)
    high = _USE_RGB[1] + (_USE_RGB[2] - _USE_RGB[1]) * (2.0 * u - 1.0)
    rgb = np.where(u <= 0.5, low, high)
    return np.concatenate([rgb, np.full(rgb.shape[:-1] + (1,), float(alpha))], axis=-1)


# ----------------------------------------------------------------------- builder

def _ring_order(xy: FloatArray) -> NDArray[np.int64]:
    """Return the indices of points (6, 2) in angular order around their centroid."""
    c = xy - xy.mean(axis=0)
    return np.argsort(-np.arctan2(c[:, 1], c[:, 0]), kind='stable')


def _fan(points: FloatArray) -> FloatArray:
    """Return the triangle fan (3K, 3) of a star-shaped ring of points (K, 3)."""
    k = len(points)
    corners = np.vstack([points, points.mean(axis=0)])
    return corners[_fan_indices(k)]


def _fan_indices(k: int) -> NDArray[np.int64]:
    """Return the indices (3K,) of the fan over k ring points and their centre (index k)."""
    idx = np.empty((k, 3), dtype=np.int64)
    idx[:, 0] = k
    idx[:, 1] = np.arange(k)
    idx[:, 2] = (np.arange(k) + 1) % k
    return idx.reshape(-1)


@functools.lru_cache(maxsize=64)
def _rgba(colour: tuple[float, float, float, float], n: int) -> FloatArray:
    """Return ``colour`` repeated n times, (n, 4), read-only (one array per colour)."""
    out = np.tile(np.asarray(colour, dtype=np.float64), (n, 1))
    out.setflags(write=False)
    return out


class SceneBuilder:
    """Build scenes of one platform geometry.

    ``usable_stroke_m`` (default ``geometry.usable_stroke_m``): the extension at
    which a leg is drawn red. ``neutral_lower`` / ``neutral_upper`` (6,): the
    limits of the null pose, the extent of each DOF's bar; without them no bars.
    """

    def __init__(self, geometry: PlatformGeometry, *, usable_stroke_m: float | None = None,
                 neutral_lower: ArrayLike | None = None,
                 neutral_upper: ArrayLike | None = None,
                 layout: ViewLayout | None = None) -> None:
        self.geometry = geometry
        self.usable_stroke_m = float(usable_stroke_m if usable_stroke_m is not None
                                     else geometry.usable_stroke_m)
        if not self.usable_stroke_m > 0.0:
            raise ValueError(f'usable_stroke_m must be > 0, got {self.usable_stroke_m}')
        self.layout = layout or ViewLayout()
        lower_m = np.asarray(geometry.lower_joints_base_m, dtype=np.float64)
        self._base_order = _ring_order(lower_m[:, :2])
        self._upper_order = _ring_order(np.asarray(geometry.upper_joints_platform_m)[:, :2])
        self._neutral: tuple[FloatArray, FloatArray] | None = None
        if neutral_lower is not None and neutral_upper is not None:
            lo = np.asarray(neutral_lower, dtype=np.float64).reshape(6)
            hi = np.asarray(neutral_upper, dtype=np.float64).reshape(6)
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
                raise ValueError('neutral limits must be finite with upper > lower')
            self._neutral = (lo, hi)
        lay = self.layout
        self.bars_x_m = (float(lay.bars_x_m) if lay.bars_x_m is not None
                         else float(lower_m[:, 0].min()) - 1.2)
        self.bar_bottom_z_m = (float(lay.bar_bottom_z_m) if lay.bar_bottom_z_m is not None
                               else float(lower_m[:, 2].max()))
        self.bar_x_m = self.bars_x_m - (5 - np.arange(6)) * lay.bar_spacing_m
        self._static = self._static_items()
        if not Scene(BASE_FRAME, tuple(self._static)).all_finite():
            raise ValueError('the geometry or the layout is not finite')

    # ------------------------------------------------------------ states

    def drawable(self, poses: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Return the canonical poses, shape (N, 6), and which are drawable, shape (N,).

        Drawable: finite and on the physical branch (what :meth:`state` accepts);
        one vectorised check for every pose received between two frames.
        """
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 6)
        finite = np.all(np.isfinite(p), axis=1)
        canon = canonical_pose(np.where(finite[:, None], p, 0.0))
        ok = finite & on_physical_branch(canon, self.geometry)
        return np.where(finite[:, None], canon, np.nan), ok

    def state(self, pose: ArrayLike, *, checked: bool = False) -> PlatformState:
        """Return the drawable state of ``pose`` (6,); raise BadPoseError if it is not.

        ``checked``: the pose comes from :meth:`drawable` (canonical, drawable).
        """
        p = np.asarray(pose, dtype=np.float64).reshape(6)
        if not checked:
            if not np.all(np.isfinite(p)):
                raise BadPoseError('pose is not finite')
            p = canonical_pose(p)
            if not bool(on_physical_branch(p, self.geometry)):
                raise BadPoseError('pose is not on the physical branch (an upper joint at '
                                   'or below its lower joint)')
        rot = rotation_base_platform(p[3], p[4], p[5])
        # eq. 2-69 with this rotation (actuator_vectors would compute it again)
        vec = (self.geometry.upper_joints_platform_m @ rot.T + p[:3]
               - self.geometry.lower_joints_base_m)
        ext = np.sqrt(np.einsum('ij,ij->i', vec, vec)) - self.geometry.neutral_length_m
        return PlatformState(pose=p, rotation=rot,
                             upper_joints_m=vec + self.geometry.lower_joints_base_m,
                             extensions_m=ext, stroke_use=np.abs(ext) / self.usable_stroke_m)

    # ------------------------------------------------------------ scene

    def scene(self, achieved: PlatformState | None = None,
              command: PlatformState | None = None, limits: DofLimits | None = None,
              notes: Sequence[str] | None = None, *, finding_colour: bool = True) -> Scene:
        """Return the scene: the base always, the rest where given.

        ``notes``: lines of the findings text (None: no text; empty: "no active
        finding"); ``finding_colour``: draw them in the warning colour.
        """
        items: list[Item] = list(self._static)
        if achieved is not None:
            items += self._platform_items(achieved)
        if command is not None:
            items += self._ghost_items(command)
        if self._neutral is not None:
            value = (limits.value if limits is not None
                     else achieved.pose if achieved is not None else None)
            if value is not None:
                items += self._bar_items(value, limits)
        if notes is not None:
            lines = list(notes)[:self.layout.max_findings] or ['no active finding']
            colour = FINDING if notes and finding_colour else QUIET
            items.append(Text('findings', 0, np.array([0.0, 0.0, self.layout.findings_z_m]),
                              '\n'.join(lines), colour, self.layout.text_height_m))
        return Scene(BASE_FRAME, tuple(items), achieved, command, len(self._static))

    # ------------------------------------------------------------ parts

    def _static_items(self) -> list[Item]:
        lay = self.layout
        ring = np.asarray(self.geometry.lower_joints_base_m)[self._base_order]
        items: list[Item] = [
            Triangles('base', 0, _fan(ring), BASE_FILL),
            Lines('base', 1, LINE_LOOP, ring.copy(), _rgba(BASE_EDGE, 6), lay.edge_width_m)]
        if self._neutral is not None:
            z0, h = self.bar_bottom_z_m, lay.bar_height_m
            track = np.zeros((12, 3))
            track[:, 0] = np.repeat(self.bar_x_m, 2)
            track[0::2, 2] = z0
            track[1::2, 2] = z0 - h  # up the bar is -z
            items.append(Lines('limits', 0, LINE_LIST, track, _rgba(TRACK, 12),
                               lay.track_width_m))
            for k, name in enumerate(DOF_NAMES):
                label = name + (' (up)' if BAR_FLIPPED[k] else '')
                items.append(Text('limit_labels', k,
                                  np.array([self.bar_x_m[k], 0.0, z0 + 0.3]), label, LABEL,
                                  lay.text_height_m))
        return items

    def _platform_items(self, s: PlatformState) -> list[Item]:
        lay = self.layout
        ring = s.upper_joints_m[self._upper_order]
        legs = np.stack([self.geometry.lower_joints_base_m, s.upper_joints_m],
                        axis=1).reshape(12, 3)
        colours = np.repeat(stroke_use_colour(s.stroke_use), 2, axis=0)
        centre = s.pose[:3]
        axes = np.zeros((6, 3))
        axes[0::2] = centre
        axes[1::2] = centre + lay.axes_length_m * s.rotation.T  # rows: platform x, y, z
        axis_colours = np.repeat(np.asarray(AXES), 2, axis=0)
        return [
            Triangles('platform', 0, _fan(ring), PLATFORM_FILL),
            Lines('platform', 1, LINE_LOOP, ring, _rgba(PLATFORM_EDGE, 6), lay.edge_width_m),
            Lines('platform', 2, LINE_LIST, axes, axis_colours, lay.edge_width_m),
            Lines('legs', 0, LINE_LIST, legs, colours, lay.leg_width_m)]

    def _ghost_items(self, s: PlatformState) -> list[Item]:
        ring = s.upper_joints_m[self._upper_order]
        return [Triangles('ghost', 0, _fan(ring), GHOST_FILL),
                Lines('ghost', 1, LINE_LOOP, ring, _rgba(GHOST_EDGE, 6),
                      self.layout.edge_width_m)]

    def bar_z(self, values: ArrayLike) -> FloatArray:
        """Return the z (6,) (m, motion_base_ned) at which each DOF's value sits on its bar.

        ``values`` (6,) in m and rad. A bar spans the null pose's range of its DOF,
        the lower limit at the bottom, except z, whose bar has up at the top (its
        lower limit, heave up, is -z): the tick moves as the platform does. Values
        beyond the range are clipped to a quarter of the bar past either end.
        """
        if self._neutral is None:
            raise ValueError('no neutral limits: no bars')
        lo, hi = self._neutral
        frac = (np.asarray(values, dtype=np.float64) - lo) / (hi - lo)
        frac = np.where(BAR_FLIPPED, 1.0 - frac, frac)
        return self.bar_bottom_z_m - np.clip(frac, -0.25, 1.25) * self.layout.bar_height_m

    def _bar_items(self, value: ArrayLike, limits: DofLimits | None) -> list[Item]:
        assert self._neutral is not None
        lay = self.layout
        lo_n, hi_n = self._neutral
        v = np.asarray(value, dtype=np.float64).reshape(6)
        ticks = np.zeros((12, 3))
        ticks[0::2, 0] = self.bar_x_m - lay.tick_half_length_m
        ticks[1::2, 0] = self.bar_x_m + lay.tick_half_length_m
        ticks[:, 2] = np.repeat(self.bar_z(v), 2)
        items: list[Item] = [Lines('limits', 2, LINE_LIST, ticks, _rgba(TICK, 12),
                                   lay.edge_width_m)]
        if limits is None:
            return items
        lo = np.asarray(limits.lower, dtype=np.float64).reshape(6)
        hi = np.asarray(limits.upper, dtype=np.float64).reshape(6)
        shown = np.isfinite(lo) & np.isfinite(hi)
        if not np.any(shown):
            return items
        n = int(np.count_nonzero(shown))
        seg = np.zeros((2 * n, 3))
        seg[:, 0] = np.repeat(self.bar_x_m[shown], 2)
        seg[0::2, 2] = self.bar_z(lo)[shown]
        seg[1::2, 2] = self.bar_z(hi)[shown]
        half = 0.5 * (hi_n - lo_n)[shown]
        room = np.minimum(v[shown] - lo[shown], hi[shown] - v[shown]) / half
        colours = np.repeat(stroke_use_colour(1.0 - room), 2, axis=0)
        items.append(Lines('limits', 1, LINE_LIST, seg, colours, lay.bar_width_m))
        return items
