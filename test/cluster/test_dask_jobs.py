# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The batch tools on a Dask LocalCluster give exactly what they give on local processes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motion_cueing.model.params import load_params


@pytest.fixture(scope='module')
def scheduler():
    """Yield the address of a LocalCluster in this process (worker threads)."""
    distributed = pytest.importorskip('distributed')
    # Nothing listens beyond this process: in-process transport, no dashboard.
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                       dashboard_address=None,
                                       scheduler_kwargs={'dashboard': False})
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _square_plus(shared, item):
    return shared['offset'] + item * item


def test_jobs_come_back_in_order_with_shared_data(scheduler):
    from motion_cueing.cluster import DaskJobs

    items = [5, 3, 3, 9, 0, 1]
    with DaskJobs(scheduler, shared={'offset': 0.5}) as jobs:
        assert jobs.workers == 2
        assert jobs.map_shared(_square_plus, items) == [0.5 + i * i for i in items]
        assert jobs.map(abs, [-2, 3, -4]) == [2, 3, 4]
        done = dict(jobs.as_completed(abs, [-1, -7]))
    assert done == {0: 1, 1: 7}


def test_unreachable_scheduler_is_a_one_line_error():
    from motion_cueing.cluster import ClusterError, connect

    with pytest.raises(ClusterError) as err:
        connect('tcp://127.0.0.1:9', timeout_s=1.0)  # nothing listens on port 9
    assert 'cannot connect to the Dask scheduler tcp://127.0.0.1:9' in str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_omct_on_the_cluster_equals_local(scheduler):
    from motion_cueing.omct.analysis import run_omct

    params = load_params(None)
    kwargs = dict(tests=[1, 4, 7], frequencies_radps=[0.5, 2.0])
    local = run_omct(params, 'adaptive', workers=1, **kwargs)
    cluster = run_omct(params, 'adaptive', scheduler=scheduler, **kwargs)
    assert json.dumps(cluster, sort_keys=True) == json.dumps(local, sort_keys=True)


def _bags(tmp_path):
    from motion_cueing.offline.simulation import run_case
    from workspace_limits.io.writer import simulation_to_bag

    params = load_params(None)
    paths = []
    for case, seconds in (('1A', 12.0), ('1B', 10.0), ('1', 8.0)):
        result = run_case(params, case, duration_s=seconds)
        paths.append(str(simulation_to_bag(result, tmp_path / f'bag_{case}')))
    return paths


def test_report_of_several_bags_on_the_cluster_equals_local(scheduler, tmp_path):
    from workspace_limits.report.cli import main

    bags = _bags(tmp_path)
    assert main([*bags, '--out', str(tmp_path / 'local'), '--jobs', '1', '--quiet',
                 '--no-figures']) == 0
    assert main([*bags, '--out', str(tmp_path / 'dask'), '--scheduler', scheduler,
                 '--quiet', '--no-figures']) == 0
    for name in ('bag_1A', 'bag_1B', 'bag_1'):
        for file in ('limits.csv', 'summary.json', 'report.md', 'perception.csv'):
            a = (tmp_path / 'local' / name / file).read_bytes()
            b = (tmp_path / 'dask' / name / file).read_bytes()
            assert a == b, (name, file)
    rows = [(tmp_path / d / 'summary.csv').read_text().splitlines() for d in ('local', 'dask')]
    assert [r.split(',')[:2] for r in rows[0]] == [r.split(',')[:2] for r in rows[1]]
    findings = json.loads((tmp_path / 'dask' / 'bag_1B' / 'summary.json').read_text())
    assert findings['finding_counts']['tilt_target_not_reached'] == 1  # a real report


def test_tuner_on_the_cluster_equals_local_with_the_same_seed(scheduler, tmp_path):
    from motion_cueing.tuning.cli import main

    spec = tmp_path / 'spec.yaml'
    spec.write_text('parameters:\n  scaling.scale[0]: [0.2, 1.0]\n'
                    '  washout.longitudinal.d: [0.3, 2.0]\n')
    common = ['--scenarios', '1', '--holdout', '1A', '--duration-s', '6', '--budget', '8',
              '--seed', '5', '--parameters', str(spec), '--no-figures']
    assert main([*common, '--out', str(tmp_path / 'local'), '--workers', '1']) == 0
    assert main([*common, '--out', str(tmp_path / 'dask'), '--scheduler', scheduler]) == 0
    local = (tmp_path / 'local' / 'tuned.yaml').read_text()
    assert (tmp_path / 'dask' / 'tuned.yaml').read_text() == local
    a, b = (json.loads((tmp_path / d / 'tuning.json').read_text()) for d in ('local', 'dask'))
    assert a['search']['history'] == b['search']['history']
    assert a['scenarios'] == b['scenarios']
    assert b['search']['scheduler'] == scheduler and a['search']['scheduler'] is None
    assert np.isfinite(b['objective_after']) and b['objective_after'] <= b['objective_before']
