# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Message <-> array conversion for every topic of docs/interfaces.md and the diagnostics.

All other node modules go through these functions, so that frames, field order,
names and stamps are decided in one place. Stamps are integer nanoseconds
(``t_ns``); poses are ``[x, y, z, roll, pitch, yaw]`` (m, rad) in
``motion_base_ned``, the rotation being the seed's B = B_psi B_theta B_phi
(eq. 2-17, ZYX), carried as a ROS (x, y, z, w) quaternion.
"""

from __future__ import annotations

import math
import struct
from typing import Any, Mapping, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped
import numpy as np
from numpy.typing import ArrayLike, NDArray
from sensor_msgs.msg import Imu, JointState

FloatArray = NDArray[np.float64]

BASE_FRAME = 'motion_base_ned'
BODY_FRAME = 'aircraft_body_frd'
ACTUATOR_NAMES = tuple(f'actuator_{i}' for i in range(1, 7))
LIMIT_NAMES = tuple(f'{dof}_{side}' for dof in ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
                    for side in ('lower', 'upper'))


class MessageError(ValueError):
    """A message does not carry what its topic promises (missing names, wrong sizes)."""


# --------------------------------------------------------------------------- stamps

def stamp_to_ns(stamp: Time) -> int:
    """Return a builtin_interfaces/Time as integer nanoseconds (>= 0).

    Raises :class:`MessageError` for a negative stamp: every output echoes its
    input's stamp, and a negative one cannot be written back.
    """
    t_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    if t_ns < 0:
        raise MessageError(f'negative stamp {t_ns} ns')
    return t_ns


def ns_to_stamp(t_ns: int) -> Time:
    """Return integer nanoseconds (>= 0) as builtin_interfaces/Time."""
    t_ns = int(t_ns)
    if t_ns < 0:
        raise MessageError(f'negative stamp {t_ns} ns')
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


# ------------------------------------------------------------------------------ imu

def imu_msg(t_ns: int, f_body_mps2: ArrayLike, omega_body_radps: ArrayLike,
            frame_id: str = BODY_FRAME, orientation_xyzw: ArrayLike | None = None) -> Imu:
    """Return an aircraft/imu message: specific force (3,) m/s^2, body rates (3,) rad/s.

    ``orientation_xyzw``: the body's attitude relative to north-east-down, if known
    (a bridge knows it); then ``orientation_covariance[0]`` is 0, else -1 (no
    orientation, docs/interfaces.md).
    """
    fx, fy, fz = np.asarray(f_body_mps2, dtype=np.float64).reshape(3).tolist()
    wx, wy, wz = np.asarray(omega_body_radps, dtype=np.float64).reshape(3).tolist()
    msg = Imu()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    if orientation_xyzw is None:
        msg.orientation_covariance[0] = -1.0
    else:
        o = msg.orientation
        o.x, o.y, o.z, o.w = np.asarray(orientation_xyzw, dtype=np.float64).reshape(4).tolist()
        msg.orientation_covariance[0] = 0.0
    a, w = msg.linear_acceleration, msg.angular_velocity
    a.x, a.y, a.z = fx, fy, fz
    w.x, w.y, w.z = wx, wy, wz
    return msg


def imu_arrays(msg: Imu) -> tuple[int, FloatArray, FloatArray]:
    """Return (t_ns, f_body_mps2 (3,), omega_body_radps (3,)) of an Imu message."""
    a, w = msg.linear_acceleration, msg.angular_velocity
    return (stamp_to_ns(msg.header.stamp), np.array([a.x, a.y, a.z]),
            np.array([w.x, w.y, w.z]))


# ------------------------------------------------------------------------- vector3

def vector3_msg(t_ns: int, v: ArrayLike, frame_id: str) -> Vector3Stamped:
    """Return a geometry_msgs/Vector3Stamped of a (3,) vector."""
    x, y, z = np.asarray(v, dtype=np.float64).reshape(3).tolist()
    msg = Vector3Stamped()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    vec = msg.vector
    vec.x, vec.y, vec.z = x, y, z
    return msg


def vector3_arrays(msg: Vector3Stamped) -> tuple[int, FloatArray]:
    """Return (t_ns, vector (3,)) of a Vector3Stamped."""
    v = msg.vector
    return stamp_to_ns(msg.header.stamp), np.array([v.x, v.y, v.z])


# ---------------------------------------------------------------------- joint state

def joint_state_msg(t_ns: int, names: Sequence[str], position: ArrayLike,
                    frame_id: str = BASE_FRAME) -> JointState:
    """Return a JointState with ``position`` (len(names),) and no velocity/effort."""
    pos = np.asarray(position, dtype=np.float64).reshape(len(names))
    msg = JointState()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = pos.tolist()
    return msg


def joint_state_arrays(msg: JointState, names: Sequence[str] = ACTUATOR_NAMES
                       ) -> tuple[int, FloatArray]:
    """Return (t_ns, position (len(names),)) ordered by ``names``.

    A message without names must carry exactly len(names) positions in that order.
    Raises :class:`MessageError` on missing names or mismatched sizes.
    """
    pos = np.asarray(msg.position, dtype=np.float64)
    msg_names = list(msg.name)
    if not msg_names:
        if pos.shape != (len(names),):
            raise MessageError(f'expected {len(names)} positions, got {pos.size}')
        return stamp_to_ns(msg.header.stamp), pos
    if len(msg_names) != pos.size:
        raise MessageError(f'{len(msg_names)} names but {pos.size} positions')
    if msg_names == list(names):
        return stamp_to_ns(msg.header.stamp), pos
    index = {n: i for i, n in enumerate(msg_names)}
    missing = [n for n in names if n not in index]
    if missing:
        raise MessageError('missing joint(s): ' + ', '.join(missing))
    return stamp_to_ns(msg.header.stamp), pos[[index[n] for n in names]]


# ----------------------------------------------------------------------------- pose

def _quaternion(roll_rad: float, pitch_rad: float, yaw_rad: float
                ) -> tuple[float, float, float, float]:
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quaternion_xyzw_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float
                               ) -> FloatArray:
    """Return the (x, y, z, w) quaternion of R = Rz(yaw) Ry(pitch) Rx(roll) (eq. 2-17)."""
    return np.array(_quaternion(roll_rad, pitch_rad, yaw_rad))


def euler_from_quaternion_xyzw(q_xyzw: ArrayLike) -> FloatArray:
    """Return [roll, pitch, yaw] (rad) of a (x, y, z, w) quaternion (ZYX, eq. 2-17)."""
    q = np.asarray(q_xyzw, dtype=np.float64)
    norm = float(np.linalg.norm(q))
    if not np.isfinite(norm) or norm < 1e-9:
        raise MessageError('orientation quaternion is zero or not finite')
    x, y, z, w = q / norm
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def pose_msg(t_ns: int, pose_base_platform: ArrayLike, frame_id: str = BASE_FRAME
             ) -> PoseStamped:
    """Return a PoseStamped of a pose (6,) [x, y, z, roll, pitch, yaw], m and rad."""
    x, y, z, qx, qy, qz, qw = pose_values(
        np.asarray(pose_base_platform, dtype=np.float64).reshape(6).tolist())
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = frame_id
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = x, y, z
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    return msg


class CdrTemplate:
    """The CDR bytes of one message with its stamp and float64 values patched in place.

    For the 1 kHz outputs: publishing bytes skips rclpy's Python-to-C message
    conversion (about 15 us a message here). The bytes are those rosbags serialises
    for the same message, which are those rclpy puts on the wire (checked in the
    tests by a subscriber and a raw subscription).
    """

    _STAMP = struct.Struct('<iI')

    def __init__(self, raw: bytes, values_offset: int, count: int) -> None:
        """Keep ``raw``; ``count`` float64 values live at byte ``values_offset``."""
        self._buf = bytearray(raw)
        self._offset = values_offset
        self._values = struct.Struct('<' + 'd' * count)

    def fill(self, t_ns: int, values: Sequence[float]) -> bytes:
        """Return the message bytes with stamp ``t_ns`` (>= 0) and ``values``."""
        if t_ns < 0:
            raise MessageError(f'negative stamp {t_ns} ns')
        self._STAMP.pack_into(self._buf, 4, *divmod(int(t_ns), 1_000_000_000))
        self._values.pack_into(self._buf, self._offset, *values)
        return bytes(self._buf)


def _template(msgtype: str, fields: dict[str, Any], sentinel: Sequence[float]) -> CdrTemplate:
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0),
        frame_id=fields.pop('frame_id'))
    raw = bytes(store.serialize_cdr(types[msgtype](header=header, **fields), msgtype))
    offset = raw.find(struct.pack('<' + 'd' * len(sentinel), *sentinel))
    if offset < 0:  # pragma: no cover - the serialiser always writes the doubles
        raise MessageError(f'no value block in the {msgtype} template')
    return CdrTemplate(raw, offset, len(sentinel))


def joint_state_cdr(names: Sequence[str], frame_id: str = BASE_FRAME) -> CdrTemplate:
    """Return the template of a JointState with ``names``; values: the positions."""
    sentinel = [float(i + 1) for i in range(len(names))]
    empty = np.zeros(0, dtype=np.float64)
    return _template('sensor_msgs/msg/JointState',
                     {'frame_id': frame_id, 'name': list(names),
                      'position': np.array(sentinel), 'velocity': empty, 'effort': empty},
                     sentinel)


def pose_cdr(frame_id: str = BASE_FRAME) -> CdrTemplate:
    """Return the template of a PoseStamped; values: x, y, z, qx, qy, qz, qw."""
    from rosbags.typesys import get_typestore, Stores

    types = get_typestore(Stores.ROS2_JAZZY).types
    sentinel = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    pose = types['geometry_msgs/msg/Pose'](
        position=types['geometry_msgs/msg/Point'](x=1.0, y=2.0, z=3.0),
        orientation=types['geometry_msgs/msg/Quaternion'](x=4.0, y=5.0, z=6.0, w=7.0))
    return _template('geometry_msgs/msg/PoseStamped', {'frame_id': frame_id, 'pose': pose},
                     sentinel)


def pose_values(pose: Sequence[float]) -> tuple[float, ...]:
    """Return (x, y, z, qx, qy, qz, qw) of a pose [x, y, z, roll, pitch, yaw] (floats)."""
    x, y, z, roll, pitch, yaw = pose
    return (x, y, z) + _quaternion(roll, pitch, yaw)


def pose_arrays(msg: PoseStamped) -> tuple[int, FloatArray]:
    """Return (t_ns, pose (6,) [x, y, z, roll, pitch, yaw]) of a PoseStamped."""
    p, o = msg.pose.position, msg.pose.orientation
    rpy = euler_from_quaternion_xyzw([o.x, o.y, o.z, o.w])
    return stamp_to_ns(msg.header.stamp), np.concatenate([[p.x, p.y, p.z], rpy])


# ---------------------------------------------------------------------- diagnostics

LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR, 'stale': DiagnosticStatus.STALE}


def _format(value: object) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def diagnostic_msg(t_ns: int, name: str, level: str, message: str,
                   values: Mapping[str, object], hardware_id: str = 'motion_cueing'
                   ) -> DiagnosticArray:
    """Return a DiagnosticArray with one status ``name`` (level 'ok'|'warn'|'error')."""
    status = DiagnosticStatus()
    status.level = LEVELS[level]
    status.name = name
    status.message = message
    status.hardware_id = hardware_id
    status.values = [KeyValue(key=k, value=_format(v)) for k, v in values.items()]
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.status = [status]
    return msg


def diagnostic_values(msg: DiagnosticArray, name: str) -> tuple[str, dict[str, str]]:
    """Return (message, {key: value}) of the status called ``name``."""
    for status in msg.status:
        if status.name == name:
            return status.message, {kv.key: kv.value for kv in status.values}
    raise MessageError(f'no diagnostic status {name!r}')
