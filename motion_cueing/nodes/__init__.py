# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 nodes of motion_cueing: the only package that imports rclpy and *_msgs."""
