# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Tuning: the spec, the optimiser on problems with a known optimum, determinism."""

import math

import numpy as np
import pytest

from motion_cueing.model.params import default_flat_parameters, params_from_flat
from motion_cueing.tuning.search import optimise, overrides_for, parse_spec, TuningError, vector_of
from motion_cueing.tuning.report import parameters_yaml, unflatten


def _shifted_sphere(points):
    target = np.array([0.3, -0.7, 1.2])
    return [float(np.sum((p - target) ** 2)) for p in points]


def test_optimiser_finds_known_optimum_within_budget():
    res = optimise(_shifted_sphere, [-2.0] * 3, [2.0] * 3, budget=1500, seed=4,
                   x0=[0.0, 0.0, 0.0])
    assert res.evaluations <= 1500
    np.testing.assert_allclose(res.x_best, [0.3, -0.7, 1.2], atol=0.05)
    assert res.f_best == min(v for _, v, _ in res.history)
    # Never worse than the starting point, which is evaluated first.
    assert res.history[0][1] == pytest.approx(_shifted_sphere([np.zeros(3)])[0])


def test_optimiser_is_deterministic_for_a_seed_and_differs_for_another():
    a = optimise(_shifted_sphere, [-2.0] * 3, [2.0] * 3, budget=200, seed=9)
    b = optimise(_shifted_sphere, [-2.0] * 3, [2.0] * 3, budget=200, seed=9)
    c = optimise(_shifted_sphere, [-2.0] * 3, [2.0] * 3, budget=200, seed=10)
    assert np.array_equal(a.x_best, b.x_best) and a.history == b.history
    assert not np.array_equal(a.x_best, c.x_best)


def test_infeasible_points_are_avoided_not_fatal():
    """A region that fails (inf) around the unconstrained optimum: the search goes round it."""
    def objective(points):
        out = []
        for p in points:
            if p[0] > 0.5:  # infeasible half-space, as a failed evaluation reports it
                out.append(math.inf)
            else:
                out.append(float((p[0] - 1.0) ** 2 + p[1] ** 2))
        return out
    res = optimise(objective, [-2.0, -2.0], [2.0, 2.0], budget=800, seed=1)
    assert res.x_best[0] <= 0.5
    assert res.x_best[0] == pytest.approx(0.5, abs=0.05)  # on the constraint
    assert any(math.isinf(v) for _, v, _ in res.history)


def test_stop_flag_keeps_best_so_far():
    calls = {'n': 0}

    def objective(points):
        calls['n'] += len(points)
        return _shifted_sphere(points)
    res = optimise(objective, [-2.0] * 3, [2.0] * 3, budget=10_000, seed=2,
                   should_stop=lambda: calls['n'] >= 100)
    assert res.stopped == 'interrupted'
    assert res.evaluations < 10_000 and np.isfinite(res.f_best)


def test_spec_parsing_and_overrides():
    flat = default_flat_parameters()
    spec = parse_spec({'parameters': {'scaling.scale[1]': [0.2, 0.9],
                                      'washout.longitudinal.d': [0.2, 2.0]}}, flat)
    assert [p.name for p in spec] == ['scaling.scale[1]', 'washout.longitudinal.d']
    over = overrides_for(spec, [0.4, 1.5], flat)
    assert over['scaling.scale'][1] == 0.4 and over['scaling.scale'][0] == flat[
        'scaling.scale'][0]
    params = params_from_flat(over)
    assert params.washout.longitudinal.d == 1.5
    np.testing.assert_array_equal(vector_of(spec, {**flat, **over}), [0.4, 1.5])
    for bad, words in (({'parameters': {'scaling.scal[0]': [0.1, 1.0]}}, 'scaling.scale'),
                       ({'parameters': {'scaling.scale[9]': [0.1, 1.0]}}, 'index'),
                       ({'parameters': {'scaling.scale[0]': [1.0, 0.1]}}, 'lower < upper'),
                       ({'parameters': {'cases.names': [0.0, 1.0]}}, 'not a double'),
                       ({'parameters': {'rate_hz': 'fast'}}, 'bounds'),
                       ({'params': {}}, "one key 'parameters'")):
        with pytest.raises(TuningError, match=words.replace('[', r'\[')):
            parse_spec(bad, flat)


