# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A UDP socket that gives each datagram its sender and the kernel's receive time.

The receive time is the kernel's (``SO_TIMESTAMPNS``, the system clock), taken when
the datagram arrived, not when this process got round to reading it: a stall of
the reader does not bunch the stamps. Where the option is missing the time of the
read is used. A datagram longer than the buffer is reported as truncated.
"""

from __future__ import annotations

from dataclasses import dataclass
import select
import socket
import struct
import sys
import time

from motion_cueing.bridges.sample import BridgeError

_SO_TIMESTAMPNS = getattr(socket, 'SO_TIMESTAMPNS', 35)  # Linux, not exported by Python
_TIMESPEC = struct.Struct('@ll')
BUFFER_BYTES = 8192  # every datagram of our protocols is far shorter


@dataclass(frozen=True)
class Datagram:
    """One received datagram: bytes, sender (host, port), receive time ns, truncated."""

    data: bytes
    sender: tuple[str, int]
    t_ns: int
    truncated: bool


class UdpReceiver:
    """A UDP socket bound to ``(address, port)`` (port 0: any free port)."""

    def __init__(self, address: str = '127.0.0.1', port: int = 0,
                 receive_buffer_bytes: int = 1 << 20) -> None:
        """Bind; raise :class:`BridgeError` with one line if that is not possible."""
        if not 0 <= int(port) <= 65535:
            raise BridgeError(f'port must be 0..65535, got {port}')
        family = socket.AF_INET6 if ':' in address else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer_bytes)
            self.kernel_stamps = False
            if sys.platform.startswith('linux'):
                try:
                    self._sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                    self.kernel_stamps = True
                except OSError:
                    pass
            self._sock.bind((address, int(port)))
        except OSError as exc:
            self._sock.close()
            raise BridgeError(f'cannot listen on {address}:{port} (udp): {exc.strerror or exc}'
                              ) from None
        self.address: tuple[str, int] = self._sock.getsockname()[:2]

    def receive(self, timeout_s: float) -> Datagram | None:
        """Return the next datagram, or None after ``timeout_s`` (or a socket error)."""
        try:
            ready, _, _ = select.select([self._sock], [], [], timeout_s)
            if not ready:
                return None
            data, ancillary, flags, sender = self._sock.recvmsg(
                BUFFER_BYTES, socket.CMSG_SPACE(_TIMESPEC.size))
        except (OSError, ValueError):
            # e.g. ECONNREFUSED after a request to a port nobody listens on (RREF)
            return None
        t_ns = None
        for level, kind, payload in ancillary:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and \
                    len(payload) >= _TIMESPEC.size:
                sec, nsec = _TIMESPEC.unpack_from(payload)
                t_ns = sec * 1_000_000_000 + nsec
        if t_ns is None:
            t_ns = time.time_ns()
        return Datagram(data, (str(sender[0]), int(sender[1])), t_ns,
                        bool(flags & socket.MSG_TRUNC))

    def send(self, data: bytes, address: tuple[str, int]) -> bool:
        """Send ``data`` to ``address`` from this socket; return False on a socket error."""
        try:
            self._sock.sendto(data, address)
            return True
        except OSError:
            return False

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()
