# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Replay a bag's topics (rosbags AnyReader) with their timing, scaled, or as fast as possible.

``bag_player BAG [--topics T ...] [--remap FROM:=TO ...] [--rate R | --fast]
[--wait-for-subscribers N] [--ros-args ...]``. The raw CDR bytes are published
unchanged, so the replayed messages keep their header stamps: a recorded flight
(``/aircraft/imu``) can be fed to a cueing node with a new configuration, which
then steps exactly as it would have live. Ctrl-C stops the replay (one line: what
was published; exit 130), SIGTERM too (exit 0): ``motion_cueing.nodes.startup``'s flag.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from motion_cueing.nodes.bag_recorder import message_class
from motion_cueing.nodes.common import (check_parameter_overrides, declare, DEFAULT_QOS_DEPTH,
                                        init_ros, NodeConfigError, OneLineArgumentParser,
                                        split_ros_args, startup_line, stream_qos)
from motion_cueing.nodes.startup import report_stop, stop_requested


class PlayerError(ValueError):
    """The bag cannot be read, or a requested topic is not in it."""


def read_bag(bag: str | Path, topics: Sequence[str] | None = None
             ) -> tuple[list[tuple[str, str]], list[tuple[int, str, bytes]]]:
    """Return ([(topic, msgtype)], [(log time ns, topic, raw CDR)]) of a bag, time-ordered.

    ``topics`` selects topics (with or without the leading '/'); raise PlayerError.
    """
    from workspace_limits.io.reader import open_bag_reader, ReportInputError

    path = Path(bag)
    if not path.exists():
        raise PlayerError(f'bag {path} does not exist')
    try:
        with open_bag_reader(path, prog='bag_player') as reader:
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
    except ReportInputError as exc:
        raise PlayerError(str(exc)) from None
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


#: Topics fed into the motion system from outside (the aircraft); every other topic of
#: the package is an output some node computes.
INPUT_TOPICS = ('/aircraft/imu', '/aircraft/angular_acceleration')
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
IMU_INPUT = '/aircraft/imu'
ANSWER_TOPIC = '/motion/actuator_command'


class BagPlayerNode(Node):
    """Publish recorded raw messages on their (remapped) topics."""

    def __init__(self, topics: Sequence[tuple[str, str]], *,
                 remap: dict[str, str] | None = None, **node_kwargs: Any) -> None:
        super().__init__('bag_player', **node_kwargs)
        self.depth = int(declare(self, 'qos_depth', DEFAULT_QOS_DEPTH))
        qos = stream_qos(self.depth)
        remap = remap or {}
        self.publishers_by_topic = {
            topic: self.create_publisher(message_class(msgtype), remap.get(topic, topic), qos)
            for topic, msgtype in topics}
        self.published = 0
        self.counts = {topic: 0 for topic, _ in topics}
        self.unacked_timeouts = 0
        self.answers = 0
        self.pace_topic: str | None = None
        self.pace_subscription: Any = None
        self.pace_stalls = 0
        self._qos = qos

    def pace_on(self, answer_topic: str, answer_type: str) -> None:
        """Count the messages on ``answer_topic``: --fast stays a window ahead of them.

        One answer per replayed input, as the cueing node's commands.
        """
        self.pace_topic = answer_topic

        def on_answer(_: bytes) -> None:
            self.answers += 1

        self.pace_subscription = self.create_subscription(
            message_class(answer_type), answer_topic, on_answer, self._qos, raw=True)

    def matched(self, n: int) -> bool:
        """Return True when every publisher has at least ``n`` subscriptions."""
        return all(p.get_subscription_count() >= n for p in self.publishers_by_topic.values())

    def publish_raw(self, topic: str, data: bytes) -> None:
        """Publish one recorded message on ``topic`` (its recorded name)."""
        self.publishers_by_topic[topic].publish(data)
        self.published += 1
        self.counts[topic] += 1

    def wait_acked(self, topic: str | None = None, timeout_s: float = 10.0) -> bool:
        """Wait until the matched reliable subscriptions acknowledged what was published."""
        from rclpy.duration import Duration

        pubs = (self.publishers_by_topic.values() if topic is None
                else [self.publishers_by_topic[topic]])
        ok = True
        for pub in pubs:
            if not pub.wait_for_all_acked(Duration(seconds=timeout_s)):
                ok = False
                self.unacked_timeouts += 1
        return ok

    def summary(self, source: str = '') -> str:
        """Return the per-topic account of the replay (one line per topic)."""
        lines = [f'bag_player: published {self.published} messages'
                 + (f' from {source}' if source else '')]
        lines += [f'  {topic}: {n}' for topic, n in sorted(self.counts.items())]
        return '\n'.join(lines)


def live_publishers(node: Node, names: dict[str, str]) -> dict[str, list[str]]:
    """Return {recorded topic: [live publishing node names]} for ``names`` (topic -> name).

    ``names`` maps the recorded topic to the name it would be published under.
    The asking node's own publishers are not counted.
    """
    own = (node.get_name(), node.get_namespace())
    out: dict[str, list[str]] = {}
    for topic, name in names.items():
        resolved = node.resolve_topic_name(name)
        nodes = [info.node_name for info in node.get_publishers_info_by_topic(resolved)
                 if (info.node_name, info.node_namespace) != own]
        if nodes:
            out[topic] = sorted(set(nodes))
    return out


