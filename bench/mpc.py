# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the model-predictive cueing (issue 23): its step time and its node.

- ``mpc_step_p50_ms``, ``mpc_step_p99_ms`` (goal <= 5 ms, so a node runs at 100 Hz
  with room): the wall-clock time of one :meth:`CueingPipeline.step` with
  ``cueing.algorithm: mpc`` at 100 Hz (the whole step: eq. 2-9, the airplane pilot's
  perception, the linearisation, the OSQP update and solve, the internal model), over
  case 1A and the 737 take-off resampled at 100 Hz, with the packaged parameters (no
  time budget); the thread's CPU time beside it (what the step costs without the other
  processes of this shared machine), OSQP iterations, solver failures;
- the same with ``mpc.time_budget_s`` 0.004: how often a live node would fall back
  on the shifted plan on this machine at its current load;
- ``node_messages_lost`` (goal 0): ``cueing_node`` with ``cueing.algorithm:=mpc`` and
  ``rate_hz:=60.0`` as its own process, fed aircraft/imu at 60 Hz from this process for
  ``NODE_DURATION_S`` (the driver of :mod:`bench.nodes`), with the latency input stamp ->
  actuator command received.

Writes out_dir/mpc.json and out_dir/mpc_step_time.png. Timing under load is not a
result: the load average is recorded beside every figure.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np

STEP_RATE_HZ = 100.0
NODE_RATE_HZ = 60.0
NODE_DURATION_S = 60.0
GOAL_STEP_MS = 5.0


