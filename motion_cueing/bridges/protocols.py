# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The protocols a bridge speaks, by name, and the decoder of each."""

from __future__ import annotations

from functools import partial

from motion_cueing.bridges.flightgear import decode_generic, decode_native
from motion_cueing.bridges.sample import BridgeError
from motion_cueing.bridges.session import Decoder
from motion_cueing.bridges.xplane import decode_data, RrefSubscription, XPlaneSettings

#: ``protocol`` values of flight_bridge_node (docs/bridges.md).
PROTOCOLS = ('flightgear_native', 'flightgear_generic', 'xplane')


def decoder_for(protocol: str, xplane: XPlaneSettings | None = None,
                rref: RrefSubscription | None = None) -> Decoder:
    """Return the decoder of ``protocol`` (X-Plane: RREF replies if ``rref``, else DATA)."""
    if protocol == 'flightgear_native':
        return decode_native
    if protocol == 'flightgear_generic':
        return decode_generic
    if protocol == 'xplane':
        if rref is not None:
            return rref.decode
        return partial(decode_data, settings=xplane or XPlaneSettings())
    raise BridgeError(f'protocol must be one of {PROTOCOLS}, got {protocol!r}')
