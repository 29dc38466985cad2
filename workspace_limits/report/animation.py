# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The platform over a recording as a short animated picture (seed 2.2.3, 3.3.2).

The frames are the scenes of the live view (:mod:`motion_cueing.view.scene`): base and
platform plates, the legs coloured by stroke use (green at mid-stroke, red at the
usable stroke), the commanded platform as a ghost, a bar per DOF with its dynamic
limits (the report's, unfiltered) and the findings active at that time. They are drawn
with matplotlib in 2D through a fixed perspective camera on the z-up display frame
(NED turned by pi about x: a rotation, not a mirror), in painter's order by part,
which is far cheaper than mplot3d. At most ``max_frames`` frames (150) are taken
evenly from the recording and played at 20 frames per second, so a long recording
plays faster than real time (the title says how much). Writes ``animation.gif``
(Pillow), ``animation.mp4`` too where ffmpeg is installed, and
``animation_still.png``: the frame of the largest stroke use. The frames are known
before the recording is read, so :class:`AnimationFrames` keeps only their samples as
the chunks pass (:mod:`workspace_limits.io.chunks`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.kinematics import actuator_vectors
from motion_cueing.model.params import MotionCueingParams
from motion_cueing.view.scene import (BadPoseError, DofLimits, LINE_LIST, LINE_LOOP, Lines, Scene,
                                      SceneBuilder, Text, Triangles)
from workspace_limits.compute import TrajectoryLimits
from workspace_limits.io.chunks import RecordingInfo, WholeSource
from workspace_limits.io.load import Recording
from workspace_limits.report.figures import limits_rows

FloatArray = NDArray[np.float64]

MAX_FRAMES = 150
FPS = 20
#: Camera: on the platform's right, a little behind, 20 degrees up (display frame:
#: azimuth from x forward towards y left), 24 m from the middle of the scene.
AZIMUTH_DEG = -105.0
ELEVATION_DEG = 20.0
DISTANCE_M = 24.0
#: Line widths: points per metre of scene width.
POINTS_PER_M = 42.0
MAX_CAPTION_LINES = 5
ZORDER = {'base': 1, 'limits': 2, 'limit_labels': 2, 'legs': 3, 'platform': 4, 'ghost': 5,
          'findings': 6}


class Camera:
    """Perspective projection of motion_base_ned points onto the screen (u right, v up).

    ``target_ned_m`` (3,): the point at the centre of the view; screen units are metres
    at the target's distance.
    """

    def __init__(self, target_ned_m: FloatArray, *, azimuth_deg: float = AZIMUTH_DEG,
                 elevation_deg: float = ELEVATION_DEG, distance_m: float = DISTANCE_M) -> None:
        az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
        towards_camera = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                                   math.sin(el)])
        self._forward = -towards_camera
        right = np.cross(self._forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        self._screen = np.stack([right, np.cross(right, self._forward)])  # (2, 3)
        self._eye = _display(np.asarray(target_ned_m)) + distance_m * towards_camera
        self._distance_m = float(distance_m)

    def project(self, points_ned_m: FloatArray) -> FloatArray:
        """Return screen coordinates (..., 2) of points (..., 3) in motion_base_ned."""
        rel = _display(np.asarray(points_ned_m, dtype=np.float64)) - self._eye
        depth = rel @ self._forward
        return (rel @ self._screen.T) * (self._distance_m / depth)[..., None]


def _display(points_ned_m: FloatArray) -> FloatArray:
    """Return points in the z-up display frame: pi about x, (x, y, z) -> (x, -y, -z)."""
    return points_ned_m * np.array([1.0, -1.0, -1.0])


def frame_indices(n_samples: int, max_frames: int = MAX_FRAMES) -> NDArray[np.int64]:
    """Return up to ``max_frames`` sample indices evenly over ``n_samples`` (first and last)."""
    if n_samples < 1:
        return np.zeros(0, dtype=np.int64)
    n = max(1, min(int(max_frames), n_samples))
    return np.unique(np.round(np.linspace(0, n_samples - 1, n)).astype(np.int64))


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use('Agg', force=False)
    import matplotlib.pyplot as plt

    return plt


class _Painter:
    """Keeps one matplotlib artist per scene item and updates it frame by frame.

    The scene's fixed items (``static_count``) are drawn once into the background;
    :meth:`draw` returns the other artists, to be drawn over it in z order.
    """

    def __init__(self, ax: Any, camera: Camera) -> None:
        self.ax = ax
        self.camera = camera
        self.artists: dict[tuple[str, int], Any] = {}
        self.static: set[tuple[str, int]] = set()

    def draw(self, scene: Scene) -> list[Any]:
        from matplotlib.collections import LineCollection, PolyCollection

        self.static = {(it.group, it.index) for it in scene.items[:scene.static_count]}
        seen = set()
        for item in scene.items:
            key = (item.group, item.index)
            if item.group == 'findings':
                continue  # drawn as the frame's caption instead
            seen.add(key)
            art = self.artists.get(key)
            z = ZORDER.get(item.group, 3) + (0.5 if key == ('limits', 2) else 0.0)
            if isinstance(item, Triangles):
                tri = self.camera.project(item.points_m).reshape(-1, 3, 2)
                if np.allclose(tri[:, 0], tri[0, 0]):
                    tri = tri[None, :, 1]  # a fan: one polygon of its rim, no seams
                if art is None:
                    art = self.ax.add_collection(PolyCollection(
                        list(tri), facecolors=[item.colour], edgecolors='none', zorder=z))
                art.set_verts(tri)
            elif isinstance(item, Lines):
                pts, colours = item.points_m, item.colours
                if item.kind == LINE_LOOP:
                    pts, colours = np.vstack([pts, pts[:1]]), np.vstack([colours, colours[:1]])
                uv = self.camera.project(pts)
                if item.kind == LINE_LIST:
                    segs, seg_colours = uv.reshape(-1, 2, 2), colours[0::2]
                else:
                    segs, seg_colours = np.stack([uv[:-1], uv[1:]], axis=1), colours[:-1]
                if art is None:
                    art = self.ax.add_collection(LineCollection(
                        list(segs), linewidths=max(0.6, item.width_m * POINTS_PER_M),
                        capstyle='round', zorder=z))
                art.set_segments(segs)
                art.set_colors(seg_colours)
            elif isinstance(item, Text):
                u, v = self.camera.project(item.position_m)
                if art is None:
                    art = self.ax.text(u, v, '', ha='center', va='top', fontsize=7,
                                       color=item.colour, zorder=z)
                art.set_position((u, v))
                art.set_text(item.text)
            art.set_visible(True)
            self.artists[key] = art
        for key, art in self.artists.items():
            if key not in seen:
                art.set_visible(False)
        return sorted((art for key, art in self.artists.items()
                       if key in seen and key not in self.static), key=lambda a: a.get_zorder())


def _image(fig: Any) -> Any:
    """Return the figure's canvas as it is now, a PIL RGB image."""
    from PIL import Image

    return Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])