def test_tuned_yaml_is_a_complete_loadable_parameters_file(tmp_path):
    from motion_cueing.model.params import load_params

    flat = default_flat_parameters()
    flat = {**flat, 'washout.lateral.e': 0.5, 'scaling.scale': [0.4, 0.5, 0.5, 1.0, 1.0, 1.0]}
    path = tmp_path / 'tuned.yaml'
    path.write_text(parameters_yaml(flat))
    params = load_params(path)
    assert params.washout.lateral.e == 0.5 and params.scaling.scale[0] == 0.4
    assert unflatten({'a.b': 1, 'a.c': 2, 'd': 3}) == {'a': {'b': 1, 'c': 2}, 'd': 3}


# ------------------------------------------------------------------- the objective

def _case(name, duration_s):
    from motion_cueing.model.params import load_params
    from motion_cueing.tuning.objective import scenario_input

    return scenario_input(name, load_params()).cut(duration_s)


def test_objective_constraints_on_the_seed_cases():
    from motion_cueing.tuning.objective import evaluate_scenario, INFEASIBLE, ObjectiveSettings

    settings = ObjectiveSettings()
    ok = evaluate_scenario({}, _case('1A', 30.0), settings)
    assert ok.feasible and ok.clamped_samples == 0 and ok.stroke_use < 1.0
    assert 0.0 < ok.objective < INFEASIBLE
    # The perceived surge error dominates case 1A: the simulator gives half the pulse.
    assert ok.rms_error['f_x'] == max(ok.rms_error.values())
    fault = evaluate_scenario({}, _case('1B', 30.0), settings)
    assert not fault.feasible and fault.clamped_samples > 0
    assert fault.objective > INFEASIBLE and 'clamped' in fault.reason
    # Halving the surge scale keeps 1B's commands inside its 0.15 m stroke? Not quite:
    # the violation shrinks, which is what leads the search back to feasibility.
    smaller = evaluate_scenario({'scaling.scale': [0.25, 0.5, 0.5, 1.0, 1.0, 1.0]},
                                _case('1B', 30.0), settings)
    assert smaller.objective < fault.objective
    strict = evaluate_scenario({}, _case('1A', 30.0), ObjectiveSettings(margin_min=0.5))
    assert not strict.feasible and 'margin' in strict.reason


def test_failed_evaluation_is_infeasible_with_a_reason_not_an_exception():
    from motion_cueing.tuning.objective import evaluate_scenario, ObjectiveSettings

    bad = evaluate_scenario({'washout.longitudinal.d': -5.0}, _case('1', 5.0),
                            ObjectiveSettings())
    assert not bad.feasible and bad.reason
    unknown = evaluate_scenario({'washout.longitudinal.dd': 1.0}, _case('1', 5.0),
                                ObjectiveSettings())
    assert not unknown.feasible and 'parameters rejected' in unknown.reason


def _tune(tmp_path, name, *extra):
    import subprocess
    import sys

    out = tmp_path / name
    proc = subprocess.run([sys.executable, '-m', 'motion_cueing.tuning.cli', '--scenarios', '1',
                           '--duration-s', '12', '--budget', '12', '--workers', '2',
                           '--seed', '3', '--out', str(out), '--parameters',
                           str(tmp_path / 'spec.yaml'), *extra],
                          capture_output=True, text=True, timeout=600)
    return proc, out


def test_cli_is_deterministic_writes_loadable_outputs_and_rejects_bad_input(tmp_path):
    import json

    from motion_cueing.model.params import load_params

    (tmp_path / 'spec.yaml').write_text(
        'parameters:\n  scaling.scale[0]: [0.2, 1.0]\n  washout.longitudinal.d: [0.3, 2.0]\n')
    first, out1 = _tune(tmp_path, 'a', '--no-figures')
    assert first.returncode == 0, first.stderr
    second, out2 = _tune(tmp_path, 'b', '--no-figures')
    assert second.returncode == 0, second.stderr
    assert (out1 / 'tuned.yaml').read_text() == (out2 / 'tuned.yaml').read_text()
    summary = json.loads((out1 / 'tuning.json').read_text())
    assert summary['objective_after'] <= summary['objective_before']
    assert summary['search']['evaluations'] == 12
    assert set(summary['scenarios']) == {'1'}
    tuned = load_params(out1 / 'tuned.yaml')
    assert tuned.scaling.scale[0] == pytest.approx(
        summary['parameters']['scaling.scale[0]']['after'])
    assert '| `scaling.scale[0]` |' in (out1 / 'tuning.md').read_text()
    (tmp_path / 'spec.yaml').write_text('parameters:\n  scaling.scal[0]: [0.2, 1.0]\n')
    bad, _ = _tune(tmp_path, 'c')
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert 'did you mean scaling.scale' in bad.stderr


