# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""What every console script shares: one behaviour on Ctrl-C, SIGTERM and mistakes.

No seed section (the tools' conduct, not the model): ``interrupt`` (the stop rule and
its one line), ``outputs`` (outputs complete or absent), ``workers`` (worker processes
that leave Ctrl-C to their parent). Standard library only, so any layer may use it.
"""
