# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Transports to a motion controller: UDP and serial (pyserial), reported and retried.

Neither ever raises out of :meth:`send` or :meth:`poll`: a failure is counted, kept
as ``last_error`` and retried, and the caller decides what it means for the motion.

- :class:`UdpTransport`: a connected, non-blocking datagram socket, so that a peer
  that is not listening is reported (ECONNREFUSED comes back on the next send; the
  datagram of a send that raises is lost, the next cycle sends a fresher one). An
  unreachable network (ENETUNREACH) is reported the same way. The socket is never
  closed for such errors: UDP has no link to lose.
- :class:`SerialTransport`: the device opened by pyserial (termios, baud rate,
  exclusive access: a second driver on the same controller is refused), each packet
  written with one ``os.write`` on the non-blocking descriptor pyserial opened. A
  full buffer (EAGAIN: the device does not drain) drops the frame rather than
  queueing motion behind it. (pyserial 3.5's own ``write()`` busy-waits with
  ``write_timeout=0`` once the buffer is full, and with a positive timeout raises a
  timeout after writing everything when the process was descheduled meanwhile.) A
  vanished device (unplugged USB: ``SerialException`` or a bare ``OSError(EIO)``)
  closes the port and sets :attr:`SerialTransport.lost`; the port is reopened by
  name every ``retry_s`` (a ``/dev/serial/by-id/...`` name comes back with the
  device).