def test_ctrl_c_writes_the_best_result_so_far(tmp_path):
    import json
    import os
    import signal
    import subprocess
    import sys

    out = tmp_path / 'stopped'
    proc = subprocess.Popen([sys.executable, '-m', 'motion_cueing.tuning.cli', '--scenarios', '1',
                             '--duration-s', '8', '--budget', '100000', '--workers', '1',
                             '--no-figures', '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        for line in proc.stdout:  # wait until the search runs
            if 'evaluations, best objective' in line:
                break
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    stop = [ln for ln in err.splitlines() if ln.startswith(
        'motion_cueing_tune: stopped by Ctrl-C (SIGINT); wrote the best result')]
    assert len(stop) == 1 and 'Traceback' not in err, err
    summary = json.loads((out / 'tuning.json').read_text())
    assert summary['search']['stopped'] == 'interrupted'
    assert 0 < summary['search']['evaluations'] < 100000
    assert summary['objective_after'] <= summary['objective_before']
    assert (out / 'tuned.yaml').is_file()


def test_recorded_inputs_are_a_scenario(tmp_path):
    from motion_cueing.model.params import load_params
    from motion_cueing.tuning.objective import (evaluate_scenario, ObjectiveSettings,
                                                scenario_input, ScenarioError)

    rows = ['time_s,f_x,f_y,f_z,p,q,r']
    for k in range(300):  # 10 s at about 30 Hz, irregular steps, a 2 m/s^2 surge pulse
        t = k / 30 + (0.004 if k % 7 == 0 else 0.0)
        rows.append(f'{t:.5f},{2.0 if 30 <= k < 200 else 0.0},0.0,-9.80665,0.0,0.0,0.0')
    path = tmp_path / 'flight.csv'
    path.write_text('\n'.join(rows) + '\n')
    params = load_params()
    sc = scenario_input(str(path), params)
    assert sc.name == 'flight' and sc.f_cg_body_mps2.shape == (300, 3)
    times = np.array([float(r.split(',')[0]) for r in rows[1:]])
    np.testing.assert_allclose(sc.time_s, times - times[0], atol=1e-9)  # its own steps
    score = evaluate_scenario({}, sc, ObjectiveSettings())
    assert score.feasible and score.rms_error['f_x'] > 0.0
    with pytest.raises(ScenarioError, match='unknown scenario'):
        scenario_input('b737_nope', params)


# ------------------------------------------------- a new user's tries (issue 19)

def _cli(tmp_path, *args, timeout=600):
    import subprocess
    import sys

    return subprocess.run([sys.executable, '-m', 'motion_cueing.tuning.cli', *args],
                          capture_output=True, text=True, timeout=timeout, cwd=tmp_path)


def _surge_csv(path, nan_line=None):
    rows = ['time_s,f_x,f_y,f_z,p,q,r']
    for k in range(240):  # 8 s at 30 Hz, a 2 m/s^2 surge pulse
        f_x = 'nan' if k + 2 == nan_line else f'{2.0 if 30 <= k < 150 else 0.0}'
        rows.append(f'{k / 30:.5f},{f_x},0.0,-9.80665,0.0,0.0,0.0')
    path.write_text('\n'.join(rows) + '\n')
    return path


def test_a_scenario_also_held_out_is_refused_in_one_line(tmp_path):
    res = _cli(tmp_path, '--scenarios', '1A', '--holdout', '1A', '--budget', '10',
               '--out', str(tmp_path / 'o'))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert '1A' in res.stderr and 'holdout' in res.stderr
    assert not (tmp_path / 'o').exists()


def test_a_budget_below_the_smallest_population_is_refused_in_one_line(tmp_path):
    from motion_cueing.tuning.search import MIN_BUDGET

    res = _cli(tmp_path, '--scenarios', '1A', '--budget', str(MIN_BUDGET - 1),
               '--out', str(tmp_path / 'o'))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert f'at least {MIN_BUDGET}' in res.stderr and 'Traceback' not in res.stderr
    # The smallest budget runs (optimise directly: no scenario needed).
    out = optimise(_shifted_sphere, [-2.0] * 3, [2.0] * 3, budget=MIN_BUDGET, seed=0)
    assert out.evaluations == MIN_BUDGET


def test_a_recorded_csv_is_tuned_with_figures_and_named_by_its_path(tmp_path):
    import json

    csv_path = _surge_csv(tmp_path / 'my.csv')
    res = _cli(tmp_path, '--scenarios', str(csv_path), '--budget', '5', '--workers', '1',
               '--no-omct', '--out', str(tmp_path / 'o'))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / 'o' / 'tuning.json').read_text())
    assert list(summary['scenarios']) == [str(csv_path)]
    assert (tmp_path / 'o' / 'tuning.md').is_file()
    assert 'before_after.png' in summary['figures']