def _palette(first_rgb: Any) -> Any:
    """Return a 256-colour palette image from a frame and the stroke-use colour ramp."""
    from PIL import Image

    from motion_cueing.view.scene import stroke_use_colour

    ramp = (255 * stroke_use_colour(np.linspace(0.0, 1.0, 64))[:, :3]).astype(np.uint8)
    strip = np.repeat(np.repeat(ramp[None], 8, axis=0), 8, axis=1)  # (8, 512, 3)
    frame = np.asarray(first_rgb)
    width = max(frame.shape[1], strip.shape[1])
    canvas = np.zeros((frame.shape[0] + strip.shape[0], width, 3), dtype=np.uint8)
    canvas[:frame.shape[0], :frame.shape[1]] = frame
    canvas[frame.shape[0]:, :strip.shape[1]] = strip
    return Image.fromarray(canvas).quantize(colors=256, method=Image.Quantize.MEDIANCUT)


def _no_dither() -> Any:
    from PIL import Image

    return Image.Dither.NONE


def _findings_at(findings: Sequence[dict[str, Any]], t_s: float) -> list[str]:
    out = []
    for f in findings:
        start, end = f.get('t_s'), f.get('t_end_s')
        if start is None:
            continue
        end = start if end is None else end
        if start <= t_s <= end:
            out.append(f['kind'] + (f' ({f["dof"]})' if f.get('dof') else ''))
    return out


def _latest(signal: tuple[FloatArray, FloatArray] | None, t_s: float) -> FloatArray | None:
    if signal is None:
        return None
    times, values = signal
    k = int(np.searchsorted(times, t_s, side='right')) - 1
    return values[k] if k >= 0 else None


