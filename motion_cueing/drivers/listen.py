# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""A stand-in controller for a bench-top test: receive the driver's UDP packets, decode.

``python -m motion_cueing.drivers.listen --port 9000 [--params-file DRIVER_FILE]
[--config RIG_FILE] [--duration-s T] [--idle-s T]`` binds 127.0.0.1:PORT (or
``--address``), reads each datagram with the packet format of DRIVER_FILE's
``packet_format``, ``axis_bits``, ``axis_format``, ``axis_min_m``, ``axis_max_m``
(the driver's defaults where absent; the stroke from RIG_FILE, default the packaged
parameters) and prints one CSV line per packet (time since the first, s; the six
extensions, m). It stops after ``--duration-s``, or ``--idle-s`` without a packet
once packets came, and then prints a summary line on stderr: packets, rate, packets
that did not follow the template, the extension range. Exit status 0; 1 if a packet
did not follow the template or none came; 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from typing import Any, Sequence

import numpy as np

from motion_cueing.drivers import DriverError
from motion_cueing.drivers.packet import AxisMapping, DEFAULT_TEMPLATE, PacketFormat
from motion_cueing.model.params import load_params, ParamsError, read_ros_parameters_yaml


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='python -m motion_cueing.drivers.listen',
                                description='Receive and decode motion_driver_node packets '
                                            '(a controller stand-in for bench tests).')
    p.add_argument('--port', type=int, required=True, help='UDP port to listen on')
    p.add_argument('--address', default='127.0.0.1', help='address to bind (127.0.0.1)')
    p.add_argument('--params-file', default=None, help="the driver's parameters file")
    p.add_argument('--config', default=None, help='the rig parameters file (for the stroke)')
    p.add_argument('--duration-s', type=float, default=60.0, help='stop after this long')
    p.add_argument('--idle-s', type=float, default=3.0,
                   help='stop this long after the last packet')
    return p


def packet_format(driver_values: dict[str, Any], stroke_m: float) -> PacketFormat:
    """Return the driver's packet format from its parameters (the node's defaults)."""
    def value(key: str, default: Any) -> Any:
        for k, v in driver_values.items():
            if k == key or k.endswith('.' + key):
                return v
        return default

    mapping = AxisMapping(int(value('axis_bits', 16)), float(value('axis_min_m', -stroke_m)),
                          float(value('axis_max_m', stroke_m)))
    return PacketFormat(str(value('packet_format', DEFAULT_TEMPLATE)), mapping,
                        str(value('axis_format', 'binary_be')))


def main(args: Sequence[str] | None = None) -> int:
    """Listen, decode, print; return the exit status."""
    opts = _parser().parse_args(args)
    prog = 'listen'
    try:
        stroke = load_params(opts.config).platform.stroke_m
        values = read_ros_parameters_yaml(opts.params_file) if opts.params_file else {}
        fmt = packet_format(values, stroke)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((opts.address, opts.port))
    except (DriverError, ParamsError, OSError, ValueError) as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 2
    sock.settimeout(0.1)
    start = time.monotonic()
    first: float | None = None
    last: float | None = None
    count = bad = 0
    lo, hi = np.inf, -np.inf
    print('time_s,' + ','.join(f'actuator_{i}_m' for i in range(1, 7)), flush=True)
    try:
        while True:
            now = time.monotonic()
            idle = last is not None and now - last > opts.idle_s
            if now - start > opts.duration_s or idle:
                break
            try:
                packet = sock.recv(65536)
            except socket.timeout:
                continue
            last = time.monotonic()
            if first is None:
                first = last
            count += 1
            try:
                ext = fmt.decode(packet)
            except DriverError as exc:
                bad += 1
                print(f'{prog}: packet {count}: {exc}', file=sys.stderr)
                continue
            lo, hi = min(lo, float(np.nanmin(ext))), max(hi, float(np.nanmax(ext)))
            print(f'{last - first:.4f},' + ','.join(f'{e:.6f}' for e in ext), flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        sock.close()
    rate = 0.0
    if first is not None and last is not None and count > 1 and last > first:
        rate = (count - 1) / (last - first)
    print(f'{prog}: {count} packets, {rate:.1f} Hz, {bad} not following the template, '
          f'extensions {lo:+.4f} .. {hi:+.4f} m', file=sys.stderr)
    return 0 if count and not bad else 1


if __name__ == '__main__':
    raise SystemExit(main())
