# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""
Console script ``motion_cueing_offline``: the closed loop without ROS (3.4.2).

Inputs: a seed test case, a JSBSim flight, or recorded inputs (``--input-csv``,
``--input-bag``: :mod:`motion_cueing.offline.recorded_input`, the cueing node's input
rules, so a bag gives the node's numbers). Writes DIR/signals.csv (every signal),
DIR/fig_3_12_inputs.png and DIR/fig_3_13_platform.png, and with ``--out-bag`` a
bag in the node topics. Bad arguments or files: one line on stderr, exit status 2;
Ctrl-C: one line, exit 130, the outputs complete or absent (:mod:`motion_cueing.console`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any, NoReturn, Sequence

from motion_cueing.console.interrupt import EXIT_USAGE, keep, run_cli
from motion_cueing.console.outputs import commit_all, discard_all, Staged, staged_bag
from motion_cueing.model.params import load_params, ParamsError

from motion_cueing.flight.scenario import scenario_help, scenario_names

# Names only (the flight model itself is imported when used).
FLIGHT_SCENARIOS = scenario_names()
PROG = 'motion_cueing_offline'


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message}\n')


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog='motion_cueing_offline',
        description=('Run one of the seed\'s motion cueing test cases (thesis 3.4.2: '
                     'a surge specific-force pulse) through the offline closed loop '
                     '(input transform, adaptive cueing, actuator transformation, '
                     'actuator model, inverse transformation) without ROS, and write '
                     'every signal as CSV plus the Fig. 3.12 and Fig. 3.13 plots.'),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=('Cases: 1 (2 m/s^2 pulse), 1A (3 m/s^2), 1B (3 m/s^2 with the command\n'
                'stroke cut, the pitch misses its tilt target). Outputs in DIR:\n'
                'signals.csv, fig_3_12_inputs.png, fig_3_13_platform.png.\n\n'
                'Flight scenarios (--flight NAME; docs/scenarios.md):\n'
                + scenario_help()))
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument('--case', metavar='NAME',
                     help="test case name from the config (seed: '1', '1A', '1B')")
    src.add_argument('--flight', metavar='SCENARIO', choices=FLIGHT_SCENARIOS,
                     help=('instead of a test case, a JSBSim Boeing 737 flight (listed '
                           'below) at its rate (default: the config rate_hz), for its '
                           'duration'))
    src.add_argument('--scenario-file', metavar='FILE', type=Path, default=None,
                     help='a flight scenario file of your own (YAML, docs/scenarios.md)')
    src.add_argument('--input-csv', metavar='FILE', type=Path,
                     help=('recorded inputs: CSV with columns time_s,f_x,f_y,f_z,p,q,r '
                           '[,p_dot,q_dot,r_dot] (s, m/s^2, rad/s, rad/s^2; body FRD at the '
                           'cg; strictly increasing time, irregular steps allowed)'))
    src.add_argument('--input-bag', metavar='BAG', type=Path,
                     help=('recorded inputs: aircraft/imu and aircraft/angular_acceleration '
                           'of a rosbag2, taken as cueing_node takes them'))
    p.add_argument('--out', required=True, metavar='DIR', type=Path,
                   help='output directory (created if missing)')
    p.add_argument('--config', metavar='FILE', type=Path, default=None,
                   help='ROS 2 parameters YAML (default: the packaged seed defaults)')
    p.add_argument('--set', metavar='KEY=VALUE', action='append', default=[],
                   help=('override one parameter of the config (repeatable): a dotted YAML '
                         'key and a YAML value, e.g. --set cases.command_stroke_m=[0.0,0.0,'
                         '0.12]'))
    p.add_argument('--duration-s', metavar='T', type=float, default=None,
                   help=('run length, s (default: the case duration, 50 s; recorded '
                         'inputs: all of them)'))
    p.add_argument('--out-bag', metavar='BAG', type=Path, default=None,
                   help=('also write the results as a rosbag2 (mcap) in the node topics, '
                         'for workspace_limits_report; must not exist'))
    return p


