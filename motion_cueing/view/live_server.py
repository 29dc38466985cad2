# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The view served live over the Foxglove WebSocket protocol (foxglove-sdk).

:class:`LiveServer` starts a foxglove-sdk server on its own ``foxglove.Context`` (two
servers in one process never see each other's channels) and offers:

- ``/motion/scene`` (``foxglove.SceneUpdate``, protobuf): the scene, in
  ``motion_base_ned``;
- ``/tf`` (``foxglove.FrameTransforms``): the z-up display frame
  ``motion_base_display`` -> ``motion_base_ned`` (re-sent every second: the protocol
  keeps no latched messages for late clients);
- JSON plot channels named and laid out like the ROS topics they mirror
  (``/motion/platform_pose``, ``/motion/platform_command``: PoseStamped;
  ``/motion/workspace_limits``: JointState), so that one Foxglove layout plots a live
  session and a recording alike, plus ``/motion/view/actuators`` (``name``,
  ``extension_m``, ``stroke_use`` of actuators 1..6, from the achieved pose).

Nothing is encoded for a channel no client subscribes to. The server binds to
``host`` (127.0.0.1 unless told otherwise). The SDK speaks the subprotocol
``foxglove.sdk.v1`` (the JSON and binary framing of ws-protocol v1).
"""

from __future__ import annotations

import threading
from typing import Any, Iterable

from motion_cueing.view.scene import BASE_FRAME, DISPLAY_FRAME, Scene
from motion_cueing.view.scene_update import display_transform, scene_update

SCENE_TOPIC = '/motion/scene'
TF_TOPIC = '/tf'
POSE_TOPIC = '/motion/platform_pose'
COMMAND_TOPIC = '/motion/platform_command'
LIMITS_TOPIC = '/motion/workspace_limits'
ACTUATORS_TOPIC = '/motion/view/actuators'

_NUMBER = {'type': 'number'}
_HEADER = {'type': 'object', 'properties': {
    'stamp': {'type': 'object', 'properties': {'sec': {'type': 'integer'},
                                               'nanosec': {'type': 'integer'}}},
    'frame_id': {'type': 'string'}}}
_XYZ = {'type': 'object', 'properties': {k: _NUMBER for k in 'xyz'}}
_XYZW = {'type': 'object', 'properties': {k: _NUMBER for k in 'xyzw'}}
_NAMES = {'type': 'array', 'items': {'type': 'string'}}
_NUMBERS = {'type': 'array', 'items': _NUMBER}
SCHEMAS: dict[str, dict[str, Any]] = {
    POSE_TOPIC: {'title': 'geometry_msgs/msg/PoseStamped (JSON)', 'type': 'object',
                 'properties': {'header': _HEADER, 'pose': {'type': 'object', 'properties': {
                     'position': _XYZ, 'orientation': _XYZW}}}},
    LIMITS_TOPIC: {'title': 'sensor_msgs/msg/JointState (JSON)', 'type': 'object',
                   'properties': {'header': _HEADER, 'name': _NAMES, 'position': _NUMBERS}},
    ACTUATORS_TOPIC: {'title': 'motion_cueing actuators (JSON)', 'type': 'object',
                      'properties': {'header': _HEADER, 'name': _NAMES,
                                     'extension_m': _NUMBERS, 'stroke_use': _NUMBERS}},
}
SCHEMAS[COMMAND_TOPIC] = SCHEMAS[POSE_TOPIC]


class LiveServerError(ValueError):
    """The Foxglove server cannot start (port taken, bad address, SDK missing)."""


def header(t_ns: int, frame_id: str = BASE_FRAME) -> dict[str, Any]:
    """Return a ROS-like JSON header of stamp ``t_ns``."""
    return {'stamp': {'sec': int(t_ns) // 1_000_000_000, 'nanosec': int(t_ns) % 1_000_000_000},
            'frame_id': frame_id}


class _Listener:
    """Count the subscriptions of the server's clients (called from the SDK's threads)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.subscriptions = 0
        self.subscribed_total = 0

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self.subscriptions += 1
            self.subscribed_total += 1

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self.subscriptions = max(0, self.subscriptions - 1)


class LiveServer:
    """A Foxglove WebSocket server with the view's channels (see the module docstring)."""

    def __init__(self, *, host: str = '127.0.0.1', port: int = 8765,
                 name: str = 'motion_cueing') -> None:
        try:
            import foxglove
            from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
        except ImportError as exc:
            raise LiveServerError(f'foxglove-sdk is not installed ({exc}); pip install '
                                  'foxglove-sdk, or set foxglove_port 0') from None
        if not 0 < int(port) < 65536:
            raise LiveServerError(f'foxglove port must be within 1..65535, got {port}')
        self._context = foxglove.Context()
        self._listener = _Listener()
        listener: Any = self._listener  # the SDK's ServerListener protocol, duck-typed
        try:
            self._server = foxglove.start_server(name=name, host=host, port=int(port),
                                                 context=self._context,
                                                 server_listener=listener)
        except Exception as exc:  # noqa: BLE001 - the SDK raises RuntimeError(FoxgloveError)
            raise LiveServerError(f'cannot serve Foxglove on {host}:{port}: '
                                  f'{str(exc).splitlines()[0] if str(exc) else exc}') from None
        self.host = host
        self._scene = SceneUpdateChannel(SCENE_TOPIC, context=self._context)
        self._tf = FrameTransformsChannel(TF_TOPIC, context=self._context)
        self._json = {topic: foxglove.Channel(topic, schema=schema, context=self._context)
                      for topic, schema in SCHEMAS.items()}
        self._display = display_transform(DISPLAY_FRAME, BASE_FRAME)
        self.scenes_logged = 0
        self._closed = False

    @property
    def port(self) -> int:
        """Return the port the server listens on."""
        return int(self._server.port)

    @property
    def subscriptions(self) -> int:
        """Return the number of channel subscriptions of the connected clients."""
        return self._listener.subscriptions

    def wants(self, topic: str) -> bool:
        """Return whether a client subscribes to ``topic`` (else logging is skipped)."""
        channel = self._scene if topic == SCENE_TOPIC else self._json.get(topic)
        return bool(channel is not None and channel.has_sinks())

    def log_scene(self, scene: Scene, t_ns: int, deleted_groups: Iterable[str] = ()) -> bool:
        """Send ``scene`` (entities stamped ``t_ns``) if someone listens; return whether."""
        if self._closed or not self._scene.has_sinks():
            return False
        self._scene.log(scene_update(scene, t_ns, deleted_groups))
        self.scenes_logged += 1
        return True

    def log_display_frame(self) -> None:
        """Send the display-frame transform (call about once a second)."""
        if not self._closed and self._tf.has_sinks():
            self._tf.log(self._display)

    def log_json(self, topic: str, message: dict[str, Any]) -> bool:
        """Send a JSON plot message on ``topic`` if someone listens; return whether."""
        channel = self._json[topic]
        if self._closed or not channel.has_sinks():
            return False
        channel.log(message)
        return True

    def close(self) -> None:
        """Stop the server (idempotent); clients see the connection close."""
        if not self._closed:
            self._closed = True
            self._server.stop()
