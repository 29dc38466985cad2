# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""``make scenarios``: every flight scenario through the simulator, one report each.

For each scenario (docs/scenarios.md) in parallel worker processes: ``motion_cueing_sim
--case NAME`` (the ROS 2 nodes, recorded to a bag) on a ROS domain of its own, then
``workspace_limits_report`` on that bag. Writes ``OUT/<name>/bag``, ``OUT/<name>/report``
(report.md, summary.json, figures) and ``OUT/summary.csv`` with one row per scenario:
the input's headline figures (peak specific-force deviation and rates at the cg and at
the pilot's eye point), the platform's (per DOF excursion, smallest available range,
fraction of time near a limit) and the number of findings of each kind.

Usage: python -m motion_cueing.flight.run_scenarios [--out DIR] [--scenarios A,B] [--workers N]
[--time-scale X] [--params-file FILE]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
import contextlib
import csv
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time
from typing import Any, Iterator, Sequence

from motion_cueing.console.interrupt import EXIT_SIGINT, EXIT_SIGTERM, keep, received, run_cli
from motion_cueing.flight.scenario import load_scenario, scenario_names

DOFS = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
FINDING_KINDS = ('tilt_target_not_reached', 'near_limit', 'range_restricted',
                 'tracking_error', 'outside_stroke')
GRAVITY_MPS2 = 9.80665


@contextlib.contextmanager
def _domain(index: int) -> Iterator[int]:
    """Hold a ROS domain id no other process on the machine uses (domain_coordinator)."""
    try:
        from domain_coordinator import domain_id
    except ImportError:  # without it: the caller's domain plus the worker index
        yield (int(os.environ.get('ROS_DOMAIN_ID', '0')) + 1 + index) % 101
        return
    with domain_id() as did:
        yield int(did)


def _input_figures(bag: Path) -> dict[str, float]:
    """Return the peak input figures of a simulator bag (aircraft/* topics)."""
    import numpy as np
    from rosbags.highlevel import AnyReader

    f_cg: list[list[float]] = []
    w: list[list[float]] = []
    f_pilot: list[list[float]] = []
    with AnyReader([bag]) as reader:
        wanted = [c for c in reader.connections
                  if c.topic in ('/aircraft/imu', '/aircraft/pilot_specific_force')]
        for conn, _t, raw in reader.messages(connections=wanted):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/aircraft/imu':
                a, v = msg.linear_acceleration, msg.angular_velocity
                f_cg.append([a.x, a.y, a.z])
                w.append([v.x, v.y, v.z])
            else:
                f_pilot.append([msg.vector.x, msg.vector.y, msg.vector.z])
    out: dict[str, float] = {}
    level = np.array([0.0, 0.0, -GRAVITY_MPS2])
    for key, rows in (('cg', f_cg), ('pilot', f_pilot)):
        arr = np.array(rows).reshape(-1, 3) - level
        for k, ax in enumerate('xyz'):
            out[f'{key}_peak_df_{ax}_mps2'] = float(np.max(np.abs(arr[:, k]))) if len(
                arr) else math.nan
    rates = np.degrees(np.array(w).reshape(-1, 3))
    for k, ax in enumerate('pqr'):
        out[f'peak_{ax}_degps'] = float(np.max(np.abs(rates[:, k]))) if len(rates) else math.nan
    return out