class AnimationFrames:
    """The samples the animation draws, collected as a recording's chunks pass.

    ``info``: the whole recording; the frames are :func:`frame_indices` of its
    ``samples_used``, so at most ``max_frames`` samples are held: per frame its time,
    pose, limits and the latest pose command at or before it (the chunk's signal
    holds that sample, :mod:`workspace_limits.io.chunks`). :meth:`add` each chunk
    with the limits of its rows, then :meth:`finish`.
    """

    def __init__(self, info: RecordingInfo, neutral_lower: FloatArray,
                 neutral_upper: FloatArray, *, max_frames: int = MAX_FRAMES) -> None:
        """Start with no frame sample."""
        self.info = info
        self.neutral_lower = np.array(neutral_lower, dtype=np.float64).reshape(6)
        self.neutral_upper = np.array(neutral_upper, dtype=np.float64).reshape(6)
        self.frames = frame_indices(info.samples_used, max_frames)
        m = self.frames.size
        self.time_s = np.full(m, np.nan)
        self.pose = np.full((m, 6), np.nan)
        self.lower = np.full((m, 6), np.nan)
        self.upper = np.full((m, 6), np.nan)
        self.command: list[FloatArray | None] = [None] * m
        self.rows = 0

    def add(self, chunk: Recording, chunk_limits: TrajectoryLimits) -> None:
        """Keep the frame samples among the chunk's rows (the next ``samples_used``)."""
        n = chunk.samples_used
        a, b = np.searchsorted(self.frames, [self.rows, self.rows + n])
        local = self.frames[a:b] - self.rows
        self.time_s[a:b] = chunk.time_s[local]
        self.pose[a:b] = chunk.pose[local]
        self.lower[a:b] = chunk_limits.lower[local]
        self.upper[a:b] = chunk_limits.upper[local]
        command = chunk.signal('pose_command')
        for j, k in zip(range(a, b), local):
            latest = _latest(command, float(chunk.time_s[k]))
            self.command[j] = None if latest is None else np.array(latest, dtype=np.float64)
        self.rows += n

    def finish(self, params: MotionCueingParams, out_dir: Path, *,
               findings: Sequence[dict[str, Any]] = (), usable_stroke_m: float | None = None
               ) -> dict[str, str]:
        """Write the animation into ``out_dir``; return {key: file name}."""
        return _write(self, params, out_dir, findings=findings, usable_stroke_m=usable_stroke_m)


def write_animation(recording: Recording, limits: TrajectoryLimits, params: MotionCueingParams,
                    out_dir: Path, *, findings: Sequence[dict[str, Any]] = (),
                    max_frames: int = MAX_FRAMES, usable_stroke_m: float | None = None
                    ) -> dict[str, str]:
    """Write the animation of ``recording`` into ``out_dir``; return {key: file name}.

    Keys: ``animation`` (the GIF), ``animation_mp4`` (where ffmpeg exists),
    ``animation_still``. :class:`AnimationFrames` fed with the recording's chunks.
    """
    source = WholeSource(recording)
    frames = AnimationFrames(source.info, limits.neutral_lower, limits.neutral_upper,
                             max_frames=max_frames)
    row = 0
    for chunk in source.chunks():
        rows = slice(row, row + chunk.samples_used)
        frames.add(chunk, limits_rows(limits, rows))
        row = rows.stop
    return frames.finish(params, out_dir, findings=findings, usable_stroke_m=usable_stroke_m)


