# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Flight-simulator bridges: FlightGear, JSBSim and X-Plane wire formats to cueing input, no ROS.

Seed 2.2.1 (eq. 2-9: the eye point's lever arm) and 2.2.2.2 (eq. 2-24: Euler-angle
rates to body rates); docs/bridges.md.
"""

from motion_cueing.bridges.protocols import decoder_for, PROTOCOLS
from motion_cueing.bridges.sample import (BridgeError, BridgeOutput, PacketError, REASONS,
                                          Sample)
from motion_cueing.bridges.session import BridgeSession, SessionLimits

__all__ = ['BridgeError', 'BridgeOutput', 'BridgeSession', 'decoder_for', 'PacketError',
           'PROTOCOLS', 'REASONS', 'Sample', 'SessionLimits']
