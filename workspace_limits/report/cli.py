# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""``workspace_limits_report``: the offline limit report (docs/interfaces.md, seed 3.4, 4.1).

Kept apart from the library: parse options, load, run :func:`build_report`, turn
every expected error into one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
from concurrent.futures import as_completed
import ctypes
import math
import multiprocessing
import os
from pathlib import Path
import sys
import time
from typing import Any, NoReturn, Sequence

from motion_cueing.console.interrupt import EXIT_USAGE, held, keep, run_cli
from motion_cueing.console.outputs import Staged
from motion_cueing.console.workers import WorkerPool
from motion_cueing.model.params import DOF_NAMES, load_params, MotionCueingParams, ParamsError
from workspace_limits.io.reader import ReportInputError
from workspace_limits.compute import make_settings, METHODS
from workspace_limits.exact import LimitsError
from workspace_limits.filtering import FilterError
from workspace_limits.io.load import (EXTENSIONS_TOPIC, load_extensions_csv,
                                      load_poses_csv, POSE_TOPIC, Recording, static_pose)
from workspace_limits.io.chunks import ChunkSource, info_of
from workspace_limits.io.spill import open_recording
from workspace_limits.report.pipeline import build_report, ReportOptions
from workspace_limits.report.summary import FINDING_KINDS, Thresholds
from workspace_limits.io.timeline import timeline_warning

PROG = 'workspace_limits_report'
EXIT_ERROR = EXIT_USAGE

DESCRIPTION = """\
Dynamic workspace limits of a recorded platform trajectory, with the evaluation
figures and findings of an improved motion-cueing evaluation (Marodi, sections
3.4 and 4.1).

Inputs (exactly one kind):
  BAG ...                 rosbag2 directories (sqlite3 or mcap) or single .mcap files;
                          poses from motion/platform_pose, else motion/actuator_feedback
                          through the inverse transformation. Several bags: one report
                          each in DIR/<bag name>/ and DIR/summary.csv side by side.
  --pose X Y Z ROLL PITCH YAW   one static pose (m, rad)
  --poses-csv FILE        columns time_s,x,y,z,roll,pitch,yaw (s, m, rad)
  --extensions-csv FILE   columns time_s,actuator_1,...,actuator_6 (s, m)

Outputs in DIR (per input):
  limits.csv              one row per pose sample: time_s, the pose, and
                          <dof>_lower,<dof>_upper of every DOF (unfiltered; empty
                          limits (nan) where the pose is outside the stroke)
  summary.json            evaluation figures and findings (keys: docs/report.md)
  trajectory_limits.png   each DOF with its limits vs time (Fig. 3.13 form), or
                          for --pose the ranges around the pose (Figs. 3.6-3.8 form)
  workspace_use.png, command_vs_achieved.png, actuator_extensions.png,
  inputs.png              when the input has the signals they need
  report.md               the figures, findings and settings on one page
  animation.gif, animation_still.png
                          with --animation: the platform over the recording

Exit status: 0 report written (whatever it found), 2 bad input or option (one
line on stderr naming the problem), 130 stopped by Ctrl-C (one line; a report is
written beside DIR and moved in when complete, so DIR holds complete reports only).
"""


class _Parser(argparse.ArgumentParser):
    """Argument parser whose errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Print one line and exit 2 (argparse prints usage plus a line)."""
        self.exit(EXIT_ERROR, f'{PROG}: error: {message}\n')


