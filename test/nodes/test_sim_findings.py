# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""End to end: the live findings ``motion_cueing_sim`` recorded equal the report's.

The monitor in the simulator runs the report's limit criteria and, on both pilots'
perceived motion (computed inside the monitor from the recorded inputs), its perception
criteria; the report run afterwards on the bag is the expectation: kind, channel or DOF,
start within one monitor step. ``cue_lag`` needs the whole record and is offline only.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from nodes_harness import read_bag

from workspace_limits.monitor import match_report, MonitorSettings

BIN = os.path.dirname(sys.executable)


def _sim_and_report(tmp_path, ros_env, case, duration_s):
    bag = tmp_path / 'bag'
    res = subprocess.run([os.path.join(BIN, 'motion_cueing_sim'), '--case', case,
                          '--duration-s', str(duration_s), '--time-scale', '4', '--out',
                          str(bag)], env=ros_env, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr
    out = tmp_path / 'report'
    rep = subprocess.run([os.path.join(BIN, 'workspace_limits_report'), str(bag), '--out',
                          str(out), '--no-figures', '--quiet'], env=ros_env,
                         capture_output=True, text=True, timeout=180)
    assert rep.returncode == 0, rep.stderr
    summary = json.loads((out / 'summary.json').read_text())
    messages = read_bag(bag)
    events = []
    for _, msg in messages['/motion/diagnostics/findings']:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            events.append({'event': values['event'], 'kind': st.name,
                           'dof': values['dof'] or None, 't_s': float(values['t_s'])})
    return summary, events, messages


# The 737 take-off (40 s, pilot force from the flight model) and case 1A are compared in
# process (test/monitor/test_monitor.py); measured through the simulator too (docs).
@pytest.mark.parametrize('case, duration_s, kinds', [
    ('1B', 12, {'tilt_target_not_reached', 'tracking_error', 'tilt_perceived'}),
])
def test_sim_recorded_findings_equal_the_report(tmp_path, ros_env, case, duration_s, kinds):
    summary, events, messages = _sim_and_report(tmp_path, ros_env, case, duration_s)
    findings = [f for f in summary['findings'] if f['kind'] != 'cue_lag']
    missing, extra = match_report(findings, events, MonitorSettings().step_s)
    assert {f['kind'] for f in findings} >= kinds
    assert not missing and not extra, (missing, extra)
    assert messages['/motion/diagnostics/monitor']  # the periodic summary is recorded
    # The simulator starts perception_node and records what it publishes.
    n_pose = len(messages['/motion/platform_pose'])
    for topic in ('/motion/perception/simulator', '/motion/perception/difference'):
        assert len(messages[topic]) == n_pose, topic
    assert messages['/motion/diagnostics/perception']
    assert messages['/motion/diagnostics/tilt_rate']
    if case == 'b737_takeoff':  # the lift-off: the load factor and the rotation
        assert {(f['kind'], f['dof']) for f in findings} >= {('missing_cue', 'f_z'),
                                                             ('missing_cue', 'q')}
        assert summary['perception_details']['airplane_source'] == \
            'aircraft/pilot_specific_force'
