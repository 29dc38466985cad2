# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The shipped Foxglove layout and RViz config name the frames and topics that exist.

Neither viewer runs here: these checks hold the files to the project's own names (the
display frame, the marker and scene topics, the plot topics of the contract and of the
live server's channels), so a rename cannot leave them pointing at nothing.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from conftest import REPO_ROOT
from motion_cueing.nodes.common import DIAG_FINDINGS_TOPIC, TOPIC_TYPES, VIEW_TOPIC
from motion_cueing.view.live_server import SCENE_TOPIC, SCHEMAS
from motion_cueing.view.scene import BASE_FRAME, DISPLAY_FRAME

LAYOUT = Path(REPO_ROOT) / 'config/foxglove/motion_cueing.json'
RVIZ = Path(REPO_ROOT) / 'config/rviz/motion_cueing.rviz'


def _leaves(node):
    return [node] if isinstance(node, str) else _leaves(node['first']) + _leaves(node['second'])


def test_foxglove_layout_opens_the_3d_panel_and_plots_real_topics():
    layout = json.loads(LAYOUT.read_text())
    panels = layout['configById']
    assert sorted(_leaves(layout['layout'])) == sorted(panels)
    (three_d,) = [c for k, c in panels.items() if k.startswith('3D!')]
    assert three_d['followTf'] == DISPLAY_FRAME
    assert set(three_d['topics']) == {'/' + VIEW_TOPIC, SCENE_TOPIC}
    assert all(t['visible'] for t in three_d['topics'].values())
    assert three_d['layers']['grid']['frameId'] == DISPLAY_FRAME
    known = {'/' + t for t in TOPIC_TYPES} | set(SCHEMAS)
    plots = [c for k, c in panels.items() if k.startswith('Plot!')]
    assert len(plots) >= 3
    for plot in plots:
        for path in plot['paths']:
            topic = path['value'].split('.')[0]
            assert topic in known, path['value']
    live = [p['value'] for c in plots for p in c['paths']]
    assert any(v.startswith('/motion/view/actuators.stroke_use[') for v in live)
    assert any(v.startswith('/motion/platform_pose.pose.position.') for v in live)
    (diag,) = [c for k, c in panels.items() if k.startswith('DiagnosticSummary!')]
    assert diag['topicToRender'] == '/' + DIAG_FINDINGS_TOPIC


def test_rviz_config_has_the_ned_fixed_frame_and_an_inverted_z_camera():
    config = yaml.safe_load(RVIZ.read_text())
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == BASE_FRAME
    markers = [d for d in manager['Displays'] if d['Class'] == 'rviz_default_plugins/MarkerArray']
    assert [d['Topic']['Value'] for d in markers] == ['/' + VIEW_TOPIC]
    view = manager['Views']['Current']
    assert view['Class'] == 'rviz_default_plugins/Orbit' and view['Invert Z Axis'] is True
