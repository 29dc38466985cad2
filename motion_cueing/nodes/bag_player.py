# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Replay a bag's topics (rosbags AnyReader) with their timing, scaled, or as fast as possible.

``bag_player BAG [--topics T ...] [--remap FROM:=TO ...] [--rate R | --fast]
[--wait-for-subscribers N] [--ros-args ...]``. The raw CDR bytes are published
unchanged, so the replayed messages keep their header stamps: a recorded flight
(``/aircraft/imu``) can be fed to a cueing node with a new configuration, which
then steps exactly as it would have live.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from motion_cueing.nodes.bag_recorder import message_class
from motion_cueing.nodes.common import (declare, DEFAULT_QOS_DEPTH, init_ros,
                                        OneLineArgumentParser,
                                        split_ros_args, stream_qos)


class PlayerError(ValueError):
    """The bag cannot be read, or a requested topic is not in it."""


def read_bag(bag: str | Path, topics: Sequence[str] | None = None
             ) -> tuple[list[tuple[str, str]], list[tuple[int, str, bytes]]]:
    """Return ([(topic, msgtype)], [(log time ns, topic, raw CDR)]) of a bag, time-ordered.

    ``topics`` selects topics (with or without the leading '/'); raise PlayerError.
    """
    from rosbags.highlevel import AnyReader

    path = Path(bag)
    if not path.exists():
        raise PlayerError(f'bag {path} does not exist')
    try:
        with AnyReader([path]) as reader:
            available = {c.topic: c.msgtype for c in reader.connections}
            if topics:
                wanted = ['/' + t.lstrip('/') for t in topics]
                missing = [t for t in wanted if t not in available]
                if missing:
                    raise PlayerError(f'{", ".join(missing)} not in bag; topics: '
                                      + ', '.join(sorted(available)))
            else:
                wanted = sorted(available)
            conns = [c for c in reader.connections if c.topic in wanted]
            messages = [(ts, conn.topic, bytes(raw))
                        for conn, ts, raw in reader.messages(connections=conns)]
    except PlayerError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises several reader errors
        raise PlayerError(f'cannot read bag {path}: {exc}') from None
    return [(t, available[t]) for t in wanted], messages


def parse_remaps(remaps: Sequence[str]) -> dict[str, str]:
    """Return {'/from': 'to'} of ``FROM:=TO`` strings; raise PlayerError."""
    out = {}
    for item in remaps:
        if ':=' not in item:
            raise PlayerError(f'bad remap {item!r} (expected FROM:=TO)')
        src, dst = item.split(':=', 1)
        if not src or not dst:
            raise PlayerError(f'bad remap {item!r} (expected FROM:=TO)')
        out['/' + src.lstrip('/')] = dst
    return out


class BagPlayerNode(Node):
    """Publish recorded raw messages on their (remapped) topics."""

    def __init__(self, topics: Sequence[tuple[str, str]], *,
                 remap: dict[str, str] | None = None, **node_kwargs: Any) -> None:
        super().__init__('bag_player', **node_kwargs)
        qos = stream_qos(declare(self, 'qos_depth', DEFAULT_QOS_DEPTH))
        remap = remap or {}
        self.publishers_by_topic = {
            topic: self.create_publisher(message_class(msgtype), remap.get(topic, topic), qos)
            for topic, msgtype in topics}
        self.published = 0

    def matched(self, n: int) -> bool:
        """Return True when every publisher has at least ``n`` subscriptions."""
        return all(p.get_subscription_count() >= n for p in self.publishers_by_topic.values())

    def publish_raw(self, topic: str, data: bytes) -> None:
        """Publish one recorded message on ``topic`` (its recorded name)."""
        self.publishers_by_topic[topic].publish(data)
        self.published += 1


def play(node: BagPlayerNode, messages: Sequence[tuple[int, str, bytes]], *,
         rate: float = 1.0) -> None:
    """Publish ``messages`` with their recorded spacing divided by ``rate`` (0: no waits)."""
    if not messages:
        return
    t0_bag = messages[0][0]
    t0 = time.monotonic()
    for ts, topic, data in messages:
        if rate > 0.0:
            delay = t0 + (ts - t0_bag) * 1e-9 / rate - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
        node.publish_raw(topic, data)


def main(args: Sequence[str] | None = None) -> int:
    """Replay a bag (console script ``bag_player``)."""
    argv = list(sys.argv if args is None else args)
    parser = OneLineArgumentParser(prog='bag_player', description=__doc__.splitlines()[0])
    parser.add_argument('bag', help='rosbag2 directory or .mcap file')
    parser.add_argument('--topics', nargs='+', default=None, help='topics to replay')
    parser.add_argument('--remap', nargs='+', default=[], metavar='FROM:=TO',
                        help='publish topic FROM under the name TO')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (1 = real time)')
    parser.add_argument('--fast', action='store_true', help='as fast as possible')
    parser.add_argument('--wait-for-subscribers', type=int, default=1, metavar='N',
                        help='wait until every topic has N subscriptions (default 1)')
    parser.add_argument('--wait-timeout-s', type=float, default=10.0)
    own_argv, ros_argv = split_ros_args(argv)
    opts = parser.parse_args(own_argv)
    if not opts.fast and not opts.rate > 0.0:
        parser.error('--rate must be > 0 (or use --fast)')
    try:
        remap = parse_remaps(opts.remap)
        topics, messages = read_bag(opts.bag, opts.topics)
    except PlayerError as exc:
        print(f'bag_player: error: {exc}', file=sys.stderr)
        return 2
    if not init_ros(ros_argv):
        return 2
    node = None
    try:
        node = BagPlayerNode(topics, remap=remap)
        end = time.monotonic() + opts.wait_timeout_s
        while not node.matched(opts.wait_for_subscribers) and time.monotonic() < end:
            time.sleep(0.02)
        if not node.matched(opts.wait_for_subscribers):
            node.get_logger().warning('subscribers did not match; playing anyway')
        time.sleep(0.3 if opts.wait_for_subscribers > 0 else 0.0)  # match settles
        play(node, messages, rate=0.0 if opts.fast else opts.rate)
        time.sleep(0.3)  # let reliable transport deliver the tail before exiting
        print(f'bag_player: {node.published} messages from {opts.bag}', file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
