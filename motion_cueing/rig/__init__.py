# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Your own motion base: Table 2.2-style joints from a builder's numbers, checks, drawing.

Seed 2.2.3 (Table 2.2, eq. 2-69 .. 2-71), 3.3.1 (inverse transformation) and 3.3.2
(the single-DOF limits); the console script ``motion_cueing_geometry``.
"""
