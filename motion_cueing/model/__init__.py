# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The motion-system model of the seed's chapter 2 (2.2.1 .. 2.2.4): no ROS, no matplotlib.

Parameters, input transform, scaling, the adaptive and classical washouts, ABM2
integration, kinematics (2-67 .. 2-72, 3-1 .. 3-14), actuator model, the cueing step
(numpy reference and compiled kernels), the bounded settle and the command guard; the
model-predictive cueing with the linear vestibular models (4.1) it predicts with.
"""