def test_a_csv_with_a_nan_row_is_refused_as_motion_cueing_offline_refuses_it(tmp_path):
    import subprocess
    import sys

    csv_path = _surge_csv(tmp_path / 'bad.csv', nan_line=200)
    res = _cli(tmp_path, '--scenarios', str(csv_path), '--budget', '5',
               '--out', str(tmp_path / 'o'))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert 'line 200: non-finite value' in res.stderr
    offline = subprocess.run([sys.executable, '-m', 'motion_cueing.offline.cli', '--input-csv',
                              str(csv_path), '--out', str(tmp_path / 'off')],
                             capture_output=True, text=True, timeout=300)
    assert offline.returncode == 2 and 'line 200: non-finite value' in offline.stderr


def test_ctrl_c_in_the_first_seconds_ends_in_one_line_without_a_traceback(tmp_path):
    import os
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, '-m', 'motion_cueing.tuning.cli', '--scenarios',
                             '1A', '--budget', '200', '--workers', '1', '--no-figures',
                             '--out', str(tmp_path / 'o')],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        for line in proc.stdout:  # as soon as it starts working
            if 'building' in line:
                break
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert 'Traceback' not in err and 'TuningError' not in err, err
    assert len(err.strip().splitlines()) == 1 and 'stopped by' in err, err
    assert 'nothing written' in err and not (tmp_path / 'o').exists()


def test_parameters_no_tuned_scenario_excites_stay_at_their_start_values(tmp_path):
    import json

    res = _cli(tmp_path, '--scenarios', '1A', '--duration-s', '12', '--budget', '10',
               '--workers', '2', '--no-figures', '--out', str(tmp_path / 'o'))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / 'o' / 'tuning.json').read_text())
    pars = summary['parameters']
    # Case 1A is a pure surge pulse: nothing moves the lateral or directional channels.
    for name in ('washout.lateral.k_lambda', 'washout.lateral.d', 'washout.lateral.e',
                 'washout.directional.e', 'scaling.scale[1]'):
        assert pars[name]['after'] == pars[name]['before'], name
        assert pars[name]['excited'] is False, name
    assert pars['scaling.scale[0]']['excited'] is True
    md = (tmp_path / 'o' / 'tuning.md').read_text()
    assert 'not excited' in md and 'washout.lateral.d' in md


def test_false_cue_penalty_counts_only_what_the_report_would_report():
    """The objective's penalty uses the report's minimum duration (0.2 s)."""
    from motion_cueing.tuning.objective import penalty_fractions
    from workspace_limits.criteria.perception import PerceptionComparison

    g = 9.80665
    rest = np.array([0.0, 0.0, -g, 0.0, 0.0, 0.0])
    th = np.array([0.17, 0.17, 0.28, 0.0524, 0.0628, 0.0454])
    dt = 0.1
    t = np.arange(0.0, 10.0, dt)
    a = np.zeros((t.size, 6))
    a[:, 0] = 0.5
    s = a.copy()
    s[50, 0] = -0.5  # one sample (0.1 s) opposite: shorter than the report's 0.2 s
    cmp = PerceptionComparison(time_s=t, airplane=a + rest, simulator=s + rest, rest=rest,
                               threshold=th)
    assert penalty_fractions(cmp) == (0.0, 0.0)
    s[60:65, 0] = -0.5  # 0.5 s opposite: a false cue the report lists
    cmp = PerceptionComparison(time_s=t, airplane=a + rest, simulator=s + rest, rest=rest,
                               threshold=th)
    false, tilt = penalty_fractions(cmp)
    assert false == pytest.approx(0.05) and tilt == 0.0