"""

from __future__ import annotations

import errno
import ipaddress
import os
import socket
from typing import Any


class Transport:
    """Common counters and the interface of a transport (see the module docstring)."""

    kind = ''

    def __init__(self, retry_s: float) -> None:
        """Start closed; nothing is opened before :meth:`poll`."""
        self.retry_s = float(retry_s)
        self.up = False
        self.lost = False  # set when an open link went away (cleared by the caller)
        self.lost_error = ''  # why it went away
        self.packets = 0  # packets handed to the OS whole
        self.errors = 0  # failed sends and failed opens
        self.dropped = 0  # packets not sent (link down, device not draining)
        self.opens = 0
        self.bytes_received = 0
        self.last_error = ''
        self._next_try_s = -float('inf')

    @property
    def description(self) -> str:
        """Return e.g. ``udp 127.0.0.1:9000``."""
        raise NotImplementedError

    def poll(self, now_s: float) -> None:
        """Open the link if it is down and ``retry_s`` has passed since the last try."""
        if self.up or now_s < self._next_try_s:
            return
        self._next_try_s = now_s + self.retry_s
        try:
            self._open()
        except Exception as exc:  # noqa: BLE001 - every failure to open is reported, retried
            self.errors += 1
            self.last_error = f'cannot open {self.description}: {_text(exc)}'
            return
        self.up = True
        self.opens += 1

    def send(self, packet: bytes, now_s: float) -> bool:
        """Send one packet; return whether it was handed over whole (never raises)."""
        self.poll(now_s)
        if not self.up:
            self.dropped += 1
            return False
        return self._send(packet, now_s)

    def close(self) -> None:
        """Close the link (idempotent)."""
        self.up = False

    def _open(self) -> None:
        raise NotImplementedError

    def _send(self, packet: bytes, now_s: float) -> bool:
        raise NotImplementedError


def _text(exc: BaseException) -> str:
    """Return a one-line description of an OS or pyserial error."""
    code = getattr(exc, 'errno', None)
    if code is None and isinstance(exc.__context__, OSError):
        code = exc.__context__.errno  # pyserial keeps the OSError in the context
    name = errno.errorcode.get(code, '') if isinstance(code, int) else ''
    text = str(exc).replace('\n', ' ') or type(exc).__name__
    return f'{text} ({name})' if name and name not in text else text


class UdpTransport(Transport):
    """Datagrams to ``address:port`` (a numeric IPv4 or IPv6 address)."""

    kind = 'udp'

    def __init__(self, address: str, port: int, *, retry_s: float = 1.0) -> None:
        """Check the address and port; raise ValueError with one line if they are bad."""
        super().__init__(retry_s)
        try:
            self.address = str(ipaddress.ip_address(address))
        except ValueError:
            raise ValueError(f'udp_address must be a numeric IP address, got {address!r}'
                             ) from None
        if not (isinstance(port, int) and 1 <= port <= 65535):
            raise ValueError(f'udp_port must be 1..65535, got {port}')
        self.port = port
        self.family = socket.AF_INET6 if ':' in self.address else socket.AF_INET
        self._sock: socket.socket | None = None
        self.refused = 0  # sends that found no listener

    @property
    def description(self) -> str:
        """Return ``udp ADDRESS:PORT``."""
        return f'udp {self.address}:{self.port}'

    def _open(self) -> None:
        sock = socket.socket(self.family, socket.SOCK_DGRAM)
        try:
            sock.setblocking(False)
            sock.connect((self.address, self.port))  # ENETUNREACH without a route
        except OSError:
            sock.close()
            raise
        self._sock = sock

    def _send(self, packet: bytes, now_s: float) -> bool:
        assert self._sock is not None
        self._drain()
        try:
            sent = self._sock.send(packet)
        except ConnectionRefusedError as exc:
            self.refused += 1
            return self._failed(f'{self.description}: nobody listening ({_text(exc)})')
        except BlockingIOError:
            self.dropped += 1
            return self._failed(f'{self.description}: send buffer full, packet dropped')
        except OSError as exc:
            if exc.errno in (errno.EDESTADDRREQ, errno.ENOTCONN, errno.EBADF):
                self.close()  # the socket lost its peer: connect again
            return self._failed(f'{self.description}: {_text(exc)}')
        if sent != len(packet):
            return self._failed(f'{self.description}: only {sent} of {len(packet)} bytes sent')
        self.packets += 1
        return True

    def _failed(self, text: str) -> bool:
        self.errors += 1
        self.last_error = text
        return False

    def _drain(self) -> None:
        """Read what the controller sent back (counted; parsing is the format's)."""
        assert self._sock is not None
        for _ in range(16):
            try:
                data = self._sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:
                self.refused += 1
                self.errors += 1
                self.last_error = f'{self.description}: nobody listening (ECONNREFUSED)'
                return
            except OSError:
                return
            self.bytes_received += len(data)

    def close(self) -> None:
        """Close the socket."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        super().close()


class SerialTransport(Transport):
    """A serial device (pyserial), 8N1 at ``baud``."""

    kind = 'serial'

    def __init__(self, device: str, baud: int, *, retry_s: float = 0.5) -> None:
        """Check the settings (pyserial is imported here); raise ValueError with one line."""
        super().__init__(retry_s)
        if not device:
            raise ValueError('serial_device is empty')
        if not (isinstance(baud, int) and baud > 0):
            raise ValueError(f'serial_baud must be a positive integer, got {baud}')
        import serial  # noqa: F401 - fail at start-up, not at the first packet

        self.device = device
        self.baud = baud
        self._port: Any = None

    @property
    def description(self) -> str:
        """Return ``serial DEVICE @ BAUD``."""
        return f'serial {self.device} @ {self.baud}'

    def poll(self, now_s: float) -> None:
        """Notice a device that vanished while nothing was sent; reopen when due."""
        if self.up and not os.path.exists(self.device):
            self.errors += 1
            self.last_error = f'{self.description}: link lost: the device is gone'
            self.lost, self.lost_error = True, self.last_error
            self.close()
        super().poll(now_s)

    def _open(self) -> None:
        import serial

        if not os.path.exists(self.device):
            raise FileNotFoundError(errno.ENOENT, 'no such device', self.device)
        self._port = serial.Serial(self.device, baudrate=self.baud, timeout=0,
                                   write_timeout=0, exclusive=True)

    def _send(self, packet: bytes, now_s: float) -> bool:
        import serial

        port = self._port
        try:
            if port.out_waiting > 2 * len(packet):
                # The device does not drain: drop this frame (the next one is fresher)
                # rather than queue motion behind it.
                self.dropped += 1
                self.errors += 1
                self.last_error = (f'{self.description}: device not draining '
                                   f'({port.out_waiting} bytes queued), packet dropped')
                return False
            waiting = port.in_waiting
            if waiting:
                self.bytes_received += len(port.read(waiting))
            sent = os.write(port.fd, packet)
        except BlockingIOError:
            self.dropped += 1
            self.errors += 1
            self.last_error = f'{self.description}: device not draining, packet dropped'
            return False
        except (serial.SerialException, OSError) as exc:
            self.errors += 1
            self.last_error = f'{self.description}: link lost: {_text(exc)}'
            self.lost, self.lost_error = True, self.last_error
            self.close()
            return False
        if sent != len(packet):
            self.errors += 1
            self.last_error = f'{self.description}: only {sent} of {len(packet)} bytes written'
            return False
        self.packets += 1
        return True

    def close(self) -> None:
        """Close the port."""
        if self._port is not None:
            try:
                self._port.close()
            except Exception:  # noqa: BLE001 - closing a vanished device may fail: it is closed
                pass
            self._port = None
        super().close()