def _run_one(index: int, name: str, out: Path, opts: Any) -> dict[str, Any]:
    """Fly ``name`` through the simulator and report it; return its summary row."""
    bin_dir = Path(sys.executable).parent
    job = out / name
    if job.exists():
        shutil.rmtree(job)
    job.mkdir(parents=True)
    row: dict[str, Any] = {'scenario': name, 'status': 'error', 'error': '',
                           'description': load_scenario(name).description}
    start = time.perf_counter()
    with _domain(index) as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        sim = [str(bin_dir / 'motion_cueing_sim'), '--case', name, '--out', str(job / 'bag'),
               '--time-scale', str(opts.time_scale)]
        if opts.params_file:
            sim += ['--params-file', str(opts.params_file)]
        for attempt in (1, 2):  # a VM stall can starve one run: try it once more
            if received() is not None:
                raise_stop()
            with (job / 'sim.log').open('a') as log:
                proc = subprocess.run(sim, env=env, stdout=log, stderr=subprocess.STDOUT)
            if proc.returncode == 0:
                break
            if proc.returncode in (EXIT_SIGINT, EXIT_SIGTERM) or received() is not None:
                raise_stop()  # stopped (Ctrl-C reached it too): no second attempt
            shutil.rmtree(job / 'bag', ignore_errors=True)
        if proc.returncode != 0:
            row['error'] = f'motion_cueing_sim failed twice (see {job / "sim.log"})'
            return row
        report = [str(bin_dir / 'workspace_limits_report'), str(job / 'bag'), '--out',
                  str(job / 'report'), '--quiet']
        if opts.params_file:
            report += ['--config', str(opts.params_file)]
        if received() is not None:
            raise_stop()
        with (job / 'report.log').open('w') as log:
            proc = subprocess.run(report, env=env, stdout=log, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        row['error'] = f'workspace_limits_report failed (see {job / "report.log"})'
        return row
    summary = json.loads((job / 'report' / 'summary.json').read_text())
    row.update(status='ok', duration_s=summary['duration_s'],
               samples=summary['samples_used'],
               samples_outside_stroke=summary['samples_outside_stroke'],
               report_dir=str(job / 'report'))
    row.update(_input_figures(job / 'bag'))
    for dof in DOFS:
        d = summary['dofs'][dof]
        row[f'{dof}_excursion'] = d['excursion']
        row[f'{dof}_min_available_range_relative'] = d['min_available_range_relative']
        row[f'{dof}_fraction_of_time_near_limit'] = d['fraction_of_time_near_limit']
    counts = summary.get('finding_counts', {})
    for kind in FINDING_KINDS:
        row[f'n_{kind}'] = counts.get(kind, 0)
    row['n_findings'] = sum(counts.values())
    row['wall_s'] = round(time.perf_counter() - start, 1)
    return row


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        cols += [c for c in row if c not in cols]
    return cols


class _Stopped(Exception):
    """A stop arrived: a worker thread starts nothing more."""


def raise_stop() -> None:
    """End a worker thread's scenario (the stop itself is handled in the main thread)."""
    raise _Stopped()


def main(argv: Sequence[str] | None = None) -> int:
    """Run every scenario (or ``--scenarios``) and write the reports; return the status."""
    return run_cli('scenarios_run', _main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m motion_cueing.flight.run_scenarios', description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=Path, default=Path('out/scenarios'))
    parser.add_argument('--scenarios', default=','.join(scenario_names()),
                        help='comma-separated names (default: all)')
    parser.add_argument('--workers', type=int, default=2,
                        help='scenarios run at the same time (default 2)')
    parser.add_argument('--time-scale', type=float, default=1.0,
                        help='simulator speed against real time (default 1: two simulators '
                             'at once on two cores keep up with 30 Hz at real time)')
    parser.add_argument('--params-file', type=Path, default=None)
    opts = parser.parse_args(argv)
    names = [n for n in opts.scenarios.split(',') if n]
    unknown = [n for n in names if n not in scenario_names()]
    if unknown or opts.workers < 1 or not opts.time_scale > 0.0:
        print(f'scenarios_run: error: unknown scenario {unknown[0]!r}' if unknown
              else 'scenarios_run: error: --workers >= 1 and --time-scale > 0',
              file=sys.stderr)
        return 2
    opts.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    pool = ThreadPoolExecutor(max_workers=opts.workers)
    rows = []
    keep(f'no scenario finished ({opts.out}/ holds the bags of those that were flying, '
         'closed); no summary.csv')
    try:
        futures = [pool.submit(_run_one, i, n, opts.out, opts) for i, n in enumerate(names)]
        for future in futures:
            row = future.result()
            rows.append(row)
            keep(f'the reports of {", ".join(r["scenario"] for r in rows)} are in '
                 f'{opts.out}/; no summary.csv')
            print(f"[scenarios] {row['scenario']}: {row['status']} "
                  f"{row.get('n_findings', '-')} finding(s) {row['error']}", flush=True)
    finally:
        # On a stop the running simulators and reports got the Ctrl-C too and stop
        # cleanly; the threads wait for them and start nothing more.
        pool.shutdown(wait=True, cancel_futures=True)
    path = opts.out / 'summary.csv'
    with path.open('w', newline='') as fh:
        writer = csv.DictWriter(fh, fieldnames=_columns(rows), restval='')
        writer.writeheader()
        writer.writerows(rows)
    failed = [r['scenario'] for r in rows if r['status'] != 'ok']
    print(f'[scenarios] {len(rows) - len(failed)} of {len(rows)} scenarios in '
          f'{time.perf_counter() - start:.0f} s; wrote {path}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
