# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Record topics into a rosbag2 directory with rosbags, from the raw CDR bytes.

``bag_recorder OUT [--storage mcap|sqlite3] [--topics T ...] [--view] [--ros-args ...]``.
Default topics: every topic of this package (docs/interfaces.md plus the diagnostics);
``--view`` adds the 3D view's topics and a /tf_static of its display frame (docs/view.md).
Messages are taken from the wire with ``create_subscription(..., raw=True)``: the
bytes are written unchanged (``serialize_message`` pads messages with empty float64
sequences, which rosbags rejects). The log time is the receive time on the node's clock. The target
directory must not exist.

Bounded loss: every ``flush_period_s`` (default 1.0 s) what was received is put on
disk (the mcap chunk is closed and written, sqlite3 commits; both fsync-ed), so a
SIGKILL, an out-of-memory kill or a power cut loses at most the last period; the
tools read such an unfinished bag and ``bag_recover`` completes it
(:mod:`workspace_limits.io.recovery`). Ctrl-C or SIGTERM: the recorder takes what
already arrived (at most ``drain_s``, 0.5 s), stops subscribing, closes the bag and
prints the messages written per topic (Ctrl-C: the stop line first, exit 130;
SIGTERM: exit 0, the normal end); a second signal exits at once (status 130),
leaving what was flushed readable. A write error (full disk) is reported once; the
recorder keeps what it wrote and exits with status 1.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from motion_cueing.console.interrupt import exit_status, stop_line
from motion_cueing.nodes.common import (check_parameter_overrides, declare, DEFAULT_QOS_DEPTH,
                                        init_ros, NodeConfigError, OneLineArgumentParser,
                                        split_ros_args, startup_line, stream_qos, TOPIC_TYPES,
                                        VIEW_TOPIC_TYPES)
from motion_cueing.nodes.startup import stop_signal

STORAGES = ('mcap', 'sqlite3')
TF_STATIC_TOPIC = '/tf_static'
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'

#: A static transform: (parent frame, child frame, translation (x, y, z) m, rotation
#: (x, y, z, w)), the child's pose in the parent.
StaticTransform = tuple[str, str, tuple[float, float, float], tuple[float, float, float, float]]


def display_frame_transform() -> StaticTransform:
    """Return the z-up display frame of the 3D view: motion_base_display -> motion_base_ned."""
    from motion_cueing.view.scene import BASE_FRAME, DISPLAY_FRAME, DISPLAY_FROM_BASE_XYZW

    return (DISPLAY_FRAME, BASE_FRAME, (0.0, 0.0, 0.0), DISPLAY_FROM_BASE_XYZW)


class RecorderError(ValueError):
    """The bag cannot be created or written (target exists, bad storage, bad type)."""


def message_class(msgtype: str) -> Any:
    """Return the Python message class of ``pkg/msg/Name``; raise RecorderError."""
    import importlib

    parts = msgtype.split('/')
    if len(parts) != 3:
        raise RecorderError(f'bad message type {msgtype!r} (expected pkg/msg/Name)')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        raise RecorderError(f'message type {msgtype} is not installed') from None


