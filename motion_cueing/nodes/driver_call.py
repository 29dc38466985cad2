# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Call the driver's services from a shell without the ros2 CLI (docs/driver.md).

``python -m motion_cueing.nodes.driver_call engage|park|estop|reset [--node NAME]
[--timeout-s T]`` calls ``/NAME/<service>`` (std_srvs/srv/Trigger, NAME default
``motion_driver_node``), prints the answer and exits 0 if it succeeded, 1 if the
driver refused (the message says why), 2 if no driver answered in time. With a full
ROS 2 install ``ros2 service call /motion_driver_node/engage std_srvs/srv/Trigger``
does the same.
"""

from __future__ import annotations

import sys
from typing import Sequence

from motion_cueing.nodes.common import OneLineArgumentParser

SERVICES = ('engage', 'park', 'estop', 'reset')


def main(args: Sequence[str] | None = None) -> int:
    """Call one service; return the exit status."""
    p = OneLineArgumentParser(prog='python -m motion_cueing.nodes.driver_call',
                              description="Call motion_driver_node's Trigger services.")
    p.add_argument('service', choices=SERVICES)
    p.add_argument('--node', default='motion_driver_node', help='the driver node name')
    p.add_argument('--timeout-s', type=float, default=10.0, help='wait this long, s')
    opts = p.parse_args(sys.argv[1:] if args is None else list(args))
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('driver_call', context=context)
    name = f'/{opts.node.strip("/")}/{opts.service}'
    try:
        client = node.create_client(Trigger, name)
        if not client.wait_for_service(timeout_sec=opts.timeout_s):
            print(f'driver_call: error: no {name} within {opts.timeout_s:g} s (is the driver '
                  'running on this ROS_DOMAIN_ID?)', file=sys.stderr)
            return 2
        future = client.call_async(Trigger.Request())
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=opts.timeout_s)
        if not future.done():
            print(f'driver_call: error: {name} did not answer within {opts.timeout_s:g} s',
                  file=sys.stderr)
            return 2
        result = future.result()
        print(f'{opts.service}: {"done" if result.success else "refused"}: {result.message}')
        return 0 if result.success else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    raise SystemExit(main())
