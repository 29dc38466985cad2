# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Load a platform trajectory for the limit report (seed 3.4.1, Figs. 3.9 .. 3.11).

Inputs (docs/interfaces.md "Offline limit report"): a rosbag2 recording (the pose from
``motion/platform_pose``, else from ``motion/actuator_feedback`` through the batch
inverse transformation of seed 3.3.1), a poses CSV, an extensions CSV, or one
static pose. The optional topics the evaluation uses (commands, aircraft input,
cueing diagnostics) are read when present. Samples that cannot be used
(non-finite, inverse transformation not converged) are dropped and counted, never
interpolated. Load only: no limits, no plots here (STYLE.md habit 9).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable
import warnings

import numpy as np
from numpy.typing import NDArray

from motion_cueing.model.params import PlatformGeometry
from workspace_limits.io.reader import (ACTUATOR_NAMES, CHUNK_MESSAGES, IMU, JOINT_STATE,
                                        match_topic, POSE_STAMPED, read_bag_topics,
                                        ReportInputError, Series, VECTOR3_STAMPED)
from workspace_limits.io.timeline import check_timeline

FloatArray = NDArray[np.float64]

__all__ = ['Recording', 'ReportInputError', 'Series', 'load_bag', 'load_poses_csv',
           'load_extensions_csv', 'static_pose', 'quaternion_to_euler', 'POSE_TOPIC',
           'EXTENSIONS_TOPIC']

POSE_TOPIC = 'motion/platform_pose'
EXTENSIONS_TOPIC = 'motion/actuator_feedback'
POSE_COLUMNS = ('time_s', 'x', 'y', 'z', 'roll', 'pitch', 'yaw')
EXTENSION_COLUMNS = ('time_s',) + ACTUATOR_NAMES
_POSE_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')
#: Pose columns of motion_cueing_offline's signals.csv
#: (motion_cueing.offline.simulation.csv_columns).
SIGNALS_CSV_POSE = ('time_s',) + tuple(
    f'pose_{d}_{u}' for d, u in zip(POSE_COLUMNS[1:], _POSE_UNITS))
#: Optional signal columns of a poses CSV (both forms): key -> columns.
CSV_SIGNAL_COLUMNS = {
    'pose_command': tuple(f'pose_command_{d}_{u}'
                          for d, u in zip(POSE_COLUMNS[1:], _POSE_UNITS)),
    'tilt_target': ('tilt_target_roll_rad', 'tilt_target_pitch_rad'),
    'extensions_command': tuple(f'extension_command_{i}_m' for i in range(1, 7)),
}

# Optional topics: key -> (relative topic name, message type, joint names).
OPTIONAL_TOPICS: dict[str, tuple[str, str, tuple[str, ...] | None]] = {
    'pose_command': ('motion/platform_command', POSE_STAMPED, None),
    'extensions_command': ('motion/actuator_command', JOINT_STATE, ACTUATOR_NAMES),
    'imu': ('aircraft/imu', IMU, None),
    'pilot_specific_force': ('aircraft/pilot_specific_force', VECTOR3_STAMPED, None),
    'angular_acceleration': ('aircraft/angular_acceleration', VECTOR3_STAMPED, None),
    'centroid_specific_force': ('motion/diagnostics/centroid_specific_force',
                                VECTOR3_STAMPED, None),
    'scaled_input': ('motion/diagnostics/scaled_input', IMU, None),
    'platform_acceleration': ('motion/diagnostics/platform_acceleration',
                              VECTOR3_STAMPED, None),
    'tilt_target': ('motion/diagnostics/tilt_target', VECTOR3_STAMPED, None),
    'tilt_rate': ('motion/diagnostics/tilt_rate', VECTOR3_STAMPED, None),
}


