# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The 3D view of the motion base, without ROS: the scene, its Foxglove form, the server.

Seed 2.2.3 (Table 2.2, eq. 2-69 .. 2-72: joints, legs and their extensions) and 3.3.2
(the dynamic workspace limits shown as a bar per DOF). One scene description
(:mod:`motion_cueing.view.scene`) feeds the RViz markers of ``visualization_node``, the
Foxglove SceneUpdate (:mod:`motion_cueing.view.scene_update`) and the report's
animation (docs/view.md).
"""
