# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Write arrays as a rosbag2 recording with the project's topics (docs/interfaces.md).

For tests, benchmarks and users who want to turn an offline run (seed 3.4.2,
:func:`motion_cueing.offline.simulation.run_case`) or another simulator's log into a bag
the report and the ROS tools can read. Uses rosbags' writer and its Jazzy type
store; no ROS installation needed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from workspace_limits.io.reader import (ACTUATOR_NAMES, IMU, JOINT_STATE, POSE_STAMPED,
                                        VECTOR3_STAMPED)

FloatArray = NDArray[np.float64]
BASE_FRAME = 'motion_base_ned'
BODY_FRAME = 'aircraft_body_frd'


def euler_to_quaternion(rpy_rad: FloatArray) -> FloatArray:
    """Return quaternions (N, 4, ROS order x, y, z, w) of [roll, pitch, yaw] (N, 3).

    R = B_psi B_theta B_phi (eq. 2-17, ZYX).
    """
    rpy = np.asarray(rpy_rad, dtype=np.float64)
    cr, sr = np.cos(rpy[:, 0] / 2), np.sin(rpy[:, 0] / 2)
    cp, sp = np.cos(rpy[:, 1] / 2), np.sin(rpy[:, 1] / 2)
    cy, sy = np.cos(rpy[:, 2] / 2), np.sin(rpy[:, 2] / 2)
    return np.stack([sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=1)


class BagWriter:
    """Collect stamped arrays per topic, then :meth:`write` them to a bag.

    ``add_*`` take ``t_ns`` (M,) int64 header stamps (also the bag receive time)
    and values (M, k) in SI units.
    """

    def __init__(self) -> None:
        """Start an empty recording."""
        self._topics: list[tuple[str, str, NDArray[np.int64], FloatArray, str]] = []

    def add_pose(self, topic: str, t_ns: Any, pose: Any) -> None:
        """Add geometry_msgs/PoseStamped of poses (M, 6) [x, y, z, roll, pitch, yaw]."""
        self._topics.append((topic, POSE_STAMPED, np.asarray(t_ns, dtype=np.int64),
                             np.asarray(pose, dtype=np.float64), BASE_FRAME))

    def add_joints(self, topic: str, t_ns: Any, extensions_m: Any) -> None:
        """Add sensor_msgs/JointState of actuator_1..6 extensions (M, 6), m."""
        self._topics.append((topic, JOINT_STATE, np.asarray(t_ns, dtype=np.int64),
                             np.asarray(extensions_m, dtype=np.float64), ''))

    def add_vector3(self, topic: str, t_ns: Any, values: Any,
                    frame_id: str = BASE_FRAME) -> None:
        """Add geometry_msgs/Vector3Stamped of (M, 3) values."""
        self._topics.append((topic, VECTOR3_STAMPED, np.asarray(t_ns, dtype=np.int64),
                             np.asarray(values, dtype=np.float64), frame_id))

    def add_imu(self, topic: str, t_ns: Any, f_mps2: Any, omega_radps: Any) -> None:
        """Add sensor_msgs/Imu: linear_acceleration (M, 3), angular_velocity (M, 3)."""
        values = np.concatenate([np.asarray(f_mps2, dtype=np.float64),
                                 np.asarray(omega_radps, dtype=np.float64)], axis=1)
        self._topics.append((topic, IMU, np.asarray(t_ns, dtype=np.int64), values,
                             BODY_FRAME))

    def write(self, path: str | Path, *, storage: str = 'mcap') -> Path:
        """Write the bag directory ``path`` (must not exist); storage mcap or sqlite3."""
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores

        ts = get_typestore(Stores.ROS2_JAZZY)
        types = ts.types
        time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
        plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
        events: list[tuple[int, int, int]] = []
        for ti, (_, _, t_ns, _, _) in enumerate(self._topics):
            events.extend((int(t), ti, i) for i, t in enumerate(t_ns))
        events.sort()
        path = Path(path)
        with Writer(path, version=9, storage_plugin=plugin) as writer:
            conns = [writer.add_connection(topic, msgtype, typestore=ts)
                     for topic, msgtype, _, _, _ in self._topics]
            for t, ti, i in events:
                topic, msgtype, _, values, frame = self._topics[ti]
                header = header_t(stamp=time_t(sec=t // 1_000_000_000,
                                               nanosec=t % 1_000_000_000), frame_id=frame)
                msg = _message(types, msgtype, header, values[i])
                writer.write(conns[ti], t, ts.serialize_cdr(msg, msgtype))
        return path


def _message(types: Any, msgtype: str, header: Any, row: FloatArray) -> Any:
    vec3 = types['geometry_msgs/msg/Vector3']
    if msgtype == POSE_STAMPED:
        q = euler_to_quaternion(row[None, 3:6])[0]
        pose = types['geometry_msgs/msg/Pose'](
            position=types['geometry_msgs/msg/Point'](x=row[0], y=row[1], z=row[2]),
            orientation=types['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3]))
        return types[POSE_STAMPED](header=header, pose=pose)
    if msgtype == JOINT_STATE:
        empty = np.zeros(0, dtype=np.float64)
        return types[JOINT_STATE](header=header, name=list(ACTUATOR_NAMES),
                                  position=np.array(row, dtype=np.float64),
                                  velocity=empty, effort=empty)
    if msgtype == VECTOR3_STAMPED:
        return types[VECTOR3_STAMPED](header=header,
                                      vector=vec3(x=row[0], y=row[1], z=row[2]))
    cov = np.zeros(9, dtype=np.float64)
    ocov = cov.copy()
    ocov[0] = -1.0
    return types[IMU](header=header,
                      orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0,
                                                                        w=1.0),
                      orientation_covariance=ocov,
                      angular_velocity=vec3(x=row[3], y=row[4], z=row[5]),
                      angular_velocity_covariance=cov,
                      linear_acceleration=vec3(x=row[0], y=row[1], z=row[2]),
                      linear_acceleration_covariance=cov.copy())


def simulation_to_bag(result: Any, path: str | Path, *, storage: str = 'mcap',
                      t0_ns: int = 1_000_000_000, pose: bool = True,
                      extensions: bool = True, pilot_specific_force: bool = False) -> Path:
    """Write a :class:`motion_cueing.offline.simulation.SimulationResult` with the node topics.

    Topics: aircraft/imu, motion/platform_command, motion/actuator_command,
    motion/actuator_feedback (if ``extensions``), motion/platform_pose (if ``pose``;
    samples whose inverse transformation failed are left out) and the diagnostics
    centroid_specific_force, scaled_input, platform_acceleration, tilt_target and
    tilt_rate (when the result has it), all stamped with the input sample's time;
    with ``pilot_specific_force`` also aircraft/pilot_specific_force (the result's
    ``f_pilot``, as a flight publisher sends it).
    """
    t_ns = t0_ns + np.round(np.asarray(result.time_s) * 1e9).astype(np.int64)
    w = BagWriter()
    w.add_imu('/aircraft/imu', t_ns, result.f_cg, result.omega_body)
    if pilot_specific_force and getattr(result, 'f_pilot', None) is not None:
        w.add_vector3('/aircraft/pilot_specific_force', t_ns, result.f_pilot, BODY_FRAME)
    w.add_pose('/motion/platform_command', t_ns, result.pose_command)
    w.add_joints('/motion/actuator_command', t_ns, result.extensions_command)
    if extensions:
        w.add_joints('/motion/actuator_feedback', t_ns, result.extensions_feedback)
    if pose:
        ok = np.all(np.isfinite(result.pose), axis=1)
        w.add_pose('/motion/platform_pose', t_ns[ok], result.pose[ok])
    w.add_vector3('/motion/diagnostics/centroid_specific_force', t_ns, result.f_centroid,
                  BODY_FRAME)
    w.add_imu('/motion/diagnostics/scaled_input', t_ns, result.f_scaled, result.omega_scaled)
    w.add_vector3('/motion/diagnostics/platform_acceleration', t_ns,
                  result.platform_acceleration)
    tilt = np.concatenate([result.tilt_target, np.zeros((t_ns.size, 1))], axis=1)
    w.add_vector3('/motion/diagnostics/tilt_target', t_ns, tilt)
    if getattr(result, 'tilt_rate', None) is not None:
        rate = np.concatenate([result.tilt_rate, np.zeros((t_ns.size, 1))], axis=1)
        w.add_vector3('/motion/diagnostics/tilt_rate', t_ns, rate)
    return w.write(path, storage=storage)
