# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The live finding monitor (core, no ROS) against the offline report.

The seed's cases 1A and 1B and a JSBSim 737 take-off are simulated offline, written
to bags and read back as the report reads them; the report's findings of the whole
bag are the expectation, and the monitor is fed the same recording message by
message. Also: the incremental window holds exactly the report's samples, events
pair up, signals that are not subscribed leave their criteria not evaluated, and a
criterion on an extra signal runs once that signal is fed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from motion_cueing.model.params import load_params
from motion_cueing.offline.simulation import run_case, run_signal
from workspace_limits.io.writer import simulation_to_bag
from workspace_limits.compute import compute_limits, make_settings
from workspace_limits.criteria import CRITERIA, Criterion, run_criteria
from workspace_limits.criteria.context import context_from_recording
from workspace_limits.io.load import load_bag
from workspace_limits.monitor import (CONTEXT_SIGNALS, FindingMonitor, KIND_MIN_DURATION,
                                      match_report, MonitorSettings, PERCEPTION_INPUTS, replay,
                                      Ring)
from workspace_limits.report.summary import evaluate


@pytest.fixture(scope='module')
def params():
    return load_params(None)


@pytest.fixture(scope='module')
def recordings(params, tmp_path_factory):
    root = tmp_path_factory.mktemp('monitor')
    out = {}
    for name in ('1A', '1B'):
        out[name] = load_bag(simulation_to_bag(run_case(params, name), root / name),
                             params.platform)
    from motion_cueing.flight.jsbsim_flight import record_flight

    # 40 s: the take-off roll and the lift-off (about 33 s), with the flight model's
    # specific force at the pilot's station as a flight publisher sends it.
    flight = record_flight('b737_takeoff', params.rate_hz, 40.0)
    res = run_signal(params, flight, params.rate_hz, 40.0, name='b737_takeoff')
    out['b737_takeoff'] = load_bag(simulation_to_bag(res, root / 'takeoff',
                                                     pilot_specific_force=True), params.platform)
    return out


def _report(rec, params):
    limits = compute_limits(rec, params, make_settings(params))
    return evaluate(rec, limits, None, params), limits


@pytest.mark.parametrize('name', ['1A', '1B', 'b737_takeoff'])
def test_monitor_findings_equal_report_findings(recordings, params, name, tmp_path):
    """Limit and perception findings (every kind but the whole-record cue_lag)."""
    from workspace_limits.criteria.perception import SAMPLE_KINDS
    from workspace_limits.report.perception import add_perception

    rec = recordings[name]
    summary, _ = _report(rec, params)
    add_perception(rec, params, tmp_path, summary, figures=False)
    monitor = FindingMonitor(params, signals=CONTEXT_SIGNALS + PERCEPTION_INPUTS)
    events = replay(monitor, rec)
    step = monitor.settings.step_s
    expected = [f for f in summary['findings'] if f['kind'] != 'cue_lag']
    missing, extra = match_report(expected, events, step)
    assert summary['findings'], 'the case has findings to compare'
    assert any(f['kind'] in SAMPLE_KINDS for f in expected), 'perception findings too'
    assert not missing and not extra, (missing, extra)
    assert monitor.not_evaluated() == []
    if name == 'b737_takeoff':  # the lift-off's load factor and rotation are missing cues
        assert {(f['kind'], f['dof']) for f in expected} >= {('missing_cue', 'f_z'),
                                                             ('missing_cue', 'q')}
        assert summary['perception_details']['airplane_source'] == \
            'aircraft/pilot_specific_force'
    if name == '1A':  # the pitch-up to the tilt target: the tilt coordination is felt
        assert ('tilt_perceived', 'q') in {(f['kind'], f['dof']) for f in expected}
    # Every start ends once (finish() ends what is still active), starts are unique.
    starts = [(e['kind'], e['dof'], e['t_s']) for e in events if e['event'] == 'start']
    ends = [(e['kind'], e['dof'], e['t_s']) for e in events if e['event'] == 'end']
    assert sorted(starts) == sorted(ends) and len(set(starts)) == len(starts)
    # Latency in scenario time: published at most confirm_steps + 1 steps after the
    # criterion can first be met (start + its own minimum duration), far below 2 s.
    th = monitor.thresholds
    # A perception run is reported once it lasted min_duration_s; its rows come half a
    # differentiation window after their poses.
    perceived = params.perception.min_duration_s + params.perception.differentiation_window_s / 2
    for e in events:
        if e['event'] == 'start':
            met = e['t_s'] + (perceived if e['kind'] in SAMPLE_KINDS else getattr(
                th, KIND_MIN_DURATION.get(e['kind'], ''), 0.0))
            if e['kind'] == 'tracking_error':  # a whole-span figure: met when the
                met = _first_met(rec, params, e, step)  # report of the prefix has it
            assert e['detected_t_s'] - met <= (monitor.settings.confirm_steps + 1) * step
            assert e['detected_t_s'] - met < 2.0