def choose_topics(recorded: Sequence[str], live: dict[str, list[str]], *, explicit: bool,
                  allow_live: bool) -> tuple[list[str], str | None]:
    """Return (topics to replay, one line to say or None); raise PlayerError to refuse.

    Default (``explicit`` False): if a recorded output topic has a live publisher,
    replay only the input topics (INPUT_TOPICS), so a replay never mixes its
    recorded commands with a running node's. Topics named with ``--topics`` that
    have a live publisher are refused unless ``allow_live``.
    """
    def who(topic: str) -> str:
        return f'{topic} ({", ".join(live[topic])})'

    clash = [t for t in recorded if t in live]
    if not clash or allow_live:
        note = (None if not clash else 'bag_player: warning: replaying beside live publishers '
                'of ' + ', '.join(map(who, clash)))
        return list(recorded), note
    if explicit:
        raise PlayerError('live publishers exist for ' + ', '.join(map(who, clash))
                          + ': replaying would mix two streams on one topic (leave the topic '
                          'out, --remap it, or pass --allow-live-publishers)')
    inputs = [t for t in recorded if t in INPUT_TOPICS]
    if any(t in live for t in inputs) or not inputs:
        raise PlayerError('live publishers exist for ' + ', '.join(map(who, clash))
                          + ' and no input topic can be replayed alone (choose --topics)')
    skipped = [t for t in recorded if t not in inputs]
    return inputs, ('bag_player: live publishers of recorded outputs ('
                    + ', '.join(map(who, clash)) + '): replaying only the inputs '
                    + ', '.join(inputs) + f'; not replayed: {len(skipped)} topics')


class _Stopped(Exception):
    """SIGINT or SIGTERM arrived (startup's flag): end the replay."""