def _fraction(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise argparse.ArgumentTypeError(f'must be within [0, 1], got {text}')
    return value


def _nonneg(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f'must be a finite number >= 0, got {text}')
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {text}')
    return value


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser (every option explained in --help)."""
    th = Thresholds()
    p = _Parser(prog=PROG, description=DESCRIPTION,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('bags', nargs='*', metavar='BAG', type=Path,
                   help='rosbag2 directory or .mcap file (several allowed)')
    p.add_argument('--out', required=True, type=Path, metavar='DIR',
                   help='output directory (created if missing; files in it are replaced)')
    src = p.add_argument_group('other inputs (instead of bags)')
    src.add_argument('--pose', nargs=6, type=float, metavar=('X', 'Y', 'Z', 'ROLL', 'PITCH',
                                                             'YAW'),
                     help='one static pose: x, y, z in m (motion_base_ned, z down), '
                     'roll, pitch, yaw in rad')
    src.add_argument('--poses-csv', type=Path, metavar='FILE',
                     help='trajectory CSV with header time_s,x,y,z,roll,pitch,yaw')
    src.add_argument('--extensions-csv', type=Path, metavar='FILE',
                     help='actuator log CSV with header time_s,actuator_1,...,actuator_6 '
                     '(m from mid-stroke), converted to poses by the inverse transformation')
    bag = p.add_argument_group('bag topics')
    bag.add_argument('--source', choices=('auto', 'pose', 'extensions'), default='auto',
                     help='pose source: auto (default: the pose topic if the bag has it, '
                     'else the extensions topic), pose, or extensions')
    bag.add_argument('--pose-topic', metavar='TOPIC',
                     help=f'geometry_msgs/PoseStamped topic (default {POSE_TOPIC}; with or '
                     'without leading slash; also matches a namespaced /NS/... topic)')
    bag.add_argument('--extensions-topic', metavar='TOPIC',
                     help=f'sensor_msgs/JointState topic of actuator_1..6 (default '
                     f'{EXTENSIONS_TOPIC}). A topic named with either option must be in '
                     'the bag (else exit 2, listing the bag\'s topics)')
    lim = p.add_argument_group('limits')
    lim.add_argument('--config', type=Path, metavar='FILE',
                     help='ROS 2 parameters YAML (default: the packaged seed defaults, '
                     'config/motion_cueing.yaml)')
    lim.add_argument('--set', metavar='KEY=VALUE', action='append', default=[],
                     help='override one parameter of --config (repeatable): a dotted YAML key '
                     'and a YAML value, e.g. --set platform.usable_stroke_m=0.6')
    lim.add_argument('--stroke-m', type=float, metavar='S',
                     help='half stroke the limits respect, m (default platform.usable_stroke_m)')
    lim.add_argument('--method', choices=METHODS, default='exact',
                     help='exact (default: closed form, the true limits) or steepest_descent '
                     "(the seed's constant-step method, a reference; slow)")
    lim.add_argument('--step', type=float, metavar='STEP',
                     help='constant step of steepest_descent (default limits.seed_step)')
    lim.add_argument('--filter-tau-s', type=_nonneg, metavar='T',
                     help='time constant of the first-order low-pass applied to the plotted '
                     'limits, s (default limits.filter_tau_s; 0 = none). limits.csv is '
                     'always unfiltered')
    fin = p.add_argument_group('finding thresholds (docs/report.md)')
    fin.add_argument('--near-limit-fraction', metavar='F', type=_fraction,
                     default=th.near_limit_fraction,
                     help='near_limit when the headroom is below this fraction of the DOF\'s '
                     'neutral range (default %(default)s)')
    fin.add_argument('--range-restricted-fraction', metavar='F', type=_fraction,
                     default=th.range_restricted_fraction,
                     help='range_restricted when more than this fraction of a DOF\'s neutral '
                     'range is taken by another DOF (default %(default)s)')
    fin.add_argument('--range-cause-min', metavar='F', type=_fraction,
                     default=th.range_cause_min,
                     help='the DOF blamed for a restriction must be at least this fraction '
                     'of its neutral half-range out (default %(default)s)')
    fin.add_argument('--tilt-min-rad', metavar='RAD', type=_nonneg, default=th.tilt_min_rad,
                     help='tilt targets below this are not checked, rad (default %(default)s)')
    fin.add_argument('--tilt-min-duration-s', metavar='S', type=_nonneg,
                     default=th.tilt_min_duration_s,
                     help='a tilt target must be held this long to be checked, s '
                     '(default %(default)s)')
    fin.add_argument('--tilt-reached-fraction', metavar='F', type=_fraction,
                     default=th.tilt_reached_fraction,
                     help='tilt_target_not_reached when the peak tilt stays below this '
                     'fraction of the target although the limits allowed it (default '
                     '%(default)s)')
    fin.add_argument('--tilt-sustain-fraction', metavar='F', type=_nonneg,
                     default=th.tilt_sustain_fraction,
                     help='a tilt target counts as sustained only at the level it held for '
                     'this fraction of the tilt channel\'s time constant 1/(gamma g) '
                     '(default %(default)s); shorter peaks are not checked')
    fin.add_argument('--tracking-min-excursion', metavar='X', type=_nonneg,
                     default=th.tracking_min_excursion,
                     help='DOF whose command stays within this (m or rad) are not checked '
                     'for tracking (default %(default)s)')
    fin.add_argument('--tracking-attenuation', metavar='F', type=_fraction,
                     default=th.tracking_attenuation,
                     help='tracking_error when the achieved peak is more than this fraction '
                     'below the commanded one (default %(default)s)')
    fin.add_argument('--tracking-lag-s', metavar='S', type=_nonneg, default=th.tracking_lag_s,
                     help='tracking_error when the achieved pose lags the command by more, s '
                     '(default %(default)s)')
    fin.add_argument('--tracking-rms-fraction', metavar='F', type=_fraction,
                     default=th.tracking_rms_fraction,
                     help='tracking_error when the RMS difference between achieved and '
                     'commanded exceeds this fraction of the commanded peak (default '
                     '%(default)s)')
    run = p.add_argument_group('running')
    run.add_argument('--jobs', type=_positive_int, default=os.cpu_count() or 1, metavar='N',
                     help='worker processes for several bags (default: the number of cores, '
                     '%(default)s here)')
    run.add_argument('--scheduler', metavar='ADDRESS',
                     help='several bags: report them on the Dask cluster of this scheduler '
                     '(e.g. tcp://host:8786) instead of --jobs local processes; the workers '
                     'must reach the bags and DIR under the same paths (docs/cluster.md)')
    run.add_argument('--no-perception', action='store_true',
                     help='no perception section (perception.csv, perception.png and the '
                     'perception findings), even when the bag has aircraft/imu')
    run.add_argument('--no-figures', action='store_true',
                     help='write limits.csv, summary.json and report.md only')
    run.add_argument('--animation', action='store_true',
                     help='also write animation.gif (and animation.mp4 where ffmpeg is '
                     'installed) of the platform over the recording, legs coloured by stroke '
                     'use, and animation_still.png (docs/view.md)')
    run.add_argument('--animation-frames', type=_positive_int, default=150, metavar='N',
                     help='frames of the animation, taken evenly from the recording and '
                     'played at 20 per second (default %(default)s)')
    run.add_argument('--quiet', action='store_true',
                     help='no progress output (progress goes to stdout, errors to stderr)')
    return p


def _fail(message: str) -> int:
    sys.stderr.write(f'{PROG}: error: {message}\n')
    return EXIT_ERROR


def _thresholds(args: argparse.Namespace) -> Thresholds:
    return Thresholds(near_limit_fraction=args.near_limit_fraction,
                      range_restricted_fraction=args.range_restricted_fraction,
                      range_cause_min=args.range_cause_min,
                      tilt_min_rad=args.tilt_min_rad,
                      tilt_min_duration_s=args.tilt_min_duration_s,
                      tilt_reached_fraction=args.tilt_reached_fraction,
                      tilt_sustain_fraction=args.tilt_sustain_fraction,
                      tracking_min_excursion=args.tracking_min_excursion,
                      tracking_attenuation=args.tracking_attenuation,
                      tracking_lag_s=args.tracking_lag_s,
                      tracking_rms_fraction=args.tracking_rms_fraction)


def _load(kind: str, value: Any, params: MotionCueingParams, args: argparse.Namespace,
          out_dir: Path) -> Recording | ChunkSource:
    geometry = params.platform
    if kind == 'bag':
        # Spilled into the output directory (not /tmp, often memory), handed out in
        # chunks, removed after the report (workspace_limits/io/spill.py).
        out_dir.mkdir(parents=True, exist_ok=True)
        return open_recording(value, geometry, source=args.source,
                              pose_topic=args.pose_topic,
                              extensions_topic=args.extensions_topic, directory=out_dir)
    if kind == 'poses_csv':
        return load_poses_csv(value, geometry)
    if kind == 'extensions_csv':
        return load_extensions_csv(value, geometry)
    return static_pose(value)


def _run_one(kind: str, value: Any, out_dir: Path, params: MotionCueingParams,
             options: ReportOptions, args: argparse.Namespace, verbose: bool
             ) -> dict[str, Any]:
    """Load and report one input; raise ReportInputError/ParamsError on bad input."""
    label = Path(value).name if kind != 'pose' else 'pose'

    def say(msg: str) -> None:
        if verbose:  # progress on stdout: stderr carries only the one error line
            sys.stdout.write(f'{PROG}: {label}: {msg}\n')
            sys.stdout.flush()

    start = time.perf_counter()
    recording = _load(kind, value, params, args, out_dir)
    try:
        info = recording.info if not isinstance(recording, Recording) else info_of(recording)
        if info.samples_used == 0:
            raise ReportInputError(f'{value}: no usable pose sample (all '
                                   f'{info.total_samples} skipped: '
                                   + ', '.join(f'{k} {v}' for k, v in info.skipped.items())
                                   + ')')
        warning = timeline_warning(info.timeline)
        if warning:  # one line, whatever --quiet says: the evaluation is of a part
            sys.stderr.write(f'{PROG}: warning: {label}: {warning}\n')
            sys.stderr.flush()
        say(f'read {info.samples_used} pose samples from {info.source} '
            f'({time.perf_counter() - start:.1f} s, {sum(info.skipped.values())} skipped)')
        return build_report(recording, params, options, out_dir, progress=say)
    finally:
        close = getattr(recording, 'close', None)
        if close is not None:
            close()


def _worker(job: tuple[str, Any, Path, MotionCueingParams, ReportOptions,
                       argparse.Namespace]) -> tuple[str, dict[str, Any] | None, str | None]:
    """Run one bag in a worker process: (name, summary or None, error or None)."""
    kind, value, out_dir, params, options, args = job
    fix_mmap_threshold()  # a spawned worker or a Dask worker is a process of its own
    try:
        return out_dir.name, _run_one(kind, value, out_dir, params, options, args, False), None
    except (ReportInputError, ParamsError, ValueError) as exc:
        return out_dir.name, None, str(exc).splitlines()[0] if str(exc) else repr(exc)


def findings_line(summary: dict[str, Any]) -> str:
    """Return the printed summary: finding counts and the criteria not evaluated."""
    counts = {k: v for k, v in summary.get('finding_counts', {}).items() if v}
    text = (f'{PROG}: {sum(counts.values())} finding(s)'
            + (' (' + ', '.join(f'{k} {v}' for k, v in counts.items()) + ')' if counts else '')
            + f' from {", ".join(summary.get("criteria_evaluated", []))}\n')
    for item in summary.get('not_evaluated', []):
        what = ', '.join(item['missing']) or item['reason']
        text += (f'{PROG}: not evaluated: {item["criterion"]} '
                 + (f'(missing {what})' if item['missing'] else f'({what})') + '\n')
    return text


def summary_row(name: str, out_dir: Path, summary: dict[str, Any] | None,
                error: str | None) -> dict[str, Any]:
    """Return one row of summary.csv for a bag."""
    row: dict[str, Any] = {'bag': name, 'status': 'ok' if error is None else 'error',
                           'error': error or '', 'report_dir': str(out_dir)}
    s = summary or {}
    for key in ('duration_s', 'samples_used', 'samples_skipped', 'samples_outside_stroke'):
        row[key] = s.get(key, '')
    counts = s.get('finding_counts', {})
    for kind in FINDING_KINDS:
        row[f'n_{kind}'] = counts.get(kind, '')
    for dof in DOF_NAMES:
        d = s.get('dofs', {}).get(dof, {})
        row[f'{dof}_min_available_range_relative'] = d.get('min_available_range_relative', '')
        row[f'{dof}_fraction_of_time_near_limit'] = d.get('fraction_of_time_near_limit', '')
    return row


def write_summary_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write the side-by-side table of several reports (a few rows: csv module)."""
    import csv

    with path.open('w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ('' if v is None else repr(v) if isinstance(v, float) else v)
                             for k, v in row.items()})