def _first_met(rec, params, event, step):
    """Return the first step time at which the report of the recording so far finds it."""
    ctx = context_from_recording(rec, compute_limits(rec, params, make_settings(params)),
                                 None, params)
    for k in range(1, int(event['detected_t_s'] / step) + 1):
        found, _ = run_criteria(ctx.window(-math.inf, k * step))
        if any(f['kind'] == event['kind'] and f['dof'] == event['dof'] for f in found):
            return k * step
    return event['detected_t_s']


def test_case_1b_live_tilt_finding(recordings, params):
    events = replay(FindingMonitor(params), recordings['1B'])
    tilt = [e for e in events if e['kind'] == 'tilt_target_not_reached']
    assert [(e['event'], e['dof']) for e in tilt] == [('start', 'pitch'), ('end', 'pitch')]
    start, end = tilt
    assert start['level'] == 'error' and 'seed case 1B' in start['message']
    # The end carries the figures of the whole hold (the report's), the start those so far.
    summary, _ = _report(recordings['1B'], params)
    (report,) = [f for f in summary['findings'] if f['kind'] == 'tilt_target_not_reached']
    assert end['figures']['reached_fraction'] == pytest.approx(report['reached_fraction'])
    assert end['t_end_s'] == pytest.approx(report['t_end_s'])


def test_window_holds_exactly_the_reports_samples(recordings, params):
    rec = recordings['1B']
    _, limits = _report(rec, params)
    full = context_from_recording(rec, limits, None, params)
    settings = MonitorSettings(window_s=10.0, step_s=0.5)
    monitor = FindingMonitor(params, settings=settings)
    short = type(rec)(name=rec.name, kind=rec.kind, source=rec.source,
                      time_s=rec.time_s[rec.time_s <= 31.05], pose=rec.pose[rec.time_s <= 31.05],
                      t0_ns=rec.t0_ns, signals={k: (t[t <= 31.05], v[t <= 31.05])
                                                for k, (t, v) in rec.signals.items()})
    replay(monitor, short, finish=False)
    t_end = monitor.health.evaluated_t_s
    assert t_end == pytest.approx(31.0)
    live = monitor.window_context(t_end)
    ref = full.window(t_end - settings.window_s, t_end)
    assert live.n == ref.n > 100
    for key in ('time_s', 'pose', 'lower', 'upper', 'feasible', 'command', 'tilt_target',
                'clamped'):
        np.testing.assert_array_equal(getattr(live, key), getattr(ref, key), err_msg=key)
    # Buffers are pruned to the window: memory does not grow with the history.
    # (plus the samples that arrived after the window's end, for the next step).
    assert live.n <= monitor._t_ns.n <= live.n + int(settings.step_s * 15) + 1
    margin = int((2.0 + settings.step_s) * 15) + 2  # SIGNAL_MARGIN_S before the window
    assert all(live.n <= s.t_ns.n <= live.n + margin for s in monitor._series.values())


def test_ring_matches_a_list_under_appends_and_drops():
    rng = np.random.default_rng(5)
    ring, ref = Ring(2, capacity=4), []
    for _ in range(500):
        if rng.random() < 0.7:
            row = rng.normal(size=2)
            ring.append(row)
            ref.append(row)
        else:
            k = int(rng.integers(0, 4))
            ring.drop_front(k)
            del ref[:k]
        np.testing.assert_array_equal(ring.view(), np.array(ref).reshape(-1, 2))


def test_unsubscribed_signals_leave_their_criteria_not_evaluated(recordings, params):
    monitor = FindingMonitor(params, signals=())
    events = replay(monitor, recordings['1B'])
    skipped = {n['criterion']: n for n in monitor.not_evaluated()}
    assert set(skipped) == {'tilt', 'tracking'}
    assert skipped['tilt']['missing'] == ['tilt_target']
    assert 'motion/diagnostics/tilt_target' in skipped['tilt']['reason']
    kinds = {e['kind'] for e in events}
    assert not kinds & {'tilt_target_not_reached', 'tracking_error'}
    assert monitor.summary()['not_evaluated'] == ['tilt', 'tracking']