@dataclass
class Recording:
    """A trajectory ready for the limits, with the signals that explain it.

    ``time_s`` (N,): seconds since the first sample of the pose source (header stamp
    minus the first one); ``pose`` (N, 6): ``[x, y, z, roll, pitch, yaw]`` (m, rad)
    of the usable samples only. ``t0_ns``: stamp of the first sample (0 for CSV).
    ``skipped``: dropped samples by reason. The optional series are on the same
    time axis (``time_s`` = stamp - ``t0_ns``): ``extensions`` (feedback, m),
    ``pose_command`` (N, 6), ``extensions_command``, ``imu`` (f_x, f_y, f_z, P, Q,
    R), ``centroid_specific_force``, ``scaled_input`` (6), ``platform_acceleration``
    (3), ``tilt_target`` (roll, pitch, rad), ``tilt_rate`` (roll, pitch, rad/s: the tilt
    coordination's part of the commanded attitude rate).
    """

    name: str
    kind: str  # 'bag', 'poses_csv', 'extensions_csv', 'pose'
    source: str  # topic or file the poses came from
    time_s: FloatArray
    pose: FloatArray
    t0_ns: int = 0
    total_samples: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    topics: dict[str, str] = field(default_factory=dict)
    signals: dict[str, tuple[FloatArray, FloatArray]] = field(default_factory=dict)
    timeline: dict[str, Any] = field(default_factory=dict)  # timeline.check_timeline
    #: Of a chunk (workspace_limits.io.chunks): the times [lo, hi) whose signal samples
    #: are this chunk's own (each sample is own to exactly one chunk); whole: all.
    span_s: tuple[float, float] = (-np.inf, np.inf)

    @property
    def samples_used(self) -> int:
        """Return the number of usable pose samples."""
        return int(self.pose.shape[0])

    def signal(self, key: str) -> tuple[FloatArray, FloatArray] | None:
        """Return ``(time_s (M,), values (M, k))`` of an optional signal, or None."""
        return self.signals.get(key)


# ------------------------------------------------------------------ conversions

def quaternion_to_euler(q_xyzw: FloatArray) -> FloatArray:
    """Return [roll, pitch, yaw] (rad, (N, 3)) of quaternions (N, 4) in ROS order.

    Inverse of R = B_psi B_theta B_phi (eq. 2-17, ZYX). The quaternion is
    normalised first; a zero or non-finite one gives NaN.
    """
    q = np.asarray(q_xyzw, dtype=np.float64)
    norm = np.sqrt(np.einsum('ni,ni->n', q, q))
    with np.errstate(invalid='ignore', divide='ignore'):
        q = q / np.where(norm > 1e-12, norm, np.nan)[:, None]
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def poses_from_pose_stamped(values: FloatArray) -> FloatArray:
    """Return poses (N, 6) from PoseStamped values (N, 7: x, y, z, qx, qy, qz, qw)."""
    return np.concatenate([values[:, 0:3], quaternion_to_euler(values[:, 3:7])], axis=1)