def _unique_dirs(out: Path, bags: Sequence[Path]) -> list[Path]:
    seen: dict[str, int] = {}
    dirs = []
    for bag in bags:
        bag = Path(bag)
        name = bag.stem if bag.suffix in ('.mcap', '.db3') else bag.name
        name = name or 'bag'
        seen[name] = seen.get(name, 0) + 1
        dirs.append(out / (name if seen[name] == 1 else f'{name}_{seen[name]}'))
    return dirs


def fix_mmap_threshold() -> bool:
    """Keep glibc's malloc from raising its mmap threshold; return True if it was set.

    glibc serves a large block from the heap once a block of that size was freed
    (the threshold moves up to it), so a report that allocates and frees chunk
    after chunk leaves freed heap behind and its resident memory grows with the
    recording (measured: 391 MB at 1 h, 421 MB at 2 h). A fixed threshold (128 KiB,
    glibc's default) keeps every large chunk in its own mapping, returned when
    freed: 387 and 388 MB, for about 2.5 s more system time at 1 h. Fixed at 32 MiB
    (every block reused from the heap) it was faster but not as clearly flat (402 to
    405 MB at 1 h and 402 MB at 2 h in one series, 388 and 409 MB in another).
    Elsewhere (not glibc) nothing is changed.
    """
    try:
        libc = ctypes.CDLL(None)
        return bool(libc.mallopt(-3, 128 * 1024))  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        return False