def play(node: BagPlayerNode, messages: Sequence[tuple[int, str, bytes]], *,
         rate: float = 1.0, fast_rate_hz: float = 1000.0, executor: Any = None,
         paced_topic: str | None = None, window: int = 50, stall_s: float = 2.0) -> None:
    """Publish ``messages`` with their recorded spacing divided by ``rate``.

    ``rate`` 0 (``--fast``): no recorded timing, at most ``fast_rate_hz`` messages
    per second in all; and with ``paced_topic`` (an input topic) and an answer
    topic set on the node (:meth:`BagPlayerNode.pace_on`), at most ``window``
    messages of ``paced_topic`` ahead of the answers counted, spinning
    ``executor`` meanwhile: the replay goes as fast as the live node takes it, so
    its queue never overflows. No answer for ``stall_s``: go on (counted).
    """
    if not messages:
        return
    # SIGINT/SIGTERM set startup's flag: stop between messages (sleeps are sliced).
    t0_bag = messages[0][0]
    t0 = time.monotonic()
    paced = 0
    for i, (ts, topic, data) in enumerate(messages):
        due = (t0 + (ts - t0_bag) * 1e-9 / rate if rate > 0.0
               else t0 + i / fast_rate_hz)
        if rate == 0.0 and topic == paced_topic and executor is not None:
            last, seen = time.monotonic(), node.answers
            while paced - node.answers >= window and not stop_requested():
                executor.spin_once(timeout_sec=0.005)
                if node.answers != seen:
                    last, seen = time.monotonic(), node.answers
                elif time.monotonic() - last > stall_s:
                    node.pace_stalls += 1  # the live node does not answer: stop pacing
                    executor = None
                    break
            paced += 1
        while not stop_requested():
            wait_s = due - time.monotonic()  # read once: a second read can be negative
            if wait_s <= 0.0:
                break
            time.sleep(min(0.1, wait_s))
        if stop_requested():
            return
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
    parser.add_argument('--fast', action='store_true',
                        help='no recorded timing: --fast-rate-hz messages per second')
    parser.add_argument('--fast-rate-hz', type=float, default=1000.0,
                        help='pace of --fast, messages per second in all (default 1000)')
    parser.add_argument('--wait-for-subscribers', type=int, default=1, metavar='N',
                        help='wait until every topic has N subscriptions (default 1)')
    parser.add_argument('--wait-timeout-s', type=float, default=10.0)
    parser.add_argument('--discovery-s', type=float, default=1.5,
                        help='least time to discover live publishers before choosing topics')
    parser.add_argument('--allow-live-publishers', action='store_true',
                        help='replay topics that a running node also publishes')
    parser.add_argument('--no-pacing', action='store_true',
                        help='--fast without pacing on a live cueing node\'s commands')
    own_argv, ros_argv = split_ros_args(argv)
    opts = parser.parse_args(own_argv)
    if not opts.fast and not opts.rate > 0.0:
        parser.error('--rate must be > 0 (or use --fast)')
    if not opts.fast_rate_hz > 0.0:
        parser.error('--fast-rate-hz must be > 0')
    try:
        remap = parse_remaps(opts.remap)
        topics, messages = read_bag(opts.bag, opts.topics)
    except PlayerError as exc:
        print(f'bag_player: error: {exc}', file=sys.stderr)
        return 2
    if stop_requested():
        return report_stop('bag_player', 'nothing published')
    if not init_ros(ros_argv, signal_handler_options=SignalHandlerOptions.NO):
        return 2
    node = None
    status = 0
    try:
        probe = Node('bag_player_discovery')
        try:
            names = {t: remap.get(t, t) for t, _ in topics}
            # Discovery has reached the graph once the subscribers of the topics to
            # replay are seen (the inputs' ones are the live nodes whose outputs may
            # clash), and at least --discovery-s has passed.
            inputs = [probe.resolve_topic_name(names[t]) for t, _ in topics
                      if t in INPUT_TOPICS or opts.topics is not None]
            start = time.monotonic()
            while not stop_requested() and time.monotonic() - start < opts.wait_timeout_s and (
                    time.monotonic() - start < opts.discovery_s
                    or any(probe.count_subscribers(n) < opts.wait_for_subscribers
                           for n in inputs)):
                time.sleep(0.05)
            time.sleep(0.2)
            live = live_publishers(probe, names)
            end = time.monotonic() + 2.0  # node names follow the endpoints a little later
            while time.monotonic() < end and any(
                    UNKNOWN_NODE in who for who in live.values()):
                time.sleep(0.1)
                live = live_publishers(probe, names)
            live = {t: [w.replace(UNKNOWN_NODE, 'a node') for w in who]
                    for t, who in live.items()}
        finally:
            probe.destroy_node()
        chosen, note = choose_topics([t for t, _ in topics], live,
                                     explicit=opts.topics is not None,
                                     allow_live=opts.allow_live_publishers)
        if note:
            print(note, file=sys.stderr)
        types = dict(topics)
        messages = [m for m in messages if m[1] in set(chosen)]
        node = BagPlayerNode([(t, types[t]) for t in chosen], remap=remap)
        check_parameter_overrides(node)  # the player declares none: any -p is a typo
        print(startup_line(node, sys.argv), file=sys.stderr, flush=True)
        end = time.monotonic() + opts.wait_timeout_s
        while (not node.matched(opts.wait_for_subscribers) and time.monotonic() < end
               and not stop_requested()):
            time.sleep(0.02)
        if stop_requested():
            raise _Stopped()
        if not node.matched(opts.wait_for_subscribers):
            missing = [t for t, p in node.publishers_by_topic.items()
                       if p.get_subscription_count() < opts.wait_for_subscribers]
            print(f'bag_player: warning: fewer than {opts.wait_for_subscribers} subscribers '
                  f'after {opts.wait_timeout_s:g} s on ' + ', '.join(missing)
                  + '; playing anyway', file=sys.stderr)
        time.sleep(0.3 if opts.wait_for_subscribers > 0 else 0.0)  # match settles
        executor = None
        paced = None
        if opts.fast and IMU_INPUT in chosen and ANSWER_TOPIC in live \
                and ANSWER_TOPIC not in chosen and not opts.no_pacing:
            # Replaying the aircraft into a live cueing node: pace on its commands.
            node.pace_on(ANSWER_TOPIC, 'sensor_msgs/msg/JointState')
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            paced = IMU_INPUT
            end = time.monotonic() + opts.wait_timeout_s
            while (node.pace_subscription.get_publisher_count() < 1
                   and time.monotonic() < end):
                executor.spin_once(timeout_sec=0.02)
            executor.spin_once(timeout_sec=0.3)  # the match settles on both sides
            print(f'bag_player: --fast paced on {ANSWER_TOPIC} (at most 50 inputs ahead '
                  'of the live commands)', file=sys.stderr)
        play(node, messages, rate=0.0 if opts.fast else opts.rate,
             fast_rate_hz=opts.fast_rate_hz, executor=executor, paced_topic=paced)
        if stop_requested():
            node.wait_acked(timeout_s=1.0)  # what was published is delivered, briefly
            raise _Stopped()
        if node.pace_stalls:
            print('bag_player: warning: no command answered for 2 s; pacing stopped',
                  file=sys.stderr)
        # The tail is delivered before the process leaves (acknowledged by every
        # reliable subscription; the acknowledgements follow DDS heartbeats, <= 3 s).
        if not node.wait_acked(timeout_s=3.5):
            print('bag_player: warning: not every message was acknowledged by the '
                  'subscribers within 3.5 s', file=sys.stderr)
        print(node.summary(opts.bag), file=sys.stderr)
    except (PlayerError, NodeConfigError) as exc:
        print(f'bag_player: error: {exc}', file=sys.stderr)
        status = 2
    except (_Stopped, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        published = 0 if node is None else node.published
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if status == 0 and stop_requested():
        return report_stop('bag_player', f'published {published} of {len(messages)} '
                           'messages')
    return status


if __name__ == '__main__':
    raise SystemExit(main())
