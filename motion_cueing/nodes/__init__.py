# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 nodes of motion_cueing: the only package that imports rclpy and *_msgs."""

import os

# numpy's OpenBLAS keeps a thread per core busy-waiting after each matrix product: it
# took a whole core from a node (cueing_node with mpc at 60 Hz: 102 % CPU, 63 of 3600
# inputs skipped; with one thread 20 % and none lost, docs/mpc.md). A node steps in one
# thread, so does its BLAS. Set before numpy is first imported; a user's setting wins.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
