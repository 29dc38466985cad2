# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Drivers for real motion bases: packet formats, transports, engage/park/estop states.

ROS-free (the node ``motion_cueing.nodes.motion_driver_node`` wraps it); actuators and
extensions as in the seed's Table 2.2 and eq. 2-70, usable stroke of 2.2.3.
"""


class DriverError(ValueError):
    """A driver setting, packet or transport request is invalid."""
