# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""workspace_limits_report --animation: a short GIF of the platform, legs by stroke use.

A trajectory that heaves down until the shortest leg reaches the usable stroke and
back: the GIF read back with Pillow has the asked number of frames at 20 per second,
the neutral frame has green legs and (almost) no red, the deepest frame red legs; the
still is that deepest frame; report.md and summary.json name the files.
"""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from motion_cueing.model.kinematics import actuator_extensions
from motion_cueing.model.params import load_params
from workspace_limits.report.animation import Camera, frame_indices
from workspace_limits.report.cli import main

GEOMETRY = load_params(None).platform


def _depth_at_usable_stroke() -> float:
    lo, hi = 0.0, 1.5
    for _ in range(50):
        z = 0.5 * (lo + hi)
        ext = actuator_extensions(np.array([0, 0, z, 0, 0, 0.0]), GEOMETRY)
        lo, hi = (z, hi) if ext.min() > -GEOMETRY.usable_stroke_m else (lo, z)
    return lo


def _red(img: Image.Image) -> int:
    rgb = np.asarray(img.convert('RGB')).astype(int)
    return int(np.count_nonzero((rgb[..., 0] > 190) & (rgb[..., 1] < 70) & (rgb[..., 2] < 70)))


def _green(img: Image.Image) -> int:
    rgb = np.asarray(img.convert('RGB')).astype(int)
    return int(np.count_nonzero((rgb[..., 1] > 170) & (rgb[..., 0] < 80) & (rgb[..., 2] < 110)))


def test_animation_shows_the_legs_red_at_the_usable_stroke(tmp_path, capsys):
    n = 81
    t = np.arange(n) * 0.05
    # quiescent (legs at their quiescent extension) -> the usable stroke -> back
    z0 = 0.0
    depth = _depth_at_usable_stroke() * 0.999
    z = z0 + (depth - z0) * np.sin(np.pi * np.arange(n) / (n - 1)) ** 2
    csv = tmp_path / 'poses.csv'
    rows = ['time_s,x,y,z,roll,pitch,yaw'] + [f'{float(a)!r},0.0,0.0,{float(b)!r},0.0,0.0,0.0'
                                              for a, b in zip(t, z)]
    csv.write_text('\n'.join(rows) + '\n')
    out = tmp_path / 'rep'
    assert main(['--poses-csv', str(csv), '--out', str(out), '--animation',
                 '--animation-frames', '41', '--no-perception', '--no-figures',
                 '--quiet']) == 0
    gif = Image.open(out / 'animation.gif')
    assert gif.n_frames == 41
    assert gif.info['duration'] == 50 and gif.info['loop'] == 0
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(gif.copy())
    # frame 20 of 41 is sample 40, the deepest; frame 0 the start
    assert frame_indices(n, 41)[20] == 40
    red_start, red_deep = _red(frames[0]), _red(frames[20])
    assert _green(frames[0]) > 200  # six green legs
    assert red_deep > 3 * red_start + 200, (red_start, red_deep)
    assert _green(frames[20]) < _green(frames[0]) / 3
    still = Image.open(out / 'animation_still.png')
    assert _red(still) > 3 * red_start
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['figures']['animation'] == 'animation.gif'
    assert summary['figures']['animation_still'] == 'animation_still.png'
    assert '![The platform over the recording](animation.gif)' in \
        (out / 'report.md').read_text()


def test_frames_are_taken_evenly_and_never_more_than_asked():
    assert list(frame_indices(1)) == [0]
    assert list(frame_indices(5, 150)) == [0, 1, 2, 3, 4]
    idx = frame_indices(10_000, 150)
    assert idx.size == 150 and idx[0] == 0 and idx[-1] == 9999
    assert np.all(np.diff(idx) > 0) and np.ptp(np.diff(idx)) <= 1


def test_camera_is_a_rotation_of_ned_not_a_mirror():
    # motion_base_ned has z down: up (-z) must go up the screen, forward (x) to the
    # right for a camera on the platform's right (+y) side, and that side is the near
    # one (perspective: a metre there looks longer). Up, forward and near make a
    # right-handed view: not mirrored.
    cam = Camera(np.zeros(3))
    centre, up, fwd = cam.project(np.array([[0, 0, 0], [0, 0, -1.0], [1.0, 0, 0]]))
    assert up[1] > centre[1] + 0.5 and abs(up[0] - centre[0]) < 0.2
    assert fwd[0] > centre[0] + 0.5
    near = cam.project(np.array([[0, 2.0, 0], [1.0, 2.0, 0]]))
    far = cam.project(np.array([[0, -2.0, 0], [1.0, -2.0, 0]]))
    assert np.linalg.norm(near[1] - near[0]) > np.linalg.norm(far[1] - far[0])