def poses_from_extensions(extensions_m: FloatArray, geometry: PlatformGeometry
                          ) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Return (poses (N, 6), converged (N,)) by the batch inverse transformation.

    Uses :func:`workspace_limits.batch_fk.solve_trajectory` (warm-started along the
    trajectory) when available, else :func:`motion_cueing.model.kinematics.solve_poses`.
    """
    ext = np.asarray(extensions_m, dtype=np.float64)
    if ext.shape[0] == 0:
        return np.zeros((0, 6)), np.zeros(0, dtype=bool)
    try:
        from workspace_limits.batch_fk import solve_trajectory
    except ImportError:
        from motion_cueing.model.kinematics import solve_poses

        sol = solve_poses(ext, geometry)
    else:
        sol = solve_trajectory(ext, geometry)
    converged = np.asarray(sol.converged, dtype=bool) & np.all(np.isfinite(sol.pose), axis=1)
    return np.asarray(sol.pose, dtype=np.float64), converged


def _finish_poses(name: str, kind: str, source: str, t_ns_or_s: FloatArray, pose: FloatArray,
                  extensions: FloatArray | None, geometry: PlatformGeometry,
                  t0: float) -> Recording:
    """Drop unusable samples (counted) and build the recording; times in s after t0."""
    n = pose.shape[0] if extensions is None else extensions.shape[0]
    skipped = {'non_finite': 0, 'fk_not_converged': 0}
    time_s = np.asarray(t_ns_or_s, dtype=np.float64) - t0
    if extensions is not None:
        finite = np.all(np.isfinite(extensions), axis=1) & np.isfinite(time_s)
        pose = np.full((n, 6), np.nan)
        solved, converged = poses_from_extensions(extensions[finite], geometry)
        pose[finite] = solved
        ok = np.zeros(n, dtype=bool)
        ok[finite] = converged
        skipped['non_finite'] = int(np.count_nonzero(~finite))
        skipped['fk_not_converged'] = int(np.count_nonzero(finite & ~ok))
    else:
        ok = np.all(np.isfinite(pose), axis=1) & np.isfinite(time_s)
        skipped['non_finite'] = int(np.count_nonzero(~ok))
    backwards = np.flatnonzero(np.diff(time_s[ok]) < 0.0)
    if backwards.size:
        raise ReportInputError(f'{source}: time_s must not decrease (it does after '
                               f'{time_s[ok][backwards[0]]} s)')
    return Recording(name=name, kind=kind, source=source, time_s=time_s[ok], pose=pose[ok],
                     total_samples=int(n), skipped=skipped)


# -------------------------------------------------------------------------- bags

def bag_topics_plan(path: Path, source: str, pose_topic: str | None,
                    extensions_topic: str | None
                    ) -> tuple[dict[str, tuple[str, tuple[str, ...] | None]],
                               Callable[[dict[str, str]], dict[str, str]], dict[str, str]]:
    """Return (wanted, resolve, decided) for :func:`read_bag_topics` of a report's bag.

    ``resolve(topics)`` picks the pose source and the optional topics and raises
    :class:`ReportInputError` naming what is missing; it records the source it chose
    in ``decided['source']`` (``'pose'`` or ``'extensions'``).
    """
    if source not in ('auto', 'pose', 'extensions'):
        raise ReportInputError(f'--source must be pose or extensions, got {source!r}')
    pose_name = pose_topic or POSE_TOPIC
    ext_name = extensions_topic or EXTENSIONS_TOPIC
    wanted: dict[str, tuple[str, tuple[str, ...] | None]] = {
        'pose': (POSE_STAMPED, None), 'extensions': (JOINT_STATE, ACTUATOR_NAMES)}
    wanted.update({k: (v[1], v[2]) for k, v in OPTIONAL_TOPICS.items()})
    decided: dict[str, str] = {}

    def resolve(topics: dict[str, str]) -> dict[str, str]:
        listing = ', '.join(f'{t} [{m}]' for t, m in sorted(topics.items())) or 'none'
        pose_t = match_topic(pose_name, topics)
        ext_t = match_topic(ext_name, topics)
        # A topic the user named must be there: no silent fallback to the other source.
        for named, hit, option in ((pose_topic, pose_t, '--pose-topic'),
                                   (extensions_topic, ext_t, '--extensions-topic')):
            if named and hit is None:
                raise ReportInputError(f'{path}: {option} {named} is not in the bag; '
                                       f'topics: {listing}')
        if source == 'pose' and pose_t is None:
            raise ReportInputError(f'{path}: no pose topic {pose_name}; topics: {listing}')
        if source == 'extensions' and ext_t is None:
            raise ReportInputError(f'{path}: no extensions topic {ext_name}; '
                                   f'topics: {listing}')
        if pose_t is None and ext_t is None:
            raise ReportInputError(f'{path}: no usable topic ({pose_name} or {ext_name}); '
                                   f'topics: {listing}')
        use_pose = source == 'pose' or (source == 'auto' and pose_t is not None)
        chosen = {'pose': pose_t} if use_pose else {'extensions': ext_t}
        if use_pose and ext_t is not None:
            chosen['extensions'] = ext_t  # feedback for the stroke figure
        decided['source'] = 'pose' if use_pose else 'extensions'
        for key, (rel, _, _) in OPTIONAL_TOPICS.items():
            topic = match_topic(rel, topics)
            if topic is not None and topic not in chosen.values():
                chosen[key] = topic
        return {k: v for k, v in chosen.items() if v is not None}

    return wanted, resolve, decided


def load_bag(path: str | Path, geometry: PlatformGeometry, *, source: str = 'auto',
             pose_topic: str | None = None, extensions_topic: str | None = None,
             chunk_messages: int = CHUNK_MESSAGES, bulk: bool = True) -> Recording:
    """Load a rosbag2 recording (directory, or a single .mcap / .db3 file).

    ``source``: ``'auto'`` (pose topic if the bag has it, else extensions),
    ``'pose'`` or ``'extensions'``. Raises :class:`ReportInputError` naming the
    problem (missing path, not a bag, no usable topic with the bag's topics listed,
    corrupt file, malformed message). ``chunk_messages``: how many raw messages are
    held before they are parsed; ``bulk``: finished MCAP files read in bulk
    (:mod:`workspace_limits.io.mcap_scan`). The recording depends on neither.
    """
    path = Path(path)
    wanted, resolve, decided = bag_topics_plan(path, source, pose_topic, extensions_topic)
    topics, series = read_bag_topics(path, wanted, resolve, chunk_messages=chunk_messages,
                                     bulk=bulk)
    backwards: dict[str, int] = {}
    for key, s in list(series.items()):  # keep the monotonic part (timeline.py)
        if s.in_order is not None and not np.all(s.in_order):
            backwards[s.topic] = int(np.count_nonzero(~s.in_order))
            series[key] = Series(s.topic, s.t_ns[s.in_order], s.values[s.in_order],
                                 s.in_order[s.in_order])
    main = series['pose'] if decided['source'] == 'pose' else series['extensions']
    if main.t_ns.size == 0:
        if source == 'auto' and decided['source'] == 'pose' and 'extensions' in series \
                and series['extensions'].t_ns.size:
            # An empty pose topic (IK node not running): use the feedback instead.
            return load_bag(path, geometry, source='extensions', pose_topic=pose_topic,
                            extensions_topic=extensions_topic, chunk_messages=chunk_messages,
                            bulk=bulk)
        raise ReportInputError(f'{path}: topic {main.topic} has no messages')
    t0 = int(main.t_ns[0])
    t_rel = (main.t_ns - t0).astype(np.float64) * 1e-9
    name = path.stem if path.is_file() else path.name
    if decided['source'] == 'pose':
        rec = _finish_poses(name, 'bag', main.topic, t_rel,
                            poses_from_pose_stamped(main.values), None, geometry, 0.0)
    else:
        rec = _finish_poses(name, 'bag', main.topic, t_rel, np.zeros((0, 6)),
                            main.values, geometry, 0.0)
        rec.signals['extensions'] = (t_rel, main.values)
    rec.t0_ns = t0
    rec.topics = topics
    dropped = backwards.get(main.topic, 0)
    rec.skipped['stamp_backwards'] = dropped
    rec.total_samples += dropped
    rec.timeline = check_timeline(rec.time_s, backwards)
    for key, s in series.items():
        if key in ('pose', 'extensions'):
            continue
        t_s = (s.t_ns - t0).astype(np.float64) * 1e-9
        values = poses_from_pose_stamped(s.values) if key == 'pose_command' else s.values
        if key in ('tilt_target', 'tilt_rate'):
            values = values[:, 0:2]
        rec.signals[key] = (t_s, values)
    if decided['source'] == 'pose' and 'extensions' in series:
        s = series['extensions']
        rec.signals['extensions'] = ((s.t_ns - t0).astype(np.float64) * 1e-9, s.values)
    return rec


# --------------------------------------------------------------------------- CSV

def _read_csv_table(path: Path) -> tuple[list[str], FloatArray]:
    """Return (header names, data (N, columns)) of a numeric CSV file with a header row."""
    if not path.exists():
        raise ReportInputError(f'{path} does not exist')
    if not path.is_file():
        raise ReportInputError(f'{path} is not a file')
    try:
        with path.open('r', encoding='utf-8') as stream:
            header = stream.readline()
            with warnings.catch_warnings():  # "no data" is reported below, as an error
                warnings.simplefilter('ignore', UserWarning)
                data = np.loadtxt(stream, delimiter=',', dtype=np.float64, ndmin=2)
    except UnicodeDecodeError:
        raise ReportInputError(f'{path} is not a text CSV file') from None
    except ValueError as exc:
        text = str(exc).splitlines()[0]
        raise ReportInputError(f'{path}: bad cell (not a number?): {text}') from None
    except OSError as exc:
        raise ReportInputError(f'cannot read {path}: {exc.strerror}') from None
    names = [h.strip() for h in header.strip().split(',')] if header.strip() else []
    return names, data


def _columns(path: Path, names: list[str], data: FloatArray, columns: tuple[str, ...],
             expected: str) -> FloatArray:
    """Return the named columns (N, len(columns)); errors name what was expected."""
    missing = [c for c in columns if c not in names]
    if missing:
        shown = ', '.join(missing[:4]) + (f' and {len(missing) - 4} more'
                                          if len(missing) > 4 else '')
        raise ReportInputError(f'{path}: expected columns {expected} (missing {shown}; the '
                               f'header has {len(names)} columns)')
    if data.size == 0:
        raise ReportInputError(f'{path}: no data rows')
    if data.shape[1] != len(names):
        raise ReportInputError(f'{path}: {data.shape[1]} values per row but '
                               f'{len(names)} header columns')
    return data[:, [names.index(c) for c in columns]]


def _read_csv(path: Path, columns: tuple[str, ...]) -> FloatArray:
    """Return the named columns (N, len(columns)) of a CSV file with a header row."""
    names, data = _read_csv_table(path)
    return _columns(path, names, data, columns, ','.join(columns))


def load_poses_csv(path: str | Path, geometry: PlatformGeometry) -> Recording:
    """Load a trajectory CSV: ``time_s,x,y,z,roll,pitch,yaw`` (m, rad), or signals.csv.

    The offline simulation's ``signals.csv`` (``motion_cueing_offline``) is read
    through its ``pose_*`` columns; then, as in any poses CSV that has them, the
    ``pose_command_*`` (commanded pose), ``tilt_target_roll_rad,tilt_target_pitch_rad``
    and ``extension_command_<i>_m`` columns become the signals the tilt and tracking
    criteria need.
    """
    path = Path(path)
    names, data = _read_csv_table(path)
    plain = sum(c in names for c in POSE_COLUMNS[1:])
    signals = sum(c in names for c in SIGNALS_CSV_POSE[1:])
    use = SIGNALS_CSV_POSE if signals > plain else POSE_COLUMNS  # the nearer form
    expected = (f'{",".join(POSE_COLUMNS)} (or signals.csv\'s time_s,'
                f'{SIGNALS_CSV_POSE[1]},...,{SIGNALS_CSV_POSE[-1]})')
    table = _columns(path, names, data, use, expected)
    t0 = float(table[0, 0]) if np.isfinite(table[0, 0]) else 0.0
    rec = _finish_poses(path.stem, 'poses_csv', str(path), table[:, 0], table[:, 1:7], None,
                        geometry, t0)
    rec.timeline = check_timeline(rec.time_s, {})
    t_rel = table[:, 0] - t0
    for key, cols in CSV_SIGNAL_COLUMNS.items():
        if all(c in names for c in cols):
            values = data[:, [names.index(c) for c in cols]]
            keep = np.all(np.isfinite(values), axis=1) & np.isfinite(t_rel)
            rec.signals[key] = (t_rel[keep], values[keep])
    return rec


def load_extensions_csv(path: str | Path, geometry: PlatformGeometry) -> Recording:
    """Load extensions CSV ``time_s,actuator_1..actuator_6`` (m) and solve the poses."""
    path = Path(path)
    data = _read_csv(path, EXTENSION_COLUMNS)
    t0 = float(data[0, 0]) if np.isfinite(data[0, 0]) else 0.0
    rec = _finish_poses(path.stem, 'extensions_csv', str(path), data[:, 0], np.zeros((0, 6)),
                        data[:, 1:7], geometry, t0)
    rec.signals['extensions'] = (data[:, 0] - t0, data[:, 1:7])
    rec.timeline = check_timeline(rec.time_s, {})
    return rec


def static_pose(values: list[float] | FloatArray) -> Recording:
    """Return a one-sample recording of a static pose ``[x, y, z, roll, pitch, yaw]``."""
    pose = np.asarray(values, dtype=np.float64).reshape(-1)
    if pose.shape != (6,):
        raise ReportInputError(f'--pose needs 6 values X Y Z ROLL PITCH YAW, got {pose.size}')
    if not np.all(np.isfinite(pose)):
        raise ReportInputError('--pose values must be finite numbers')
    return Recording(name='pose', kind='pose', source='--pose', time_s=np.zeros(1),
                     pose=pose[None, :], total_samples=1,
                     skipped={'non_finite': 0, 'fk_not_converged': 0})
