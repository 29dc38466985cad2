# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The scene of the motion base against independent geometry (seed 2.2.3, 3.3.2).

Leg end points are recomputed here with scipy's rotations (ZYX: yaw, pitch, roll) and
Table 2.2; stroke use from the recomputed lengths; bad poses (non-finite, the
platform mirrored below its base) must not be drawable; the bars put the value and
the limits where the neutral range says. The Foxglove form is decoded with the
protobuf package from the schema the SDK ships.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion_cueing.model.params import load_params
from motion_cueing.view.scene import (BadPoseError, DofLimits, LINE_LIST, SceneBuilder,
                                      stroke_use_colour)

GEOMETRY = load_params(None).platform


def _neutral() -> tuple[np.ndarray, np.ndarray]:
    from workspace_limits.exact import dynamic_limits_reference

    res = dynamic_limits_reference(np.zeros(6), GEOMETRY)
    return np.asarray(res.lower), np.asarray(res.upper)


def _random_poses(n: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    scale = np.array([0.3, 0.3, 0.2, 0.12, 0.12, 0.15])
    return rng.uniform(-1.0, 1.0, (n, 6)) * scale


def _expected_legs(pose: np.ndarray) -> np.ndarray:
    """Return (6, 2, 3): lower joint B_i, upper joint R A_i + S (scipy's rotation)."""
    rot = Rotation.from_euler('ZYX', [pose[5], pose[4], pose[3]]).as_matrix()
    upper = GEOMETRY.upper_joints_platform_m @ rot.T + pose[:3]
    return np.stack([GEOMETRY.lower_joints_base_m, upper], axis=1)


def test_leg_points_are_the_joints_of_the_pose():
    builder = SceneBuilder(GEOMETRY)
    for pose in _random_poses(25):
        scene = builder.scene(builder.state(pose))
        legs = scene.group('legs')
        assert len(legs) == 1 and legs[0].kind == LINE_LIST
        got = legs[0].points_m.reshape(6, 2, 3)
        np.testing.assert_allclose(got, _expected_legs(pose), atol=1e-9)


def test_stroke_use_is_extension_over_usable_stroke_and_colours_the_legs():
    builder = SceneBuilder(GEOMETRY)
    for pose in _random_poses(10, seed=3):
        state = builder.state(pose)
        legs = _expected_legs(pose)
        lengths = np.linalg.norm(legs[:, 1] - legs[:, 0], axis=1)
        ext = lengths - GEOMETRY.neutral_length_m
        np.testing.assert_allclose(state.extensions_m, ext, atol=1e-12)
        np.testing.assert_allclose(state.stroke_use, np.abs(ext) / GEOMETRY.usable_stroke_m,
                                   atol=1e-12)
        colours = builder.scene(state).group('legs')[0].colours.reshape(6, 2, 4)
        np.testing.assert_allclose(colours[:, 0], colours[:, 1])  # one colour per leg
        np.testing.assert_allclose(colours[:, 0], stroke_use_colour(state.stroke_use))


def test_colour_runs_from_green_at_mid_stroke_to_red_at_the_usable_stroke():
    use = np.linspace(0.0, 1.0, 101)
    rgba = stroke_use_colour(use)
    green, red = rgba[0], rgba[-1]
    assert green[1] > 0.7 and green[0] < 0.2 and green[2] < 0.3
    assert red[0] > 0.85 and red[1] < 0.15 and red[2] < 0.15
    # past the usable stroke (and unknown) it stays red
    np.testing.assert_allclose(stroke_use_colour([1.5, np.nan]), [red, red])
    # the red channel grows to mid-range and the green one falls after it
    assert np.all(np.diff(rgba[:51, 0]) >= 0) and np.all(np.diff(rgba[50:, 1]) <= 0)


def test_a_leg_at_the_usable_stroke_is_red_and_at_mid_stroke_green():
    builder = SceneBuilder(GEOMETRY)
    # Heave down until the shortest leg is at the usable stroke (bisection on the
    # independent lengths).
    lo, hi = 0.0, 1.5
    for _ in range(60):
        z = 0.5 * (lo + hi)
        legs = _expected_legs(np.array([0.0, 0.0, z, 0.0, 0.0, 0.0]))
        ext = np.linalg.norm(legs[:, 1] - legs[:, 0], axis=1) - GEOMETRY.neutral_length_m
        lo, hi = (z, hi) if ext.min() > -GEOMETRY.usable_stroke_m else (lo, z)
    state = builder.state([0.0, 0.0, hi, 0.0, 0.0, 0.0])
    colours = builder.scene(state).group('legs')[0].colours
    assert np.all(colours[:, 0] > 0.85) and np.all(colours[:, 1] < 0.15)
    # the pose whose extensions are all zero (mid-stroke)
    lo, hi = -1.0, 1.0
    for _ in range(60):
        z = 0.5 * (lo + hi)
        legs = _expected_legs(np.array([0.0, 0.0, z, 0.0, 0.0, 0.0]))
        ext = np.linalg.norm(legs[:, 1] - legs[:, 0], axis=1) - GEOMETRY.neutral_length_m
        lo, hi = (z, hi) if ext.mean() > 0.0 else (lo, z)
    state = builder.state([0.0, 0.0, z, 0.0, 0.0, 0.0])
    assert np.max(state.stroke_use) < 0.01
    colours = builder.scene(state).group('legs')[0].colours
    assert np.all(colours[:, 1] > 0.7) and np.all(colours[:, 0] < 0.2)


@pytest.mark.parametrize('pose, why', [
    ([np.nan, 0, 0, 0, 0, 0], 'not finite'),
    ([0, 0, 0, 0, np.inf, 0], 'not finite'),
    # the platform mirrored below its base joints: same lengths, off the branch
    ([0, 0, 2 * 2.58064, 0, 0, 0], 'physical branch'),
    ([0.2, 0, 2 * 2.58064 + 0.3, 0.1, 0, 0], 'physical branch'),
])
def test_bad_poses_are_not_drawable(pose, why):
    with pytest.raises(BadPoseError, match=why):
        SceneBuilder(GEOMETRY).state(pose)


def test_whole_turns_are_the_same_pose():
    builder = SceneBuilder(GEOMETRY)
    pose = np.array([0.1, -0.05, -0.1, 0.05, 0.08, -0.1])
    turned = pose + np.array([0, 0, 0, 2 * np.pi, 0, -2 * np.pi])
    np.testing.assert_allclose(builder.state(turned).upper_joints_m,
                               builder.state(pose).upper_joints_m, atol=1e-12)


def test_bars_put_value_and_limits_on_the_neutral_range():
    lower_n, upper_n = _neutral()
    builder = SceneBuilder(GEOMETRY, neutral_lower=lower_n, neutral_upper=upper_n)
    lay = builder.layout
    z0, h = builder.bar_bottom_z_m, lay.bar_height_m
    # At the null pose the reachable range is the whole track (up is -z).
    scene = builder.scene(builder.state(np.zeros(6)),
                          limits=DofLimits(np.zeros(6), lower_n, upper_n))
    track = scene.group('limits')[0].points_m
    seg = scene.group('limits')[1].points_m
    pairs = np.sort(seg.reshape(6, 2, 3), axis=1)  # the z bar runs top to bottom
    np.testing.assert_allclose(pairs, np.sort(track.reshape(6, 2, 3), axis=1), atol=1e-12)
    np.testing.assert_allclose(track[0::2, 2], z0)
    np.testing.assert_allclose(track[1::2, 2], z0 - h)
    ticks = scene.group('limits')[2].points_m
    frac = -lower_n / (upper_n - lower_n)  # where 0 sits on each bar
    frac[2] = 1.0 - frac[2]  # the z bar has heave up (-z) at the top
    np.testing.assert_allclose(ticks[0::2, 2], z0 - frac * h, atol=1e-12)
    np.testing.assert_allclose(ticks[0::2, 2], ticks[1::2, 2])
    # An arbitrary value and limits: heights linear in the value.
    value = np.array([0.2, -0.1, -0.3, 0.05, 0.1, -0.2])
    lower, upper = value - 0.1, value + np.array([0.3, 0.2, 0.1, 0.05, 0.1, 0.2])
    lower[1] = np.nan  # no limits for this DOF: no segment
    scene = builder.scene(builder.state(value), limits=DofLimits(value, lower, upper))
    seg = scene.group('limits')[1].points_m.reshape(5, 2, 3)
    shown = [0, 2, 3, 4, 5]

    def height(v):
        frac = (v - lower_n) / (upper_n - lower_n)
        frac[2] = 1.0 - frac[2]
        return z0 - frac * h

    np.testing.assert_allclose(seg[:, 0, 2], height(lower)[shown], atol=1e-12)
    np.testing.assert_allclose(seg[:, 1, 2], height(upper)[shown], atol=1e-12)
    ticks = scene.group('limits')[2].points_m
    np.testing.assert_allclose(ticks[0::2, 2], height(value), atol=1e-12)

    # heave up (z < 0) moves the z tick up (-z), as surge forward moves the x tick up
    def tick_z(pose):
        items = builder.scene(builder.state(pose)).group('limits')
        return next(it for it in items if it.index == 2).points_m[0::2, 2]

    rest, moved = tick_z(np.zeros(6)), tick_z([0.1, 0, -0.1, 0, 0, 0])
    assert moved[0] < rest[0] and moved[2] < rest[2]
    # room left: the DOF with the least room (relative) is the reddest
    colours = scene.group('limits')[1].colours[0::2]
    half = 0.5 * (upper_n - lower_n)[shown]
    room = np.minimum(value[shown] - lower[shown], upper[shown] - value[shown]) / half
    assert np.argmax(colours[:, 0] - colours[:, 1]) == np.argmin(room)


def test_scene_parts_follow_what_is_given():
    lower_n, upper_n = _neutral()
    builder = SceneBuilder(GEOMETRY, neutral_lower=lower_n, neutral_upper=upper_n)
    empty = builder.scene()
    assert empty.groups() == {'base', 'limits', 'limit_labels'}
    full = builder.scene(builder.state(np.zeros(6)), builder.state([0.1, 0, 0, 0, 0, 0]),
                         notes=['near_limit (pitch) since 3.0 s'])
    assert full.groups() == {'base', 'platform', 'legs', 'ghost', 'limits', 'limit_labels',
                             'findings'}
    assert full.group('findings')[0].text == 'near_limit (pitch) since 3.0 s'
    assert builder.scene(builder.state(np.zeros(6)), notes=[]).group('findings')[0].text == \
        'no active finding'
    ghost = full.group('ghost')[1].points_m
    np.testing.assert_allclose(np.sort(ghost[:, 0]), np.sort(
        _expected_legs(np.array([0.1, 0, 0, 0, 0, 0]))[:, 1, 0]), atol=1e-12)
    assert full.all_finite()


def test_scene_update_decodes_to_the_same_legs():
    pytest.importorskip('foxglove')
    from foxglove.messages import SceneUpdate

    from foxglove_client import entity, message_class, points
    from motion_cueing.view.scene_update import scene_update

    builder = SceneBuilder(GEOMETRY)
    pose = _random_poses(1, seed=11)[0]
    scene = builder.scene(builder.state(pose), builder.state(pose * 0.5), notes=['x'])
    update = scene_update(scene, 1_500_000_000_123, deleted_groups=['limits'])
    cls = message_class(SceneUpdate.get_schema().data, 'foxglove.SceneUpdate')
    decoded = cls.FromString(update.encode())
    legs = entity(decoded, 'legs')
    assert legs.frame_id == 'motion_base_ned'
    assert (legs.timestamp.seconds, legs.timestamp.nanos) == (1500, 123)
    assert len(legs.lines) == 1 and legs.lines[0].type == 2  # LINE_LIST
    np.testing.assert_allclose(points(legs.lines[0]).reshape(6, 2, 3), _expected_legs(pose),
                               atol=1e-9)
    assert len(legs.lines[0].colors) == 12
    assert [d.id for d in decoded.deletions] == ['limits']
    assert entity(decoded, 'findings').texts[0].text == 'x'
    assert {e.id for e in decoded.entities} == scene.groups()
