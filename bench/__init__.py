# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks of motion_cueing (`make bench`): speed and memory goals, with figures."""