def test_a_criterion_on_an_extra_signal_runs_when_it_is_fed(recordings, params):
    """A new criterion (e.g. perception) reads ctx.extra; fed its signal, it runs."""
    def find_surge_input(ctx):
        f_x = ctx.extra['imu'][:, 0]  # aircraft specific force, surge
        hit = np.flatnonzero(np.isfinite(f_x) & (f_x > 1.0))
        if not hit.size:
            return []
        return [{'kind': 'surge_input', 'dof': 'x', 't_s': float(ctx.time_s[hit[0]]),
                 't_end_s': float(ctx.time_s[hit[-1]]), 'message': 'surge input'}]

    crit = CRITERIA + (Criterion('surge', ('surge_input',), find_surge_input,
                                 requires=('imu',)),)
    rec = recordings['1B']
    t_imu, imu = rec.signal('imu')
    without = FindingMonitor(params, criteria=crit)
    assert 'surge_input' not in {e['kind'] for e in replay(without, rec)}
    assert 'surge' in {n['criterion'] for n in without.not_evaluated()}
    with_imu = FindingMonitor(params, criteria=crit,
                              signals=('pose_command', 'tilt_target', 'extensions_command',
                                       'imu'))
    events = [e for e in replay(with_imu, rec) if e['kind'] == 'surge_input']
    first = t_imu[np.flatnonzero(imu[:, 0] > 1.0)[0]]
    assert events and events[0]['event'] == 'start'
    assert abs(events[0]['t_s'] - first) <= 1.0 / 15.0 + 1e-9  # the pulse's first sample


def test_confirmation_drops_the_transient_of_a_short_window(recordings, params):
    """A finding a short window raises and a longer one clears is not published.

    Case 1A: 2.5 s into the run the command is still rising, the pose lags, and the
    tracking criterion on the samples so far fires; with more samples it clears (the
    report of the whole run has no tracking finding). Unconfirmed, it would be one.
    """
    rec = recordings['1A']
    eager = replay(FindingMonitor(params, settings=MonitorSettings(confirm_steps=1)), rec)
    assert 'tracking_error' in {e['kind'] for e in eager}
    monitor = FindingMonitor(params)
    assert 'tracking_error' not in {e['kind'] for e in replay(monitor, rec)}
    assert monitor.health.unconfirmed >= 1


def test_bad_samples_are_dropped_and_counted(params):
    monitor = FindingMonitor(params)
    assert monitor.add_pose(1_000, np.zeros(6))
    assert not monitor.add_pose(1_000, np.zeros(6))  # stamp does not move forward
    assert not monitor.add_pose(2_000, [np.nan, 0, 0, 0, 0, 0])
    assert not monitor.add_pose(3_000, np.zeros(5))
    assert not monitor.add_signal('tilt_target', 1_000, [0.1, np.inf])
    assert not monitor.add_signal('no_such_signal', 1_000, [0.0])
    assert monitor.add_signal('tilt_target', 1_000, [0.0, 0.0])
    s = monitor.summary()
    assert s['messages'] == {'pose': 1, 'tilt_target': 1}
    assert s['rejected'] == {'pose': 3, 'tilt_target': 1, 'no_such_signal': 1}
    with pytest.raises(ValueError, match='step_s'):
        MonitorSettings(step_s=0.0)
    with pytest.raises(ValueError, match='window_s'):
        MonitorSettings(window_s=0.1, step_s=0.5)


def test_actuator_feedback_source_gives_the_reports_findings(recordings, params, tmp_path):
    """Poses from the feedback (the report's --source extensions path) per update."""
    rec = recordings['1B']
    t_fb, fb = rec.signal('extensions')
    monitor = FindingMonitor(params)
    stream = sorted([(t, 0, name, v) for name in monitor.signal_names
                     for t, v in zip(*rec.signal(name))]
                    + [(t, 1, 'fb', v) for t, v in zip(t_fb, fb)], key=lambda s: s[:2])
    events = []
    for t, is_fb, name, v in stream:
        t_ns = rec.t0_ns + int(round(t * 1e9))
        if is_fb:
            assert monitor.add_extensions(t_ns, v)
            events.extend(monitor.update())
        else:
            monitor.add_signal(name, t_ns, v)
    events.extend(monitor.finish())
    summary, _ = _report(rec, params)
    missing, extra = match_report(summary['findings'], events, monitor.settings.step_s)
    assert not missing and not extra, (missing, extra)
    assert monitor.summary()['messages']['extensions'] == fb.shape[0]
