# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Test set-up shared by every level: ROS stays on this machine, plots headless."""

import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ.setdefault('ROS_LOG_DIR', os.path.join(os.path.dirname(__file__), '..', 'out',
                                                  'roslog'))