def _write(frames: AnimationFrames, params: MotionCueingParams, out_dir: Path, *,
           findings: Sequence[dict[str, Any]], usable_stroke_m: float | None) -> dict[str, str]:
    """Draw and write the frames of :class:`AnimationFrames` (frame i: its i-th sample)."""
    from matplotlib import animation as mpl_animation

    plt = _pyplot()
    if frames.frames.size == 0:
        raise ValueError('no pose sample: nothing to animate')
    if frames.rows < frames.info.samples_used:
        raise ValueError(f'the animation needs every chunk: {frames.rows} of '
                         f'{frames.info.samples_used} pose rows fed')
    builder = SceneBuilder(params.platform, usable_stroke_m=usable_stroke_m,
                           neutral_lower=frames.neutral_lower, neutral_upper=frames.neutral_upper)
    t = frames.time_s
    count = t.size
    span_s = float(t[-1] - t[0]) if count > 1 else 0.0
    speed = span_s / ((count - 1) / FPS) if count > 1 else 1.0

    def scene_at(k: int) -> tuple[Scene, list[str], float]:
        try:
            achieved = builder.state(frames.pose[k])
        except BadPoseError:
            achieved = None
        ghost = None
        cmd = frames.command[k]
        if cmd is not None:
            try:
                ghost = builder.state(cmd)
            except BadPoseError:
                ghost = None
        lim = DofLimits(frames.pose[k], frames.lower[k], frames.upper[k])
        notes = _findings_at(findings, float(t[k]))
        use = float(np.max(achieved.stroke_use)) if achieved is not None else -1.0
        return builder.scene(achieved, ghost, lim, notes), notes, use

    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=80)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.92)
    fig.patch.set_facecolor('#202124')
    ax.set_facecolor('#202124')
    ax.set_aspect('equal')
    ax.axis('off')
    # One fixed view on the base, the bars and every upper joint of every frame.
    first, _, _ = scene_at(0)
    vectors = actuator_vectors(np.where(np.isfinite(frames.pose), frames.pose, 0.0),
                               params.platform)
    corners = np.vstack([it.points_m if not isinstance(it, Text) else it.position_m[None]
                         for it in first.items if it.group != 'findings']
                        + [(vectors + params.platform.lower_joints_base_m).reshape(-1, 3)])
    camera = Camera(0.5 * (corners.min(axis=0) + corners.max(axis=0)))
    uv = camera.project(corners)
    pad = 0.5
    ax.set_xlim(uv[:, 0].min() - pad, uv[:, 0].max() + pad)
    ax.set_ylim(uv[:, 1].min() - pad, uv[:, 1].max() + pad)
    painter = _Painter(ax, camera)
    title = fig.suptitle('', color='white', fontsize=9, x=0.02, ha='left', y=0.97)
    caption = ax.text(0.01, 0.99, '', transform=ax.transAxes, va='top', ha='left', fontsize=8,
                      color='#ff9933', zorder=7)
    ax.text(0.99, 0.01, 'legs: green at mid-stroke, red at the usable stroke; ghost: command\n'
            'bars: grey the neutral range of each DOF, colour the range reachable now, '
            'white the value', transform=ax.transAxes, ha='right', va='bottom', fontsize=6,
            color='#bbbbbb')

    moving: list[Any] = []

    def render(k: int) -> float:
        scene, notes, use = scene_at(k)
        moving[:] = painter.draw(scene) + [title, caption]
        title.set_text(f'{frames.info.name}: t = {t[k]:6.2f} s'
                       + (f'  (played {speed:.1f}x)' if count > 1 else '')
                       + f'   max stroke use {max(use, 0.0):.0%}')
        shown = notes[:MAX_CAPTION_LINES]
        if len(notes) > len(shown):
            shown.append(f'and {len(notes) - len(shown)} more')
        caption.set_text('\n'.join(shown))
        return use

    # The fixed parts are drawn once; each frame restores them and draws the rest
    # over them (matplotlib's blitting): a full redraw per frame took three times as
    # long.
    render(0)
    for art in moving:
        art.set_visible(False)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    title.set_visible(True)
    caption.set_visible(True)
    out: dict[str, str] = {}
    gif = out_dir / 'animation.gif'
    uses = []
    images = []
    palette = None
    for k in range(count):
        uses.append(render(k))
        fig.canvas.restore_region(background)
        for art in moving:
            fig.draw_artist(art)
        rgb = _image(fig)
        if palette is None:
            palette = _palette(rgb)
        # One palette for every frame (with the legs' colour ramp in it): the GIF's
        # per-frame median-cut quantization took most of the CPU time.
        images.append(rgb.quantize(palette=palette, dither=_no_dither()))
    images[0].save(gif, save_all=True, append_images=images[1:], duration=1000 // FPS,
                   loop=0)
    out['animation'] = gif.name
    if mpl_animation.writers.is_available('ffmpeg'):
        mp4 = out_dir / 'animation.mp4'
        ffmpeg = mpl_animation.FFMpegWriter(fps=FPS)
        with ffmpeg.saving(fig, str(mp4), dpi=80):
            for k in range(count):
                render(k)
                ffmpeg.grab_frame(facecolor=fig.get_facecolor())
        out['animation_mp4'] = mp4.name
    still = out_dir / 'animation_still.png'
    render(int(np.argmax(uses)))
    fig.savefig(still, dpi=110, facecolor=fig.get_facecolor())
    out['animation_still'] = still.name
    plt.close(fig)
    return out
