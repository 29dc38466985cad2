# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The rig drawn at its null pose: top view and side view (matplotlib inside).

Top view: x (forward) up the page, y (right) to the right, as seen from above.
Side view: x to the right, up is up (motion_base_ned's -z). Lower joints B_i,
upper joints A_i at the null pose, the legs numbered as in Table 2.2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from motion_cueing.model.kinematics import actuator_vectors
from motion_cueing.model.params import PlatformGeometry


def draw_rig(geometry: PlatformGeometry, path: str | Path, title: str = '') -> Path:
    """Write the top and side view of ``geometry`` at the null pose to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    lower = geometry.lower_joints_base_m
    upper = lower + actuator_vectors(np.zeros(6), geometry)
    fig, (top, side) = plt.subplots(1, 2, figsize=(12, 6),
                                    gridspec_kw={'width_ratios': [1.0, 1.3]})
    _view(top, lower[:, 1], lower[:, 0], upper[:, 1], upper[:, 0])
    top.set_xlabel('y (right), m')
    top.set_ylabel('x (forward), m')
    top.set_title('top view (from above)')
    for circle, pts in (('base', lower), ('platform', upper)):
        r = float(np.mean(np.hypot(pts[:, 0], pts[:, 1])))
        a = np.linspace(0.0, 2 * np.pi, 200)
        top.plot(r * np.sin(a), r * np.cos(a), ':', lw=0.8,
                 color='tab:blue' if circle == 'base' else 'tab:orange')
    _view(side, lower[:, 0], -lower[:, 2], upper[:, 0], -upper[:, 2])
    side.set_xlabel('x (forward), m')
    side.set_ylabel('up (-z), m')
    side.set_title('side view (from the right)')
    side.axhline(0.0, color='0.7', lw=0.6)
    side.text(float(np.min(lower[:, 0])), 0.05, 'platform centroid plane (z = 0)',
              color='0.4', fontsize=8)
    fig.suptitle(title or 'rig at the null pose')
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _view(ax: Any, bx: np.ndarray, by: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> None:
    labels: dict[tuple[float, ...], list[str]] = {}  # legs drawn on top of each other
    for i in range(6):
        ax.plot([bx[i], ux[i]], [by[i], uy[i]], '-', color='0.25', lw=1.6)
        key = tuple(np.round([bx[i], by[i], ux[i], uy[i]], 3))
        labels.setdefault(key, []).append(str(i + 1))
    for (x0, y0, x1, y1), names in labels.items():
        ax.annotate(', '.join(names), xy=(0.5 * (x0 + x1), 0.5 * (y0 + y1)), xytext=(5, 3),
                    textcoords='offset points', fontsize=10, color='tab:red')
    ax.plot(bx, by, 'o', color='tab:blue', label='lower joints B_i')
    ax.plot(ux, uy, 's', color='tab:orange', label='upper joints A_i')
    ax.plot(np.append(ux, ux[0]), np.append(uy, uy[0]), '-', color='tab:orange', lw=0.8)
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, lw=0.3)
    ax.legend(loc='lower right', fontsize=8)