def _inputs() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Return {name: (f_cg (N, 3), omega (N, 3))} at STEP_RATE_HZ."""
    from motion_cueing.flight.jsbsim_flight import record_flight
    from motion_cueing.flight.signals import case_signal
    from motion_cueing.model.params import params_from_flat

    params = params_from_flat({})
    case = params.case('1A')
    t = np.arange(int(case.duration_s * STEP_RATE_HZ)) / STEP_RATE_HZ
    f, w = case_signal(case, params)(t)
    flight = record_flight('b737_takeoff', STEP_RATE_HZ)
    return {'1A': (np.asarray(f), np.asarray(w)),
            'b737_takeoff': (np.asarray(flight.f_cg_body_mps2),
                             np.asarray(flight.omega_body_radps))}


def step_times(budget_s: float, inputs: dict[str, Any]) -> dict[str, Any]:
    """Time every step of the MPC over the inputs; return percentiles and counts."""
    from motion_cueing.model.cueing import CueingPipeline
    from motion_cueing.model.params import params_from_flat

    params = params_from_flat({'cueing.algorithm': 'mpc', 'rate_hz': STEP_RATE_HZ,
                               'mpc.time_budget_s': budget_s})
    wall, cpu, iters, status = [], [], [], []
    failures = fallbacks = 0
    build_s = []
    load = [round(os.getloadavg()[0], 2)]
    for f_cg, omega in inputs.values():
        start = time.perf_counter()
        pipe = CueingPipeline(params, rate_hz=STEP_RATE_HZ)
        build_s.append(time.perf_counter() - start)
        mpc = pipe.mpc
        assert mpc is not None
        dt = 1.0 / STEP_RATE_HZ
        for k in range(f_cg.shape[0]):
            c0, w0 = time.thread_time(), time.perf_counter()
            pipe.step(f_cg[k], omega[k], dt)
            wall.append(time.perf_counter() - w0)
            cpu.append(time.thread_time() - c0)
            if pipe.mode == 'mpc':
                iters.append(mpc.last_iterations)
                status.append(mpc.last_status)
        failures += mpc.failures
        fallbacks += pipe.mpc_fallbacks
        load.append(round(os.getloadavg()[0], 2))
    w_ms, c_ms = np.array(wall) * 1e3, np.array(cpu) * 1e3
    it = np.array(iters)
    values, counts = np.unique(status, return_counts=True)
    return {'steps': int(w_ms.size), 'wall_ms': w_ms, 'cpu_ms': c_ms,
            'p50_ms': float(np.percentile(w_ms, 50)), 'p90_ms': float(np.percentile(w_ms, 90)),
            'p99_ms': float(np.percentile(w_ms, 99)), 'max_ms': float(w_ms.max()),
            'cpu_p50_ms': float(np.percentile(c_ms, 50)),
            'cpu_p99_ms': float(np.percentile(c_ms, 99)), 'cpu_max_ms': float(c_ms.max()),
            'iterations_p50': float(np.percentile(it, 50)),
            'iterations_p99': float(np.percentile(it, 99)), 'iterations_max': int(it.max()),
            'failures': int(failures), 'fallbacks': int(fallbacks),
            'status_counts': {int(v): int(c) for v, c in zip(values, counts)},
            'build_s': [round(b, 3) for b in build_s], 'load_average_1min': load}


def node_run(out_dir: Path) -> dict[str, Any]:
    """Run cueing_node with mpc at 60 Hz from another process; return loss and latency."""
    from domain_coordinator import domain_id

    from bench.nodes import _drive  # the driver of the 1 kHz node benchmark

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    command = ['-m', 'motion_cueing.nodes.cueing_node', '--ros-args', '-p',
               f'rate_hz:={NODE_RATE_HZ}', '-p', 'cueing.algorithm:=mpc']
    log = out_dir / 'mpc_node.log'
    log.write_text('')
    load0 = round(os.getloadavg()[0], 2)
    with domain_id() as did:
        env['ROS_DOMAIN_ID'] = str(did)
        part = _drive(did, NODE_DURATION_S, env, log, 'cueing', rate_hz=NODE_RATE_HZ,
                      command=command)
    lat = np.asarray(part['latency_ms'])
    state = part['cueing_state']
    return {'node_rate_hz': NODE_RATE_HZ, 'node_duration_s': round(part['elapsed_s'], 2),
            'node_messages_sent': part['n_sent'],
            'node_messages_lost': part['n_sent'] - part['n_received'],
            'node_latency_p50_ms': round(float(np.percentile(lat, 50)), 3),
            'node_latency_p99_ms': round(float(np.percentile(lat, 99)), 3),
            'node_latency_max_ms': round(float(np.max(lat)), 3),
            'node_cpu_percent': round(part['cpu_percent'], 1),
            'node_skipped_inputs': int(state.get('skipped_inputs', -1)),
            'node_mpc_failures': int(state.get('mpc_failures', -1)),
            'node_mpc_held_steps': int(state.get('mpc_held_steps', -1)),
            'node_mpc_mode_at_end': state.get('mpc_mode'),
            'node_bare_process_stalls_over_20ms': part['probe']['gaps'],
            'node_load_average_1min': [load0, round(os.getloadavg()[0], 2)]}


def _plot(runs: dict[str, dict[str, Any]], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    hi = max(10.0, max(float(np.percentile(r['wall_ms'], 99.9)) for r in runs.values()))
    for (name, r), color in zip(runs.items(), ('tab:green', 'tab:olive')):
        ax.hist(np.clip(r['wall_ms'], 0, hi), bins=200, range=(0, hi), histtype='step',
                color=color, label=f'{name}: wall p50 {r["p50_ms"]:.2f}, p99 {r["p99_ms"]:.2f} ms')
        ax.hist(np.clip(r['cpu_ms'], 0, hi), bins=200, range=(0, hi), histtype='step',
                color=color, ls=':', label=f'{name}: thread CPU p50 {r["cpu_p50_ms"]:.2f}, '
                f'p99 {r["cpu_p99_ms"]:.2f} ms')
    ax.axvline(GOAL_STEP_MS, color='k', ls='--', label=f'goal {GOAL_STEP_MS:g} ms')
    ax.set_yscale('log')
    ax.set_xlabel('MPC cueing step, ms (100 Hz, case 1A and 737 take-off)')
    ax.set_ylabel('steps')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out_dir: Path, *, node: bool = True) -> dict[str, Any]:
    """Run the benchmark; write out_dir/mpc.json and mpc_step_time.png; return the dict."""
    import osqp

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs = _inputs()
    runs = {'no budget': step_times(0.0, inputs), 'budget 4 ms': step_times(0.004, inputs)}
    base = runs['no budget']
    result: dict[str, Any] = {
        'mpc_step_p50_ms': round(base['p50_ms'], 3),
        'mpc_step_p99_ms': round(base['p99_ms'], 3),
        'mpc_step_goal_ms': GOAL_STEP_MS,
        'mpc_step_cpu_p50_ms': round(base['cpu_p50_ms'], 3),
        'mpc_step_cpu_p99_ms': round(base['cpu_p99_ms'], 3),
        'mpc_iterations_p50': base['iterations_p50'],
        'mpc_iterations_p99': base['iterations_p99'],
        'mpc_iterations_max': base['iterations_max'],
        'mpc_failures': base['failures'],
        'mpc_steps': base['steps'],
        'mpc_step_rate_hz': STEP_RATE_HZ,
        'mpc_budget_4ms_failures': runs['budget 4 ms']['failures'],
        'mpc_budget_4ms_fallbacks': runs['budget 4 ms']['fallbacks'],
        'mpc_budget_4ms_step_p99_ms': round(runs['budget 4 ms']['p99_ms'], 3),
        'runs': {k: {n: v for n, v in r.items() if n not in ('wall_ms', 'cpu_ms')}
                 for k, r in runs.items()},
        'inputs': list(inputs), 'osqp': osqp.__version__, 'cpu_count': os.cpu_count(),
        'figures': ['mpc_step_time.png'],
    }
    _plot(runs, out_dir / 'mpc_step_time.png')
    if node:
        result.update(node_run(out_dir))
        result['node_messages_lost_goal'] = 0
    (out_dir / 'mpc.json').write_text(json.dumps(result, indent=2) + '\n')
    return result


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1].startswith('-'):
        print('usage: python -m bench.mpc [OUT_DIR]  (default out/bench)')
        sys.exit(0 if sys.argv[1] in ('-h', '--help') else 2)
    print(json.dumps(run(Path(sys.argv[1] if len(sys.argv) > 1 else 'out/bench')), indent=2))