def main(argv: Sequence[str] | None = None) -> int:
    """Run the report CLI; return the exit status (0 ok, 2 bad input, 130 Ctrl-C)."""
    fix_mmap_threshold()
    return run_cli(PROG, _main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    inputs = [k for k, v in (('bag', args.bags), ('pose', args.pose),
                             ('poses_csv', args.poses_csv),
                             ('extensions_csv', args.extensions_csv)) if v]
    if len(inputs) != 1:
        return _fail('give exactly one input: BAG..., --pose, --poses-csv or --extensions-csv'
                     + (f' (got {", ".join(inputs)})' if inputs else ''))
    kind = inputs[0]
    if args.out.exists() and not args.out.is_dir():
        return _fail(f'--out {args.out} exists and is not a directory')
    keep(f'no report written to {args.out}')
    staged = None
    try:
        # Before any work: a bad --out is the one error line, not a late second one.
        # The report is written beside DIR and moved in complete (or not at all).
        try:
            staged = Staged(args.out)
        except OSError as exc:
            return _fail(f'--out {args.out}: {exc.strerror or exc}')
        params = load_params(args.config, set_values=args.set)
        settings = make_settings(params, method=args.method, stroke_m=args.stroke_m,
                                 step=args.step, filter_tau_s=args.filter_tau_s)
        options = ReportOptions(settings=settings, thresholds=_thresholds(args),
                                figures=not args.no_figures,
                                perception=not args.no_perception,
                                animation_frames=args.animation_frames if args.animation
                                else 0)
        verbose = not args.quiet
        if kind != 'bag' or len(args.bags) == 1:
            value = {'bag': args.bags[0] if args.bags else None, 'pose': args.pose,
                     'poses_csv': args.poses_csv,
                     'extensions_csv': args.extensions_csv}[kind]
            summary = _run_one(kind, value, staged.path, params, options, args, verbose)
            staged.commit()
            keep(f'the report in {args.out}/ is complete')
            if verbose:
                sys.stdout.write(findings_line(summary) + f'{PROG}: report in {args.out}/\n')
            return 0
        staged.discard()  # several bags: one staged report each (below)
        return _run_many(args, params, options, verbose)
    except (ReportInputError, ParamsError, LimitsError, FilterError) as exc:
        return _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    except OSError as exc:
        return _fail(f'{exc.filename or ""}: {exc.strerror or exc}')
    finally:
        if staged is not None and not staged.done:
            staged.discard()


def _run_many(args: argparse.Namespace, params: MotionCueingParams, options: ReportOptions,
              verbose: bool) -> int:
    """Report several bags in worker processes or on a cluster; write DIR/summary.csv.

    Each report is written beside its DIR/<bag name> and moved in when it is
    complete, so a stop leaves the finished reports and no half ones.
    """
    dirs = _unique_dirs(args.out, args.bags)
    created = not args.out.exists()
    args.out.mkdir(parents=True, exist_ok=True)
    staged = [Staged(d) for d in dirs]
    by_name = {d.name: st for d, st in zip(dirs, staged)}
    jobs = [('bag', bag, st.path, params, options, args) for bag, st in zip(args.bags, staged)]
    results: dict[str, tuple[dict[str, Any] | None, str | None]] = {}
    workers = min(args.jobs, len(jobs))
    start = time.perf_counter()
    complete: list[str] = []
    partial = args.out / f'.summary.csv.partial-{os.getpid()}'

    def record(done: int, total: int, name: str, summary: dict[str, Any] | None,
               error: str | None) -> None:
        results[name] = (summary, error)
        if error is None:
            by_name[name].commit()
            complete.append(name)
            keep(f'the reports of {len(complete)} of {total} bags are complete in '
                 f'{args.out}/ ({", ".join(complete)}); no summary.csv')
        else:
            by_name[name].discard()
        if verbose:
            state = 'done' if error is None else f'FAILED: {error}'
            sys.stdout.write(f'{PROG}: [{done}/{total} {done / total:4.0%}] '
                             f'{name} {state} ({time.perf_counter() - start:.1f} s)\n')
            sys.stdout.flush()

    try:
        if args.scheduler:
            # Absolute paths: a worker's working directory is not this one (the bags and
            # DIR on storage the workers share).
            jobs = [(kind, Path(bag).absolute(), Path(path).absolute(), p, o, a)
                    for kind, bag, path, p, o, a in jobs]
            from motion_cueing.cluster import ClusterError, DaskJobs
            try:
                with DaskJobs(args.scheduler) as cluster:
                    for done, (_i, (name, summary, error)) in enumerate(
                            cluster.as_completed(_worker, jobs), start=1):
                        record(done, len(jobs), name, summary, error)
            except ClusterError as exc:
                for st in staged:
                    if not st.done:
                        st.discard()
                return _fail(str(exc))
        else:
            # Not fork: the parent may already run numba's thread pool, and forking a
            # process with threads can leave the child dead-locked or killed.
            context = multiprocessing.get_context('spawn')
            with WorkerPool(max_workers=workers, mp_context=context) as pool:
                futures = [pool.submit(_worker, job) for job in jobs]
                for done, future in enumerate(as_completed(futures), start=1):
                    record(done, len(jobs), *future.result())
        rows = [summary_row(d.name, d, *results[d.name]) for d in dirs]
        write_summary_csv(partial, rows)
        with held():
            os.replace(partial, args.out / 'summary.csv')
            keep(f'the {len(complete)} reports and summary.csv in {args.out}/ are complete')
    except BaseException:
        for st in staged:
            if not st.done:
                st.discard()
        partial.unlink(missing_ok=True)
        if created and not complete:
            try:
                args.out.rmdir()  # nothing of ours in it: absent, as before
            except OSError:
                pass
        raise
    failed = [(d.name, results[d.name][1]) for d in dirs if results[d.name][1] is not None]
    for name, error in failed:
        sys.stderr.write(f'{PROG}: error: {error}\n')
    if verbose:
        sys.stdout.write(f'{PROG}: {len(jobs) - len(failed)} of {len(jobs)} reports in '
                         f'{args.out}/, side by side in {args.out / "summary.csv"}\n')
    return EXIT_ERROR if failed else 0


if __name__ == '__main__':
    sys.exit(main())