def _fail(message: str) -> int:
    print(f'{PROG}: error: {message}', file=sys.stderr)
    return EXIT_USAGE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit status (0 ok, 2 bad arguments or input, 130 Ctrl-C)."""
    return run_cli(PROG, _main, argv)


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    # Imported here so that --help and argument errors stay fast.
    from motion_cueing.model.cueing import CueingInputError
    from motion_cueing.model.kinematics import KinematicsError
    from motion_cueing.flight.signals import SignalError
    from motion_cueing.offline.simulation import run_case, run_signal, SimulationError, write_csv

    if args.duration_s is not None and not (0.0 < args.duration_s < 1e6):
        return _fail(f'--duration-s must be > 0, got {args.duration_s}')
    if args.out_bag is not None and args.out_bag.exists():
        return _fail(f'--out-bag {args.out_bag} already exists')
    keep(f'nothing written to {args.out}')
    t0_ns = 1_000_000_000  # bag stamp of t = 0 for generated inputs
    rejected = ''
    label = 'case'
    try:
        params = load_params(args.config, set_values=args.set)
        if args.input_csv is not None or args.input_bag is not None:
            from motion_cueing.offline.recorded_input import RecordedInputError
            try:
                result, t0_ns, rejected = _run_recorded(args, params)
            except RecordedInputError as exc:
                return _fail(str(exc))
            label = 'input'
        elif args.flight is not None or args.scenario_file is not None:
            from motion_cueing.flight.jsbsim_flight import (FlightModelError, JSBSimFlight,
                                                            record_flight)
            try:
                scenario = JSBSimFlight.load(args.flight or args.scenario_file)
                rate = scenario.rate_hz or params.rate_hz
                duration = args.duration_s or scenario.duration_s
                flight = record_flight(scenario, rate, duration)
            except FlightModelError as exc:
                return _fail(str(exc))
            result = run_signal(params, flight, rate, duration, name=scenario.name)
        else:
            params.case(args.case)
            result = run_case(params, args.case, duration_s=args.duration_s)
    except (ParamsError, CueingInputError, KinematicsError, SignalError,
            SimulationError) as exc:
        return _fail(str(exc))
    # Written beside their place and moved in at the end: complete or absent.
    staged = []
    try:
        out = Staged(args.out)
        staged.append(out)
        csv_path = write_csv(result, out.path / 'signals.csv')
        from motion_cueing.offline.figures import save_figures
        fig_paths = save_figures(result, out.path)
        if args.out_bag is not None:
            from workspace_limits.io.writer import simulation_to_bag
            bag = staged_bag(args.out_bag)
            staged.append(bag)
            try:
                simulation_to_bag(result, bag.path, t0_ns=t0_ns)
            except OSError as exc:
                raise OSError(f'cannot write bag {args.out_bag}: {exc.strerror or exc}'
                              ) from None
        commit_all(staged)
    except OSError as exc:
        discard_all(staged)
        text = str(exc) if str(exc).startswith('cannot write bag') else (
            f'cannot write to {args.out}: {exc.strerror or exc}')
        return _fail(text)
    except BaseException:
        discard_all(staged)
        raise
    written = [args.out / p.name for p in (csv_path, *fig_paths)]
    if args.out_bag is not None:
        written.append(args.out_bag)
    keep(f'{", ".join(str(p) for p in written)} complete')
    n_clamped = int(result.clamped.any(axis=1).sum())
    # The rate of the samples themselves: for recorded inputs their own (the config's
    # rate_hz only sets the first step and the gap clamp, as in cueing_node).
    rate_hz = _sample_rate_hz(result.time_s, result.rate_hz)
    print(f'{label} {result.name}: {result.time_s.size} samples at {rate_hz:g} Hz'
          + (f' (from the stamps; rate_hz {params.rate_hz:g} sets only the first step and '
             'the gap clamp)' if label == 'input' else '')
          + f', command stroke +-{result.command_stroke_m:g} m, '
          f'{n_clamped} samples with clamped actuator commands{rejected}')
    for path in written:
        print(f'wrote {path}')
    return 0


def _sample_rate_hz(time_s: Any, nominal_hz: float) -> float:
    """Return 1 / the median step of ``time_s`` (rounded to 0.1 Hz), or ``nominal_hz``."""
    import numpy as np

    t = np.asarray(time_s, dtype=np.float64)
    if t.size < 2:
        return float(nominal_hz)
    return round(1.0 / float(np.median(np.diff(t))), 1)


def _run_recorded(args: argparse.Namespace, params: Any) -> tuple[Any, int, str]:
    """Run recorded inputs; return (result, bag stamp of time_s = 0, rejection note)."""
    import numpy as np

    from motion_cueing.offline.recorded_input import (cueing_inputs, read_input_bag,
                                                      read_input_csv, RecordedInputError)
    from motion_cueing.offline.simulation import run_samples

    if args.input_csv is not None:
        recorded = read_input_csv(args.input_csv)
    else:
        recorded = read_input_bag(args.input_bag)
    inputs = cueing_inputs(recorded, params.rate_hz)
    if args.input_csv is not None and inputs.rejected_lines:
        line, reason = inputs.rejected_lines[0]
        raise RecordedInputError(f'{recorded.source} line {line}: {reason} (cueing_node '
                                 'would reject this sample)')
    if inputs.t_ns.size == 0:
        raise RecordedInputError(f'{recorded.source}: no usable input sample')
    # a CSV keeps its own time base; a bag's time counts from its first sample
    t0 = 0 if args.input_csv is not None else int(inputs.t_ns[0])
    keep = np.ones(inputs.t_ns.size, dtype=bool)
    if args.duration_s is not None:
        keep = (inputs.t_ns - inputs.t_ns[0]) < round(args.duration_s * 1e9)
    time_s = inputs.time_s[keep] if t0 == 0 else (inputs.t_ns[keep] - t0) / 1e9
    result = run_samples(params, time_s, inputs.f_cg_mps2[keep], inputs.omega_radps[keep],
                         inputs.dt_s[keep], inputs.omega_dot_radps2[keep],
                         name=Path(recorded.source).stem, rate_hz=params.rate_hz)
    note = ''
    if inputs.rejected['rejected_messages'] or inputs.rejected['rejected_angular_acceleration']:
        note = (f'; rejected as cueing_node would: {inputs.rejected["rejected_messages"]} '
                f'aircraft/imu, {inputs.rejected["rejected_angular_acceleration"]} '
                'aircraft/angular_acceleration messages')
    return result, t0, note


if __name__ == '__main__':
    sys.exit(main())