def open_writer(out_dir: str | Path, storage: str) -> Any:
    """Create and open a rosbags Writer (rosbag2 version 9); raise RecorderError."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    out_dir = Path(out_dir)
    if storage not in STORAGES:
        raise RecorderError(f'storage must be one of {STORAGES}, got {storage!r}')
    if out_dir.exists():
        raise RecorderError(f'{out_dir} exists already; choose a new bag directory')
    if not out_dir.parent.is_dir():
        raise RecorderError(f'parent directory {out_dir.parent} does not exist')
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    writer = Writer(out_dir, version=9, storage_plugin=plugin)
    try:
        writer.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises WriterError/OSError
        raise RecorderError(f'cannot create bag {out_dir}: {exc}') from None
    return writer


class BagRecorderNode(Node):
    """Subscribe raw to ``topics`` and write every message into a new bag."""

    def __init__(self, out_dir: str | Path, *, topics: Sequence[str] | None = None,
                 storage: str = 'mcap',
                 static_transforms: Sequence[StaticTransform] = (),
                 **node_kwargs: Any) -> None:
        super().__init__('bag_recorder', **node_kwargs)
        from rosbags.typesys import get_typestore, Stores

        depth = declare(self, 'qos_depth', DEFAULT_QOS_DEPTH)
        self.flush_period_s = float(declare(self, 'flush_period_s', 1.0))
        if not self.flush_period_s > 0.0:
            raise NodeConfigError(f'flush_period_s must be > 0, got {self.flush_period_s}')
        self._qos = stream_qos(depth)
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self.out_dir = Path(out_dir)
        self.counts: dict[str, int] = {}
        self._pending: dict[str, str] = {}  # resolved topic -> relative name (type unknown)
        self._connections: dict[str, Any] = {}
        self._recording_subs: list[Any] = []
        self._closed = False
        self.error: str | None = None  # the first write error (full disk), reported once
        self.flushed_total = 0
        self._writer = open_writer(self.out_dir, storage)
        known = {**TOPIC_TYPES, **VIEW_TOPIC_TYPES}
        try:
            if static_transforms:
                self._write_static_transforms(static_transforms)
            for topic in (list(topics) if topics else list(TOPIC_TYPES)):
                resolved = self.resolve_topic_name(topic)
                msgtype = known.get(topic) or known.get(resolved.lstrip('/'))
                if msgtype is None:
                    self._pending[resolved] = topic
                else:
                    self._subscribe(topic, resolved, msgtype)
        except Exception:
            self.close()
            raise
        self._discovery = (self.create_timer(0.2, self._discover) if self._pending else None)
        self.flush()  # the connections are on disk before the first message
        self._flush_timer = self.create_timer(self.flush_period_s, self.flush)

    def _write_static_transforms(self, transforms: Sequence[StaticTransform]) -> None:
        """Write one tf2_msgs/TFMessage on /tf_static before any message (stamp 0).

        rclpy has no tf2_msgs here, so the message is made with the rosbags typestore;
        stamped 0 and logged first, it holds for every message of the bag (Foxglove's
        3D panel reads it from the mcap alone).
        """
        ts = self._typestore
        types = ts.types
        time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
        vec_t, quat_t = types['geometry_msgs/msg/Vector3'], types['geometry_msgs/msg/Quaternion']
        msg = types[TF_MESSAGE](transforms=[types['geometry_msgs/msg/TransformStamped'](
            header=header_t(stamp=time_t(sec=0, nanosec=0), frame_id=parent),
            child_frame_id=child,
            transform=types['geometry_msgs/msg/Transform'](
                translation=vec_t(x=float(t[0]), y=float(t[1]), z=float(t[2])),
                rotation=quat_t(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))))
            for parent, child, t, q in transforms])
        conn = self._writer.add_connection(TF_STATIC_TOPIC, TF_MESSAGE, typestore=ts)
        self._writer.write(conn, self.get_clock().now().nanoseconds,
                           bytes(ts.serialize_cdr(msg, TF_MESSAGE)))
        self.counts[TF_STATIC_TOPIC] = 1

    def _subscribe(self, topic: str, resolved: str, msgtype: str) -> None:
        cls = message_class(msgtype)
        try:
            self._connections[resolved] = self._writer.add_connection(
                resolved, msgtype, typestore=self._typestore)
        except Exception as exc:  # noqa: BLE001 - unknown type in the typestore
            raise RecorderError(f'cannot record {resolved} ({msgtype}): {exc}') from None
        self.counts[resolved] = 0
        self._recording_subs.append(self.create_subscription(
            cls, topic, self._make_callback(resolved), self._qos, raw=True))

    def _make_callback(self, resolved: str) -> Callable[[bytes], None]:
        conn = self._connections[resolved]
        clock = self.get_clock()

        def on_message(data: bytes) -> None:
            if self._closed or self.error is not None:
                return
            try:
                self._writer.write(conn, clock.now().nanoseconds, data)
            except Exception as exc:  # noqa: BLE001 - OSError, sqlite3.Error: full disk
                self._fail(exc)
                return
            self.counts[resolved] += 1

        return on_message

    def _discover(self) -> None:
        """Subscribe to requested topics of unknown type once they appear in the graph."""
        for name, types in self.get_topic_names_and_types():
            if name in self._pending and types:
                topic = self._pending.pop(name)
                try:
                    self._subscribe(topic, name, types[0])
                except RecorderError as exc:
                    self.get_logger().error(str(exc))
        if not self._pending and self._discovery is not None:
            self.destroy_timer(self._discovery)
            self._discovery = None

    def _fail(self, exc: BaseException) -> None:
        """Remember the first write error, log it once and stop writing."""
        if self.error is None:
            self.error = f'{type(exc).__name__}: {exc}'
            self.stop_subscribing()

    def flush(self) -> None:
        """Put every message received so far on disk (timer every flush_period_s)."""
        if self._closed or self.error is not None:
            return
        from workspace_limits.io.recovery import flush_writer

        try:
            flush_writer(self._writer)
        except Exception as exc:  # noqa: BLE001 - OSError, sqlite3.Error: full disk
            self._fail(exc)
            return
        self.flushed_total = self.total

    def stop_subscribing(self) -> None:
        """Destroy the subscriptions (idempotent): nothing more is taken."""
        for sub in self._recording_subs:
            self.destroy_subscription(sub)
        self._recording_subs.clear()
        if self._discovery is not None:
            self.destroy_timer(self._discovery)
            self._discovery = None
        self._pending.clear()

    @property
    def total(self) -> int:
        """Return the number of messages written so far."""
        return sum(self.counts.values())

    def summary(self) -> str:
        """Return the per-topic account of what was written (one line per topic)."""
        lines = [f'bag_recorder: {self.total} messages in {self.out_dir}']
        lines += [f'  {topic}: {n}' for topic, n in sorted(self.counts.items())]
        return '\n'.join(lines)

    def close(self) -> None:
        """Close the bag (idempotent); messages arriving afterwards are dropped.

        After a write error the bag is left as flushed (unfinished, recoverable).
        """
        if not self._closed:
            self._closed = True
            from workspace_limits.io.recovery import abort_writer

            if self.error is not None:
                abort_writer(self._writer)
                return
            try:
                self._writer.close()
            except Exception as exc:  # noqa: BLE001 - the final write failed (full disk)
                self._fail(exc)
                abort_writer(self._writer)


def drain(executor: Any, node: BagRecorderNode, *, quiet_polls: int = 4,
          poll_s: float = 0.05, max_s: float = 0.5) -> None:
    """Spin until ``quiet_polls`` polls in a row took no message, at most ``max_s``.

    Counting polls rather than seconds: a stall of this process must not end the
    drain while messages are still waiting in the reader. With messages still
    flowing the drain ends after ``max_s``, so a stop never takes longer.
    """
    end = time.monotonic() + max_s
    quiet = 0
    while quiet < quiet_polls and time.monotonic() < end and node.error is None:
        before = node.total
        executor.spin_once(timeout_sec=poll_s)
        quiet = quiet + 1 if node.total == before else 0


def main(args: Sequence[str] | None = None) -> int:
    """Record a bag until Ctrl-C or SIGTERM (console script ``bag_recorder``)."""
    argv = list(sys.argv if args is None else args)
    parser = OneLineArgumentParser(prog='bag_recorder', description=__doc__.splitlines()[0])
    parser.add_argument('out', help='rosbag2 directory to create (must not exist)')
    parser.add_argument('--storage', default='mcap', choices=STORAGES)
    parser.add_argument('--topics', nargs='+', default=None,
                        help='topics to record (default: all of this package)')
    parser.add_argument('--view', action='store_true',
                        help='also record the 3D view (motion/visualization, '
                        'motion/diagnostics/visualization) and write the /tf_static of its '
                        'z-up display frame (motion_base_display -> motion_base_ned), so that '
                        'the bag plays back in Foxglove\'s 3D panel (docs/view.md)')
    own_argv, ros_argv = split_ros_args(argv)
    opts = parser.parse_args(own_argv)
    if Path(opts.out).exists():
        print(f'bag_recorder: error: {opts.out} exists already; choose a new bag directory',
              file=sys.stderr)
        return 2
    # A stop that came while starting (motion_cueing.nodes.startup's flag) counts.
    first = stop_signal()
    stop = {'signals': 0 if first is None else 1, 'signum': first}

    def on_signal(signum: int, frame: Any) -> None:
        stop['signals'] += 1
        stop['signum'] = stop['signum'] or signum
        if stop['signals'] >= 2:  # a second Ctrl-C: leave at once, the flushed part stays
            os.write(2, b'bag_recorder: second signal: exiting at once; the bag is '
                        b'unfinished (what was flushed is kept: bag_recover reads it)\n')
            os._exit(130)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    if stop['signals'] or not init_ros(ros_argv,
                                       signal_handler_options=SignalHandlerOptions.NO):
        if stop['signals']:
            print(stop_line('bag_recorder', stop['signum'], 'nothing recorded'),
                  file=sys.stderr)
            return exit_status(stop['signum'], ends_by_itself=False)
        return 2
    node = None
    status = 0
    config_error = False  # raised by the parameter check, before anything is recorded
    try:
        topics = opts.topics
        if opts.view:
            topics = list(topics or TOPIC_TYPES) + [t for t in VIEW_TOPIC_TYPES
                                                    if t not in (topics or ())]
        node = BagRecorderNode(opts.out, topics=topics, storage=opts.storage,
                               static_transforms=[display_frame_transform()] if opts.view
                               else ())
        check_parameter_overrides(node)
        print(startup_line(node, sys.argv), file=sys.stderr, flush=True)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop['signals'] and rclpy.ok() and node.error is None:
            executor.spin_once(timeout_sec=0.1)
        if node.error is None:
            drain(executor, node)
        node.stop_subscribing()
    except (RecorderError, NodeConfigError) as exc:
        print(f'bag_recorder: error: {exc}', file=sys.stderr)
        status = 2
        config_error = isinstance(exc, NodeConfigError)
    finally:
        if node is not None and config_error:
            # A configuration error before recording: the empty bag it created goes.
            node.close()
            node.destroy_node()
            shutil.rmtree(opts.out, ignore_errors=True)
            node = None
        if node is not None:
            node.close()
            if node.error is not None:
                print(f'bag_recorder: error: cannot write {node.out_dir}: {node.error}; '
                      f'kept the {node.flushed_total} messages flushed before it (the bag is '
                      f'unfinished: bag_recover {node.out_dir} completes it)', file=sys.stderr)
                status = 1
            else:
                summary = node.summary()
                if stop['signum'] == signal.SIGINT:  # the stop line, then the counts
                    head, _, counts = summary.partition('\n')
                    summary = stop_line('bag_recorder', signal.SIGINT,
                                        f'the bag {node.out_dir} is complete: '
                                        f'{node.total} messages') + '\n' + counts
                print(summary, file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
    if status == 0 and stop['signum'] is not None:
        return exit_status(stop['signum'], ends_by_itself=False)
    return status


if __name__ == '__main__':
    raise SystemExit(main())
