# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The geometry helper: Table 2.2 from its circles, the checks, the file it writes.

The circle radii and pair angles are derived here from the packaged Table 2.2
coordinates (mean radius, angles by atan2), independently of the helper's layout
code, and the helper must give those coordinates back within 1 mm.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from motion_cueing.model.kinematics import actuator_extensions, actuator_vectors
from motion_cueing.model.params import (default_params_path, load_params,
                                        read_ros_parameters_yaml)
from motion_cueing.rig.design import check, RigDesign, RigError, segment_distance_m
from workspace_limits.exact import dynamic_limits

BIN = os.path.dirname(sys.executable)
SEED = load_params(None).platform
# The numbers the helper's --help and docs/own_motion_base.md give for Table 2.2.
TABLE_2_2 = ['--base-radius-m', '2.4863', '--base-pair-angle-deg', '14.34',
             '--platform-radius-m', '2.1131', '--platform-pair-angle-deg', '4.133',
             '--neutral-length-m', '3.38', '--platform-height-m', '2.58064']


def circle_numbers(joints: np.ndarray) -> tuple[float, float]:
    """Mean radius and the angle between the two joints of actuators 1 and 2 or 1 and 6."""
    radius = float(np.mean(np.hypot(joints[:, 0], joints[:, 1])))
    angles = np.degrees(np.arctan2(joints[:, 1], joints[:, 0]))
    return radius, angles


def test_table_2_2_from_its_circles_within_1_mm():
    rb, ab = circle_numbers(SEED.lower_joints_base_m)
    rp, ap = circle_numbers(SEED.upper_joints_platform_m)
    base_pair = float(ab[5] - ab[0])  # actuators 6 and 1 share the front-right base pair
    platform_pair = float(ap[0] - ap[1])  # 1 and 2 the front platform pair
    design = RigDesign(base_radius_m=rb, platform_radius_m=rp, base_pair_angle_deg=base_pair,
                       platform_pair_angle_deg=platform_pair, stroke_m=SEED.stroke_m,
                       usable_stroke_m=SEED.usable_stroke_m,
                       neutral_length_m=SEED.neutral_length_m,
                       platform_height_m=float(SEED.lower_joints_base_m[0, 2]))
    g = design.geometry()
    assert np.max(np.abs(g.upper_joints_platform_m - SEED.upper_joints_platform_m)) < 1e-3
    assert np.max(np.abs(g.lower_joints_base_m - SEED.lower_joints_base_m)) < 1e-3
    report = check(g)
    assert report.ok, report.problems
    # The ranges are the exact limits of the seed's own geometry at the null pose.
    seed = dynamic_limits(np.zeros(6), SEED)
    assert np.max(np.abs(report.lower_m - seed.lower)) < 2e-3
    assert np.max(np.abs(report.upper_m - seed.upper)) < 2e-3


def test_mid_stroke_null_pose_from_either_length_or_height():
    common = dict(base_radius_m=1.2, platform_radius_m=0.8, base_pair_angle_deg=20.0,
                  platform_pair_angle_deg=10.0, stroke_m=0.1, usable_stroke_m=0.09)
    by_length = RigDesign(neutral_length_m=1.0, **common).geometry()
    assert np.max(np.abs(actuator_extensions(np.zeros(6), by_length))) < 1e-12
    height = float(by_length.lower_joints_base_m[0, 2])
    by_height = RigDesign(platform_height_m=height, **common).geometry()
    assert abs(by_height.neutral_length_m - 1.0) < 1e-12
    assert check(by_length).ok
    # Legs are the joints' distance: every leg as long as every other (3-fold symmetry).
    lengths = np.linalg.norm(actuator_vectors(np.zeros(6), by_length), axis=1)
    assert np.ptp(lengths) < 1e-12


def test_checks_name_what_is_wrong():
    seedlike = dict(base_radius_m=2.4863, platform_radius_m=2.1131, base_pair_angle_deg=14.34,
                    platform_pair_angle_deg=4.133, stroke_m=0.762, usable_stroke_m=0.6858)
    low = check(RigDesign(neutral_length_m=3.38, platform_height_m=1.5, **seedlike).geometry())
    assert any('usable stroke' in p for p in low.problems)
    # Base and platform joints of each leg at the same angle: every leg in a radial
    # plane, nothing holds the yaw (a singular layout).
    radial = check(RigDesign(2.0, 1.0, 100.0, 20.0, 0.5, 0.4, neutral_length_m=3.0).geometry())
    assert any('singular' in p for p in radial.problems)
    close = check(RigDesign(2.5, 1.0, 30.0, 115.0, 0.762, 0.6858,
                            neutral_length_m=3.38).geometry())
    assert close.min_leg_distance_m < 0.05 and close.closest_legs == (2, 3)
    assert any('legs 2 and 3' in p for p in close.problems)
    with pytest.raises(RigError, match='neutral_length_m or platform_height_m'):
        RigDesign(1.0, 1.0, 10.0, 10.0, 0.1, 0.1)
    with pytest.raises(RigError, match='120'):
        RigDesign(1.0, 1.0, 130.0, 10.0, 0.1, 0.1, neutral_length_m=1.0)


def test_segment_distance_against_a_dense_sampling():
    rng = np.random.default_rng(5)
    s = np.linspace(0.0, 1.0, 401)
    for _ in range(40):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        if _ % 5 == 0:
            q1 = q0 + (p1 - p0) * 0.7  # parallel segments
        a = p0 + s[:, None] * (p1 - p0)
        b = q0 + s[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2))
        exact = segment_distance_m(p0, p1, q0, q1)
        assert exact <= brute + 1e-12 and brute - exact < 5e-3


def test_cli_writes_a_complete_file_and_draws(tmp_path):
    out, png = tmp_path / 'my_rig.yaml', tmp_path / 'my_rig.png'
    res = subprocess.run([os.path.join(BIN, 'motion_cueing_geometry'), *TABLE_2_2,
                          '--out', str(out), '--figure', str(png)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert 'single-DOF ranges' in res.stdout and 'pitch' in res.stdout
    written = load_params(out).platform
    assert np.max(np.abs(written.upper_joints_platform_m
                         - SEED.upper_joints_platform_m)) < 1e-3
    assert np.max(np.abs(written.lower_joints_base_m - SEED.lower_joints_base_m)) < 1e-3
    packaged = read_ros_parameters_yaml(default_params_path())
    mine = read_ros_parameters_yaml(out)
    assert set(mine) == set(packaged)
    assert all(mine[k] == v for k, v in packaged.items() if not k.startswith('platform.'))
    assert png.stat().st_size > 20_000
    again = subprocess.run([os.path.join(BIN, 'motion_cueing_geometry'), *TABLE_2_2,
                            '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and 'exists' in again.stderr


def test_cli_refuses_incomplete_layouts_and_no_file_for_a_failed_check(tmp_path, capsys):
    from motion_cueing.rig.cli import main

    with pytest.raises(SystemExit) as exit_info:  # argparse: a bad number
        main(['--base-radius-m', 'two'])
    assert exit_info.value.code == 2
    capsys.readouterr()
    assert main(['--base-radius-m', '2', '--neutral-length-m', '3']) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and '--platform-radius-m' in err
    out = tmp_path / 'bad.yaml'
    assert main([*TABLE_2_2[:-2], '--platform-height-m', '1.5', '--out', str(out)]) == 1
    assert 'problem:' in capsys.readouterr().out and not out.exists()
