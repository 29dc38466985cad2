# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A Foxglove WebSocket client for the tests, and a protobuf decoder of what it receives.

The client follows the ws-protocol v1 framing the SDK speaks under the subprotocol
``foxglove.sdk.v1`` (it refuses ``foxglove.websocket.v1``): JSON text messages
``serverInfo`` and ``advertise`` (channels with ``id``, ``topic``, ``encoding``,
``schemaName``, ``schema``: a base64 FileDescriptorSet for protobuf), a ``subscribe``
op from the client, then binary Message Data frames: opcode 0x01, uint32 subscription
id, uint64 log time (ns), payload, little endian. Payloads are decoded with the
``protobuf`` package from the schema the server advertised, not with the SDK.
"""

from __future__ import annotations

import asyncio
import base64
import json
import struct
import time
from typing import Any

import numpy as np

SUBPROTOCOL = 'foxglove.sdk.v1'


def message_class(schema: bytes, name: str) -> Any:
    """Return the protobuf message class ``name`` of a binary FileDescriptorSet."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema)
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    while pending:  # add each file after its dependencies
        done = {f.name for f in fds.file} - {f.name for f in pending}
        ready = [f for f in pending if set(f.dependency) <= done]
        assert ready, 'circular or missing dependencies in the FileDescriptorSet'
        for f in ready:
            pool.Add(f)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def entity(scene_update: Any, entity_id: str) -> Any:
    """Return the SceneEntity ``entity_id`` of a decoded SceneUpdate (AssertionError if none)."""
    found = [e for e in scene_update.entities if e.id == entity_id]
    assert found, f'no entity {entity_id}: {[e.id for e in scene_update.entities]}'
    return found[0]


def points(line: Any) -> np.ndarray:
    """Return an (N, 3) array of the points of a decoded line or triangle primitive."""
    return np.array([[p.x, p.y, p.z] for p in line.points], dtype=np.float64)


async def receive(port: int, topics: list[str], *, count: int = 3, timeout_s: float = 20.0,
                  host: str = '127.0.0.1') -> dict[str, Any]:
    """Connect, subscribe to ``topics`` and collect ``count`` messages of each.

    Returns ``{'server_info': dict, 'channels': {topic: channel}, 'messages':
    {topic: [(log_time_ns, payload bytes)]}, 'subprotocol': str, 'refused': number of
    refused connection attempts before the first that was accepted}``.
    """
    import websockets

    uri = f'ws://{host}:{port}'
    end = time.monotonic() + timeout_s
    refused = 0
    while True:  # a server that is starting refuses the first connections
        try:
            ws = await websockets.connect(uri, subprotocols=[SUBPROTOCOL], max_size=None,
                                          open_timeout=timeout_s)
            break
        except ConnectionRefusedError:
            refused += 1
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.2)
    async with ws:
        server_info = None
        channels: dict[str, dict[str, Any]] = {}
        while server_info is None or not all(t in channels for t in topics):
            text = await asyncio.wait_for(ws.recv(), max(0.1, end - time.monotonic()))
            assert isinstance(text, str), 'a binary frame before the advertisement'
            op = json.loads(text)
            if op['op'] == 'serverInfo':
                server_info = op
            elif op['op'] == 'advertise':
                channels.update({c['topic']: c for c in op['channels']})
        subscriptions = {i + 1: channels[t] for i, t in enumerate(topics)}
        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': sid, 'channelId': c['id']} for sid, c in subscriptions.items()]}))
        messages: dict[str, list[tuple[int, bytes]]] = {t: [] for t in topics}
        while any(len(v) < count for v in messages.values()):
            frame = await asyncio.wait_for(ws.recv(), max(0.1, end - time.monotonic()))
            if isinstance(frame, str):
                continue  # status, a new advertisement
            opcode = frame[0]
            assert opcode == 0x01, f'opcode {opcode:#x}'
            sid, log_time_ns = struct.unpack_from('<IQ', frame, 1)
            messages[subscriptions[sid]['topic']].append((log_time_ns, bytes(frame[13:])))
        return {'server_info': server_info, 'channels': channels, 'messages': messages,
                'subprotocol': ws.subprotocol, 'refused': refused}


def schema_bytes(channel: dict[str, Any]) -> bytes:
    """Return the binary schema of an advertised protobuf channel."""
    return base64.b64decode(channel['schema'])
