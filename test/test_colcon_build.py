# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The colcon path: ``colcon build`` of this package and a run from its install space.

colcon (``colcon-common-extensions``) and ``ament_package`` come from PyPI
(requirements-test.txt), so the ament_python build a full ROS 2 install would do is
done here for real, into a temporary directory: nothing is written into the source
tree (no build/, install/ or log/ beside the sources).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

from conftest import REPO_ROOT

BIN = Path(sys.executable).parent


def _tree_entries() -> set[str]:
    return {p.name for p in Path(REPO_ROOT).iterdir()}


def test_colcon_build_installs_an_ament_package_that_runs(tmp_path):
    before = _tree_entries()
    build, install, log = tmp_path / 'build', tmp_path / 'install', tmp_path / 'log'
    env = dict(os.environ)
    env['PATH'] = str(BIN) + os.pathsep + env.get('PATH', '')
    res = subprocess.run([str(BIN / 'colcon'), '--log-base', str(log), 'build',
                          '--base-paths', REPO_ROOT, '--build-base', str(build),
                          '--install-base', str(install)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'Summary: 1 package finished' in res.stdout, res.stdout
    assert _tree_entries() == before  # colcon wrote nothing beside the sources
    prefix = install / 'motion_cueing'
    # the ament index resource, package.xml and the parameters file in share/
    assert (prefix / 'share/ament_index/resource_index/packages/motion_cueing').is_file()
    share = prefix / 'share/motion_cueing'
    assert (share / 'package.xml').read_text() == (Path(REPO_ROOT) / 'package.xml').read_text()
    assert ((share / 'config/motion_cueing.yaml').read_text()
            == (Path(REPO_ROOT) / 'config/motion_cueing.yaml').read_text())
    # the 3D view's Foxglove layout and RViz config (docs/view.md)
    for name in ('config/foxglove/motion_cueing.json', 'config/rviz/motion_cueing.rviz'):
        assert (share / name).read_text() == (Path(REPO_ROOT) / name).read_text()
    # ros2 run motion_cueing <exe> runs <prefix>/lib/motion_cueing/<exe>, the prefix
    # found through the ament index of the sourced install space
    lib = prefix / 'lib/motion_cueing'
    for exe in ('cueing_node', 'platform_sim_node', 'inverse_kinematics_node',
                'workspace_limits_node', 'flight_signal_node', 'bag_recorder', 'bag_player',
                'motion_cueing_sim', 'motion_cueing_offline', 'workspace_limits_report'):
        assert os.access(lib / exe, os.X_OK), exe
    out = tmp_path / 'report'
    script = (f'source {install}/setup.bash && '
              f'{sys.executable} -c "from ament_index_python.packages import '
              f"get_package_prefix; print(get_package_prefix('motion_cueing'))\" && "
              f'{lib}/workspace_limits_report --help > /dev/null && '
              f'{lib}/workspace_limits_report --pose 0.1 0 0 0 0.05 0 --out {out}')
    run = subprocess.run(['bash', '-c', script], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.splitlines()[0] == str(prefix)
    summary = json.loads((out / 'summary.json').read_text())
    # the installed script ran the installed package with the installed parameters file
    assert summary['settings']['config'] == str(share / 'config/motion_cueing.yaml')
