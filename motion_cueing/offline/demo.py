# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""``make demo``: the main job on its default scenario, seed test case 1A (3.4.2).

1. the offline closed loop of Fig. 3.9 (no ROS): signals and the Fig. 3.12 / 3.13 figures;
2. the same case through the ROS 2 nodes (``motion_cueing_sim``), recorded to a bag;
3. the offline limit report on that bag (``workspace_limits_report``): limits.csv,
   figures, summary.json with findings, report.md;
4. then the JSBSim 737 V1 cut (``b737_v1_cut``) through the nodes and its report.

``--case NAME`` runs only that case or flight. Each writes into its own folder
``DIR/case_<NAME>/`` (``offline/``, ``bag_case_<NAME>/`` or ``bag_<flight>/``,
``report/``); a run replaces only its own folder, never another case's.

Usage: python -m motion_cueing.offline.demo [--out DIR] [--case NAME] [--time-scale X]

Ctrl-C stops it like every console script (one line naming what was kept, exit 130):
the tool running then stops cleanly itself (its outputs complete or absent), the
demo waits for it and starts nothing more.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time
from typing import Sequence

from motion_cueing.console.interrupt import keep, run_cli

#: The scenarios the demo runs (config test cases), in the order of --help.
CASES = ('1', '1A', '1B')


#: JSBSim flights the demo flies through the nodes after the seed's case
#: (motion_cueing/flight/scenarios/; the engine failure between V1 and VR of thesis 4.1).
FLIGHTS = ('b737_v1_cut',)


def _run(cmd: list[str], what: str) -> None:
    print(f'[demo] {what}: {" ".join(cmd)}', flush=True)
    start = time.perf_counter()
    proc = subprocess.Popen(cmd)
    try:
        proc.wait()
    except KeyboardInterrupt:
        # A terminal's Ctrl-C reached the tool too: let it stop cleanly (its own line,
        # its outputs complete or absent) instead of killing it as subprocess.run would.
        try:
            proc.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)  # the Ctrl-C was sent to the demo alone
            try:
                proc.wait(timeout=60.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        raise
    if proc.returncode != 0:
        raise SystemExit(f'[demo] {what} failed with exit status {proc.returncode}')
    print(f'[demo] {what}: done in {time.perf_counter() - start:.1f} s', flush=True)


def case_dir(out: Path, case: str) -> Path:
    """Return the folder of one case's outputs, ``out/case_<case>``."""
    return out / f'case_{case}'


def fresh_case_dir(out: Path, case: str) -> Path:
    """Empty (or create) the folder of ``case`` under ``out``; leave everything else."""
    folder = case_dir(out, case)
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    return folder


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; return the exit status (130 after Ctrl-C)."""
    return run_cli('demo', _main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m motion_cueing.offline.demo', description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=Path, default=Path('out/demo'),
                        help='output directory; the case writes DIR/case_<NAME>/ and '
                        'replaces only that folder (default out/demo)')
    parser.add_argument('--case', default=None, choices=CASES + FLIGHTS,
                        help='run only this test case or flight (default: case 1A, then '
                             'the flights ' + ', '.join(FLIGHTS) + ')')
    parser.add_argument('--time-scale', type=float, default=4.0,
                        help='run the ROS simulation this many times faster than real '
                             'time (stamps stay those of the scenario; default 4)')
    args = parser.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('MPLBACKEND', 'Agg')

    bin_dir = Path(sys.executable).parent
    jobs = ('1A',) + FLIGHTS if args.case is None else (args.case,)
    reports: list[tuple[str, Path]] = []
    folders: list[Path] = []
    for case in jobs:
        done = ', '.join(str(f) for f in folders) or 'no case'
        keep(f'{done} complete; {case_dir(args.out, case)} holds the steps of case {case} '
             'finished before the stop')
        folder = fresh_case_dir(args.out, case)
        report_dir = folder / 'report'
        if case in CASES:
            bag_dir = folder / f'bag_case_{case}'  # the report is named after the bag
            _run([str(bin_dir / 'motion_cueing_offline'), '--case', case, '--out',
                  str(folder / 'offline')], 'offline closed loop (no ROS)')
            _run([str(bin_dir / 'motion_cueing_sim'), '--case', case, '--out', str(bag_dir),
                  '--time-scale', str(args.time_scale)], 'ROS 2 closed loop into a bag')
            what = f'case {case}'
        else:
            # A JSBSim flight (the engine failure between V1 and VR of thesis 4.1): 30 Hz
            # for 60 s, at most 2x real time so that a loaded machine keeps up.
            bag_dir = folder / f'bag_{case}'
            _run([str(bin_dir / 'motion_cueing_sim'), '--case', case, '--out', str(bag_dir),
                  '--time-scale', str(min(args.time_scale, 2.0))],
                 f'JSBSim flight {case} into a bag')
            what = case
        _run([str(bin_dir / 'workspace_limits_report'), str(bag_dir), '--out',
              str(report_dir)], f'workspace-limit report of {what}')
        reports.append((what, report_dir))
        folders.append(folder)
    keep(', '.join(str(f) for f in folders) + ' complete')

    for what, rdir in reports:
        summary = json.loads((rdir / 'summary.json').read_text())
        findings = summary.get('findings', [])
        print(f'\n[demo] {what}: {len(findings)} finding(s)')
        for item in findings:
            print(f"  - {item.get('kind')} {item.get('dof', '')} at "
                  f"{item.get('t_s', float('nan')):.1f} s: {item.get('message')}")
        for item in summary.get('not_evaluated', []):
            print(f"  - not evaluated: {item.get('criterion')}: {item.get('reason')}")
    print('\n[demo] outputs:')
    for path in sorted(p for f in folders for p in f.rglob('*')):
        if path.suffix in ('.png', '.md', '.json', '.csv') and path.is_file():
            print(f'  {path}')
    print(f'\n[demo] start with {reports[0][1] / "report.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
