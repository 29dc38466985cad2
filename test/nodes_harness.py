# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Helpers of the node tests: a private rclpy context, spinning without threads, bags."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import numpy as np


def spin_until(executor: Any, condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    """Spin ``executor`` in this thread until ``condition()`` or the timeout; return it."""
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def spin_for(executor: Any, duration_s: float) -> None:
    """Spin ``executor`` for ``duration_s`` seconds."""
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


class Collector:
    """Subscribe to a topic on ``node`` and keep every message."""

    def __init__(self, node: Any, msg_type: Any, topic: str) -> None:
        from motion_cueing.nodes.common import stream_qos

        self.messages: list[Any] = []
        self.sub = node.create_subscription(msg_type, topic, self.messages.append,
                                            stream_qos())

    def __len__(self) -> int:
        return len(self.messages)


def read_bag(path: str | Path) -> dict[str, list[tuple[int, Any]]]:
    """Return {topic: [(log time ns, deserialised message)]} of a bag."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([Path(path)]) as reader:
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
    return out


def stamp_ns(msg: Any) -> int:
    """Return the header stamp of a (ROS or rosbags) message in ns."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def positions(msgs: list[Any]) -> np.ndarray:
    """Return the JointState positions of ``msgs`` as an (N, k) array."""
    return np.array([np.asarray(m.position, dtype=np.float64) for m in msgs])
