# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Closed-loop simulator ``motion_cueing_sim`` (docs/interfaces.md; seed Fig. 2.5 / 3.9, 3.4).

``motion_cueing_sim --case NAME --out BAG [--duration-s T] [--storage mcap|sqlite3]
[--params-file FILE] [--processes] [--time-scale X] [--view]`` runs the flight-signal
publisher for a test case, the cueing node, the simulated platform, the
inverse-kinematics node, the live workspace-limits node, the perception node and the
finding monitor (limit and perception findings), and records every topic of the
package (the perception topics too) into the new rosbag2 directory BAG (``--view``:
also the 3D view of visualization_node, with the /tf_static of its display frame,
docs/view.md). By default all nodes share one process and one executor (manual
composition; the signal then waits while the executor is more than ``HOLD_AHEAD_S`` of
samples behind, so that no queue overflows on a loaded machine); ``--processes``
starts each node as its own process. The signal starts only once every subscription
has matched and the run ends by itself when the answers to the last sample are
recorded. Case 1B's ``command_stroke_m`` is applied to the cueing node's command
clamp. ``--time-scale`` > 1 runs faster than real time (the stamps stay those of the
scenario).

``--driver FILE`` runs ``motion_driver_node`` (its parameters from FILE, a ROS 2
parameters file; docs/driver.md) in place of the simulated platform: the simulator
engages it before the signal starts, its feedback (what it sent) closes the loop,
and it is parked at the end (the bag holds the parking). With ``--driver-beside``
the simulated platform still closes the loop and the driver only streams to the
controller. A motion base moves in real time: ``--time-scale`` above 1 is refused.
The driver's watchdog is ``SIM_DRIVER_TIMEOUT_S`` (30 s) unless FILE sets
``command_timeout_s``: the simulator's own nodes pause the commands at the start and
on a loaded machine, and the simulator parks the driver itself at the end.

With ``--processes``: if a node process dies (a crash, a SIGKILL) the run stops
with one line naming it and exit status 1; the other nodes are stopped in order
(input first, the recorder last), so the bag is closed with everything recorded
until then. Ctrl-C (SIGINT to the process group) or SIGTERM stops every node
cleanly and closes the bag (one line; exit 130 after Ctrl-C, 143 after SIGTERM).
Either way the ``/dev/shm/fastrtps_*`` files that the node processes left (a killed
process cannot remove them) are removed.
"""

from __future__ import annotations

import argparse
import glob
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any, Sequence

from motion_cueing.nodes.common import (ACTUATOR_COMMAND_TOPIC, ACTUATOR_FEEDBACK_TOPIC,
                                        ANGULAR_ACCELERATION_TOPIC, DIAG_DRIVER_TOPIC,
                                        DIAG_FINDINGS_TOPIC, DIAG_IK_TOPIC,
                                        DIAG_PLATFORM_GUARD_TOPIC, DIAG_TILT_RATE_TOPIC,
                                        DIAG_TILT_TOPIC, IMU_TOPIC, OneLineArgumentParser,
                                        PILOT_SPECIFIC_FORCE_TOPIC, PLATFORM_COMMAND_TOPIC,
                                        PLATFORM_POSE_TOPIC, TOPIC_TYPES, VIEW_TOPIC,
                                        VIEW_TOPIC_TYPES, WORKSPACE_LIMITS_TOPIC)
from motion_cueing.console.interrupt import EXIT_SIGINT
from motion_cueing.model.params import (load_params, MotionCueingParams, ParamsError,
                                        read_ros_parameters_yaml, TestCase)
from motion_cueing.flight.scenario import Scenario, scenario_help, scenario_names
from motion_cueing.nodes.startup import install_stop_handlers, report_stop, stop_requested

#: Subscriptions each published topic must have matched before the signal starts
#: (the recorder on every topic, plus the next node of the loop on the chain topics).
EXPECTED_SUBSCRIPTIONS = {IMU_TOPIC: 2, ACTUATOR_COMMAND_TOPIC: 2, ACTUATOR_FEEDBACK_TOPIC: 2,
                          PLATFORM_POSE_TOPIC: 2}
# motion_monitor_node (live findings) listens too: it must see the first pose (its t = 0)
# and the first samples of the perception inputs.
for _topic in (ACTUATOR_COMMAND_TOPIC, PLATFORM_POSE_TOPIC, PLATFORM_COMMAND_TOPIC,
               DIAG_TILT_TOPIC, IMU_TOPIC, PILOT_SPECIFIC_FORCE_TOPIC,
               ANGULAR_ACCELERATION_TOPIC, DIAG_TILT_RATE_TOPIC):
    EXPECTED_SUBSCRIPTIONS[_topic] = EXPECTED_SUBSCRIPTIONS.get(_topic, 1) + 1
# perception_node: the airplane's signals, the pose, the tilt rate.
for _topic in (IMU_TOPIC, PILOT_SPECIFIC_FORCE_TOPIC, ANGULAR_ACCELERATION_TOPIC,
               PLATFORM_POSE_TOPIC, DIAG_TILT_RATE_TOPIC):
    EXPECTED_SUBSCRIPTIONS[_topic] += 1
# cueing_node takes the angular acceleration.
EXPECTED_SUBSCRIPTIONS[ANGULAR_ACCELERATION_TOPIC] += 1
#: With --view, visualization_node listens to these too, and the recorder to the view.
VIEW_SUBSCRIPTIONS = (PLATFORM_POSE_TOPIC, PLATFORM_COMMAND_TOPIC, WORKSPACE_LIMITS_TOPIC,
                      DIAG_FINDINGS_TOPIC)


def expected_subscriptions(view: bool) -> dict[str, int]:
    """Return the subscriptions each topic must have before the signal starts."""
    expected = dict(EXPECTED_SUBSCRIPTIONS)
    if view:
        for topic in VIEW_SUBSCRIPTIONS:
            expected[topic] = expected.get(topic, 1) + 1
        expected[VIEW_TOPIC] = 1
    return expected


def recorded_types(view: bool) -> dict[str, str]:
    """Return the recorded topics and their types (the view's with --view)."""
    return {**TOPIC_TYPES, **(VIEW_TOPIC_TYPES if view else {})}


# In the simulator the input ends with the scenario by design: keep the cueing node
# engaged (no settling commands with the node's clock in the bag) until it closes.
SIM_STALE_TIMEOUT_S = 30.0
# The driver's watchdog in the simulator unless its file sets command_timeout_s: the
# simulator's nodes pause the commands at the start (compiling kernels) and on a loaded
# machine; the simulator parks the driver itself at the end (as the cueing node's
# stale timeout, above).
SIM_DRIVER_TIMEOUT_S = SIM_STALE_TIMEOUT_S

#: max_input_wait_s of runs that answer every input (no skipping: not a live platform).
EVERY_INPUT_WAIT_S = 3600.0
MATCH_TIMEOUT_S = 60.0
FINISH_TIMEOUT_S = 20.0
#: In one process the flight signal waits while the answers lag by more than this, s.
HOLD_AHEAD_S = 2.0


#: JSBSim 737 flights accepted as --case (motion_cueing/flight/scenarios/*.yaml).
FLIGHT_SCENARIOS = scenario_names()


class SimError(ValueError):
    """The simulator cannot run with these arguments or did not complete."""


class SimRunError(RuntimeError):
    """A node process died during the run (exit status 1)."""


class SimInterrupted(Exception):
    """SIGINT or SIGTERM arrived: stop, close the bag with what was recorded."""


def _stopped() -> bool:
    """SIGINT or SIGTERM arrived (startup.py's flag, caught from the first instant)."""
    return stop_requested()


def _parser() -> OneLineArgumentParser:
    p = OneLineArgumentParser(
        prog='motion_cueing_sim', description='Closed-loop motion cueing simulation into a bag.',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=('Nodes: flight_signal_node -> aircraft/imu -> cueing_node ->\n'
                '  motion/actuator_command -> platform_sim_node -> motion/actuator_feedback ->\n'
                '  inverse_kinematics_node -> motion/platform_pose -> workspace_limits_node ->\n'
                '  motion/workspace_limits\nRecorded topics: ' + ', '.join(TOPIC_TYPES)
                + '.\nNode parameters come from --params-file (see each node\'s --help). '
                'With --processes a node\nthat dies stops the run (exit 1); Ctrl-C stops it '
                'cleanly (exit 130; SIGTERM 143).\n\n'
                'JSBSim 737 flights (--case NAME; docs/scenarios.md):\n' + scenario_help()))
    p.add_argument('--case', default=None,
                   help=('test case name from the config (1, 1A, 1B), or a JSBSim 737 '
                         'flight listed below (at its rate, default the config rate_hz, '
                         'for its duration)'))
    p.add_argument('--scenario-file', default=None, metavar='FILE',
                   help='instead of --case: a flight scenario file (YAML, docs/scenarios.md)')
    p.add_argument('--out', required=True, help='rosbag2 directory to create (must not exist)')
    p.add_argument('--duration-s', type=float, default=None,
                   help='run length, s (default: the case duration)')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p.add_argument('--params-file', default=None, help='ROS 2 parameters YAML')
    p.add_argument('--processes', action='store_true',
                   help='run each node as its own process instead of one executor')
    p.add_argument('--time-scale', type=float, default=1.0,
                   help='publish the signal this many times faster than real time')
    p.add_argument('--driver', default=None, metavar='FILE',
                   help=('run motion_driver_node with the parameters of FILE in place of '
                         'the simulated platform (engaged before, parked after the run; '
                         'docs/driver.md)'))
    p.add_argument('--driver-beside', action='store_true',
                   help='with --driver: keep the simulated platform in the loop, the driver '
                        'only streams to the controller')
    p.add_argument('--view', action='store_true',
                   help='also run visualization_node (the 3D view) and record '
                   'motion/visualization with the /tf_static of its display frame: the bag '
                   'plays back in Foxglove\'s 3D panel (docs/view.md)')
    return p


def _flight_case(params: MotionCueingParams, scenario: Scenario) -> TestCase:
    """Return a pseudo test case for a JSBSim flight (its rate and duration, no fault)."""
    return TestCase(name=scenario.name, rate_hz=scenario.rate_hz or params.rate_hz,
                    duration_s=scenario.duration_s,
                    pulse_start_s=0.0, pulse_hold_s=0.0, pulse_ramp_s=0.0,
                    pulse_magnitude_mps2=0.0, command_stroke_m=0.0)


def _check(opts: Any) -> tuple[MotionCueingParams, TestCase, float]:
    params = load_params(opts.params_file)
    if (opts.case is None) == (opts.scenario_file is None):
        raise SimError('give one of --case NAME or --scenario-file FILE')
    if opts.case is None or opts.case in FLIGHT_SCENARIOS:
        from motion_cueing.flight.jsbsim_flight import FlightModelError, JSBSimFlight
        try:
            case = _flight_case(params, JSBSimFlight.load(opts.case or opts.scenario_file))
        except FlightModelError as exc:
            raise SimError(str(exc)) from None
        if opts.scenario_file:
            opts.scenario_file = str(Path(opts.scenario_file).absolute())
    else:
        try:
            case = params.case(opts.case)
        except ParamsError as exc:
            raise SimError(f'{exc}; or a flight: {", ".join(FLIGHT_SCENARIOS)}') from None
    duration_s = case.duration_s if opts.duration_s is None else opts.duration_s
    if not duration_s > 0.0 or duration_s == float('inf'):
        raise SimError(f'--duration-s must be > 0, got {opts.duration_s}')
    if int(round(duration_s * case.rate_hz)) < 1:
        raise SimError(f'--duration-s {duration_s} is shorter than one sample')
    if not opts.time_scale > 0.0 or opts.time_scale == float('inf'):
        raise SimError(f'--time-scale must be > 0, got {opts.time_scale}')
    if opts.driver_beside and not opts.driver:
        raise SimError('--driver-beside needs --driver FILE')
    if opts.driver:
        read_ros_parameters_yaml(opts.driver)  # one line if it is missing or not YAML
        opts.driver = str(Path(opts.driver).absolute())
        if opts.time_scale > 1.0:
            raise SimError(f'--driver: a motion base moves in real time; --time-scale '
                           f'{opts.time_scale:g} > 1 would drive it faster')
    out = Path(opts.out)
    if out.exists():
        raise SimError(f'{out} exists already; choose a new bag directory')
    if not out.absolute().parent.is_dir():
        raise SimError(f'parent directory of {out} does not exist')
    return params, case, float(duration_s)


def _node_parameters(case: TestCase, duration_s: float, time_scale: float,
                     scenario_file: str | None = None) -> dict[str, dict[str, Any]]:
    """Return the per-node parameter overrides of a simulator run."""
    rate = {'rate_hz': float(case.rate_hz)}
    flight = ({'scenario_file': scenario_file} if scenario_file else {'scenario': case.name})
    return {
        'flight_signal_node': {**({'signal': 'jsbsim', **flight,
                                   'publish_rate_hz': float(case.rate_hz)}
                                  if scenario_file or case.name in FLIGHT_SCENARIOS
                                  else {'signal': 'case', 'case': case.name}),
                               'run_duration_s': float(duration_s),
                               'time_scale': float(time_scale),
                               'wait_for_subscribers': EXPECTED_SUBSCRIPTIONS[IMU_TOPIC],
                               # The runner checks the graph itself (counts per topic).
                               'wait_for_node': '',
                               'end_behavior': 'stop'},
        # A simulator run answers every input (its bag equals the offline run): on a
        # loaded machine it takes longer instead of skipping inputs as a live node does.
        'cueing_node': {**rate, 'command_stroke_m': float(case.command_stroke_m),
                        'stale_timeout_s': SIM_STALE_TIMEOUT_S,
                        'max_input_wait_s': EVERY_INPUT_WAIT_S},
        'platform_sim_node': dict(rate),
        'motion_driver_node': dict(rate),
        'inverse_kinematics_node': {},
        'workspace_limits_node': {},
        'motion_monitor_node': {},
        'perception_node': {},
        'visualization_node': {},
    }


# ------------------------------------------------------------------ one process

def _all_matched(nodes: Sequence[Any], view: bool = False) -> bool:
    expected, types = expected_subscriptions(view), recorded_types(view)
    for node in nodes:
        for pub in node.publishers:
            topic = pub.topic_name.lstrip('/')
            if topic not in types:
                continue  # /rosout, /parameter_events
            if pub.get_subscription_count() < expected.get(topic, 1):
                return False
    return True


def run_in_process(opts: Any, case: TestCase, duration_s: float) -> int:
    """Run every node in this process with one executor; return the exit status."""
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from motion_cueing.nodes.bag_recorder import BagRecorderNode
    from motion_cueing.nodes.common import make_executor
    from motion_cueing.nodes.cueing_node import CueingNode
    from motion_cueing.nodes.flight_signal_node import FlightSignalNode
    from motion_cueing.nodes.inverse_kinematics_node import InverseKinematicsNode
    from motion_cueing.nodes.motion_driver_node import MotionDriverNode
    from motion_cueing.nodes.motion_monitor_node import MotionMonitorNode
    from motion_cueing.nodes.perception_node import PerceptionNode
    from motion_cueing.nodes.platform_sim_node import PlatformSimNode
    from motion_cueing.nodes.workspace_limits_node import WorkspaceLimitsNode

    view = bool(getattr(opts, 'view', False))

    args = ['motion_cueing_sim']
    if opts.params_file:
        args += ['--ros-args', '--params-file', str(opts.params_file)]
    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    overrides = _node_parameters(case, duration_s, opts.time_scale, opts.scenario_file)

    def kw(name: str) -> dict[str, Any]:
        return {'context': context,
                'parameter_overrides': [Parameter(k, value=v)
                                        for k, v in overrides[name].items()]}

    nodes: list[Any] = []
    recorder = None
    driver_thread = None
    try:
        fo = dict(overrides['flight_signal_node'], autostart=False)
        flight = FlightSignalNode(context=context,
                                  parameter_overrides=[Parameter(k, value=v)
                                                       for k, v in fo.items()])
        nodes.append(flight)
        nodes.append(CueingNode(**kw('cueing_node')))
        platform = driver = None
        if not opts.driver or opts.driver_beside:
            platform = PlatformSimNode(**kw('platform_sim_node'))
            nodes.append(platform)
        if opts.driver:
            values = {'command_timeout_s': SIM_DRIVER_TIMEOUT_S,
                      **read_ros_parameters_yaml(opts.driver),
                      **overrides['motion_driver_node']}
            if opts.driver_beside:
                values['publish_feedback'] = False
            driver = MotionDriverNode(context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in values.items()])
            # Its own executor and thread: the output stream keeps its rate while the
            # other nodes compute (a real rig runs the driver as its own process).
            driver_thread = _ExecutorThread(make_executor(context), driver)
        ik = InverseKinematicsNode(**kw('inverse_kinematics_node'))
        nodes.append(ik)
        limits = WorkspaceLimitsNode(**kw('workspace_limits_node'))
        nodes.append(limits)
        findings = MotionMonitorNode(**kw('motion_monitor_node'))
        nodes.append(findings)
        perception = PerceptionNode(**kw('perception_node'))
        nodes.append(perception)
        if view:
            from motion_cueing.nodes.bag_recorder import display_frame_transform
            from motion_cueing.nodes.visualization_node import VisualizationNode

            nodes.append(VisualizationNode(**kw('visualization_node')))
        recorder = BagRecorderNode(opts.out, storage=opts.storage, context=context,
                                   topics=list(recorded_types(view)),
                                   static_transforms=[display_frame_transform()] if view
                                   else ())
        nodes.append(recorder)
        executor = make_executor(context)
        for node in nodes:
            executor.add_node(node)
        if driver_thread is not None:
            driver_thread.start()
        _spin_until(executor, lambda: _all_matched(nodes + [driver] if driver else nodes, view),
                    MATCH_TIMEOUT_S,
                    'subscriptions did not match')
        _spin_for(executor, 0.3)  # matched endpoints settle before the first message
        if driver is not None:
            _engage(executor, driver)
        # One executor serves every node: on a loaded machine (or at a time scale it
        # cannot keep up with) the flight waits while the executor's backlog (the
        # recorder's count of the imu it published) is more than HOLD_AHEAD_S of
        # samples, so that no subscription queue overflows. (Not a node's answers: a
        # platform that stops on a fault must not stop the flight.)
        ahead = max(1, int(HOLD_AHEAD_S * case.rate_hz))

        def behind() -> bool:
            return flight.published - recorder.counts.get('/' + IMU_TOPIC, 0) > ahead

        flight.hold = behind
        flight.start()
        _say_flying(case, duration_s, opts)

        def driver_online() -> None:
            # Every command must find the driver online (the watchdog may park it after).
            if (driver is not None and driver.driver.state != 'online'
                    and driver.driver.guard.commands < flight.published):
                raise SimError(f'motion_driver_node left online during the run: '
                               f'{driver.driver.reason}')

        _spin_until(executor, flight.done.done, duration_s / opts.time_scale + FINISH_TIMEOUT_S,
                    'flight signal did not finish', driver_online,
                    progress=lambda: flight.published)
        n = flight.published
        counts = recorder.counts

        def c(topic: str) -> int:
            return counts.get('/' + topic, 0)

        def unanswered() -> list[str]:
            """Return what has not answered every sample yet (empty: all done)."""
            if platform is not None:
                waits = {'platform': platform.steps >= n,
                         'recorded feedback': c(ACTUATOR_FEEDBACK_TOPIC) >= n,
                         'inverse kinematics': c(DIAG_IK_TOPIC) >= n}
            else:  # the driver: every command taken, the last one sent and fed back
                assert driver is not None
                fed = driver.feedback_published
                waits = {'driver': (driver.driver.guard.commands >= n
                                    and driver.last_sent_stamp_ns == driver.last_command_ns),
                         'recorded feedback': c(ACTUATOR_FEEDBACK_TOPIC) >= fed,
                         'inverse kinematics': c(DIAG_IK_TOPIC) >= fed}
            waits.update({
                'recorded imu': c(IMU_TOPIC) >= n,
                'recorded poses': c(PLATFORM_POSE_TOPIC) >= ik.solved,
                # a pose outside the stroke has no limits (limits.skipped)
                'limits': limits.published + limits.skipped >= ik.solved,
                'recorded limits': c(WORKSPACE_LIMITS_TOPIC) >= limits.published,
                'finding monitor': findings.poses >= ik.solved,
                'perception_node': perception.counters['simulator']
                + perception.counters['rejected'] >= ik.solved})
            return [name for name, done in waits.items() if not done]

        def answered() -> int:  # progress: the answers so far (not the periodic summaries)
            steps = platform.steps if platform is not None else driver.feedback_published
            return (c(PLATFORM_POSE_TOPIC) + c(WORKSPACE_LIMITS_TOPIC) + steps
                    + findings.poses + perception.counters['simulator'])

        # The nodes work through what the flight published (on a loaded machine, or at a
        # time scale above what they keep up with, that takes a while): wait as long as
        # they answer, give up after FINISH_TIMEOUT_S without a new answer.
        try:
            _spin_until(executor, lambda: not unanswered(), FINISH_TIMEOUT_S,
                        'not every answer was recorded',
                        driver_online if driver is not None else None, progress=answered)
            if driver is not None:
                _park(executor, driver)
                _spin_until(executor, lambda: not unanswered(), FINISH_TIMEOUT_S,
                            'the parking was not recorded', progress=answered)
        except SimError as exc:
            raise SimError(f'{exc} (waiting for {", ".join(unanswered())})') from None
        findings.flush()  # the findings of the last samples
        _spin_for(executor, 0.1)  # the last diagnostics of the same samples
        recorder.close()
        print(f'motion_cueing_sim: case {case.name}, {n} samples, {recorder.total} messages '
              f'in {opts.out}', file=sys.stderr)
        return 0
    finally:
        if driver_thread is not None:
            driver_thread.stop()
        if recorder is not None:
            recorder.close()
        for node in nodes + ([driver_thread.node] if driver_thread is not None else []):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def _say_flying(case: TestCase, duration_s: float, opts: Any) -> None:
    """Print the one progress line: every node is connected, the input starts now."""
    print(f'motion_cueing_sim: case {case.name}: every node connected; flying '
          f'{int(round(duration_s * case.rate_hz))} samples ({duration_s:g} s at '
          f'{opts.time_scale:g}x real time) into {opts.out}', file=sys.stderr, flush=True)


class _ExecutorThread:
    """Spin one node on its own executor in a thread until :meth:`stop`."""

    def __init__(self, executor: Any, node: Any) -> None:
        import threading

        self.executor = executor
        self.node = node
        executor.add_node(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=node.get_name())

    def _run(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def start(self) -> None:
        """Start spinning."""
        self._thread.start()

    def stop(self) -> None:
        """Stop spinning and wait for the thread (the node stays, not destroyed)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self.executor.remove_node(self.node)
        close = getattr(self.node, 'close', None)
        if close is not None:
            close()


def _engage(executor: Any, driver: Any) -> None:
    """Engage the in-process driver and spin until it is online."""
    done, why = driver.engage()
    if not done:
        raise SimError(f'motion_driver_node: cannot engage: {why}')
    bound_s = driver.driver.worst_park_time_s()
    _spin_until(executor, lambda: driver.driver.state == 'online', bound_s,
                'motion_driver_node did not get online')


def _park(executor: Any, driver: Any) -> None:
    """Park the in-process driver (if the watchdog has not yet) and spin until parked."""
    driver.park('end of the run')
    _spin_until(executor, lambda: driver.driver.state not in ('engaging', 'online', 'parking'),
                driver.driver.worst_park_time_s(), 'motion_driver_node did not park')


def _spin_until(executor: Any, condition: Any, timeout_s: float, what: str,
                check: Any = None, progress: Any = None) -> None:
    """Spin until ``condition()``; fail after ``timeout_s`` (without ``progress()`` moving)."""
    end = time.monotonic() + timeout_s
    last = None if progress is None else progress()
    while not condition():
        if _stopped():
            raise SimInterrupted()
        if check is not None:
            check()
        if progress is not None:
            now = progress()
            if now != last:
                last, end = now, time.monotonic() + timeout_s
        if time.monotonic() > end:
            raise SimError(f'{what} within {timeout_s:.0f} s'
                           + (' without progress' if progress is not None else ''))
        executor.spin_once(timeout_sec=0.02)


def _spin_for(executor: Any, duration_s: float) -> None:
    end = time.monotonic() + duration_s
    while time.monotonic() < end and not _stopped():
        executor.spin_once(timeout_sec=0.01)


# ---------------------------------------------------------------- many processes

def _ros_args(params_file: str | None, values: dict[str, Any]) -> list[str]:
    args = ['--ros-args']
    if params_file:
        args += ['--params-file', str(params_file)]
    for key, value in values.items():
        text = ('true' if value else 'false') if isinstance(value, bool) else (
            repr(value) if isinstance(value, float) else str(value))
        if isinstance(value, str):
            text = f"'{value}'"  # keep '1' a string, not an integer
        args += ['-p', f'{key}:={text}']
    return args


#: Bound on an engage or park ramp of a driver process, s.
DRIVER_RAMP_TIMEOUT_S = 120.0


def _driver_args(opts: Any, values: dict[str, Any]) -> list[str]:
    """Return the driver process's ROS arguments: the parameters file, FILE, overrides."""
    own = read_ros_parameters_yaml(opts.driver)
    values = dict(values)
    if 'command_timeout_s' not in own:
        values['command_timeout_s'] = SIM_DRIVER_TIMEOUT_S
    if opts.driver_beside:
        values['publish_feedback'] = False
    args = _ros_args(opts.params_file, {})
    args += ['--params-file', str(opts.driver)]
    return args + _ros_args(None, values)[1:]


def _call_driver(executor: Any, node: Any, name: str, check: Any) -> None:
    """Call the driver process's std_srvs/Trigger service ``name``; SimError if refused."""
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, f'/motion_driver_node/{name}')
    try:
        _spin_until(executor, client.service_is_ready, MATCH_TIMEOUT_S,
                    f'motion_driver_node ~/{name} did not appear', check)
        future = client.call_async(Trigger.Request())
        _spin_until(executor, future.done, MATCH_TIMEOUT_S,
                    f'motion_driver_node ~/{name} did not answer', check)
        result = future.result()
        if name == 'engage' and not result.success:
            raise SimError(f'motion_driver_node: cannot engage: {result.message}')
    finally:
        node.destroy_client(client)


def _how_it_ended(returncode: int) -> str:
    if returncode < 0:
        try:
            return f'was killed by {signal.Signals(-returncode).name}'
        except ValueError:
            return f'was killed by signal {-returncode}'
    return f'exited with status {returncode}'


def _shm_group(path: str) -> str:
    """Return the Fast DDS segment a /dev/shm file belongs to (its lock, its mutex)."""
    name = os.path.basename(path)
    name = name.removeprefix('sem.')
    for suffix in ('_el', '_mutex'):
        name = name.removesuffix(suffix)
    return name


def _shm_in_use() -> set[str]:
    """Return the Fast DDS segments some live process maps or holds open."""
    used: set[str] = set()
    for proc in glob.glob('/proc/[0-9]*'):
        try:
            with open(os.path.join(proc, 'maps'), encoding='utf-8', errors='replace') as f:
                for line in f:
                    if '/dev/shm/' in line and 'fastrtps_' in line:
                        used.add(_shm_group(line.split()[-1]))
            for fd in os.listdir(os.path.join(proc, 'fd')):
                target = os.readlink(os.path.join(proc, 'fd', fd))
                if target.startswith('/dev/shm/') and 'fastrtps_' in target:
                    used.add(_shm_group(target))
        except OSError:
            continue  # the process ended meanwhile, or is not ours to read
    return used


def shm_files() -> set[str]:
    """Return the Fast DDS shared-memory files in /dev/shm."""
    return set(glob.glob('/dev/shm/fastrtps_*')) | set(glob.glob('/dev/shm/sem.fastrtps_*'))


def remove_orphaned_shm(before: set[str]) -> list[str]:
    """Remove the Fast DDS files created since ``before`` that no live process uses.

    A node process that is killed cannot remove its shared-memory segments; a
    segment that no process maps or holds open any more is garbage. Files that
    existed before the run, or that another live process uses, are left alone.
    Returns the removed paths.
    """
    used = _shm_in_use()
    removed = []
    for path in sorted(shm_files() - before):
        if _shm_group(path) in used:
            continue
        try:
            os.remove(path)
            removed.append(path)
        except OSError:
            pass
    return removed


#: Exit status of a node stopped cleanly: SIGTERM (0) or the terminal's Ctrl-C (130).
CLEAN_STOP_STATUS = (0, EXIT_SIGINT)
#: Order in which node processes are stopped: the input first, the recorder last, so
#: that the bag holds every answer to every input that was published.
STOP_ORDER = ('flight_signal_node', 'cueing_node', 'platform_sim_node',
              'motion_driver_node', 'inverse_kinematics_node', 'workspace_limits_node',
              'perception_node', 'motion_monitor_node', 'visualization_node', 'bag_recorder')
#: How long a node may take to stop on SIGINT, s (the driver parks first).
STOP_TIMEOUT_S = {'motion_driver_node': 60.0}


def _stop_processes(procs: dict[str, subprocess.Popen[bytes]], *, signalled: bool
                    ) -> list[str]:
    """Stop the node processes in STOP_ORDER; return a line for each unclean exit.

    A node is stopped with SIGTERM, the normal end of a node (exit 0). ``signalled``:
    a SIGINT/SIGTERM reached this process, so (sent to the process group by a
    terminal) it probably reached the nodes too: give each a moment to end by itself
    before sending it SIGTERM, so that nobody gets a second one (a second signal tells
    the recorder to quit at once); a node that ended on the terminal's Ctrl-C exits
    130, which is clean too.
    """
    problems = []
    for name in sorted(procs, key=lambda n: STOP_ORDER.index(n) if n in STOP_ORDER else 99):
        proc = procs[name]
        if proc.poll() is None and signalled:
            try:
                proc.wait(timeout=max(2.0, STOP_TIMEOUT_S.get(name, 0.0)))
            except subprocess.TimeoutExpired:
                pass
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=STOP_TIMEOUT_S.get(name, 10.0))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                problems.append(f'{name} (pid {proc.pid}) did not stop on SIGTERM: killed')
                continue
            if proc.returncode not in CLEAN_STOP_STATUS:
                problems.append(f'{name} (pid {proc.pid}) {_how_it_ended(proc.returncode)} '
                                'on SIGTERM')
            if name == 'flight_signal_node':
                time.sleep(0.5)  # the nodes answer the last inputs before they stop
        elif signalled and proc.returncode not in CLEAN_STOP_STATUS:
            problems.append(f'{name} (pid {proc.pid}) {_how_it_ended(proc.returncode)} '
                            'on the signal')
    return problems


def run_processes(opts: Any, case: TestCase, duration_s: float) -> int:
    """Run each node as its own process; return the exit status."""
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import Imu

    from diagnostic_msgs.msg import DiagnosticArray
    from motion_cueing.nodes import msgs
    from motion_cueing.nodes.common import stream_qos

    overrides = _node_parameters(case, duration_s, opts.time_scale, opts.scenario_file)
    view = bool(getattr(opts, 'view', False))
    expected = expected_subscriptions(view)
    # Through startup.py: each process handles SIGINT/SIGTERM from its first instant.
    py = [sys.executable, '-m', 'motion_cueing.nodes.startup']
    env = dict(os.environ)
    procs: dict[str, subprocess.Popen[bytes]] = {}
    finished: set[str] = set()  # processes that were meant to end (flight, recorder)
    shm_before = shm_files()

    def start(name: str, extra: list[str]) -> None:
        procs[name] = subprocess.Popen(py + [name] + extra, env=env)

    def check_children() -> None:
        for name, proc in procs.items():
            if name not in finished and proc.poll() is not None:
                raise SimRunError(f'{name} (pid {proc.pid}) {_how_it_ended(proc.returncode)}'
                                  f'; run stopped, {opts.out} holds what was recorded until '
                                  'then')

    context = rclpy.Context()
    rclpy.init(args=['motion_cueing_sim'], context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    monitor = Node('motion_cueing_sim', context=context)
    seen = {'imu': 0, 'last_imu_ns': -1, 'last_ik_ns': -2}

    def on_imu(msg: Imu) -> None:
        seen['imu'] += 1
        seen['last_imu_ns'] = msgs.stamp_to_ns(msg.header.stamp)

    def on_ik(msg: DiagnosticArray) -> None:
        seen['last_ik_ns'] = msgs.stamp_to_ns(msg.header.stamp)

    def on_driver(msg: DiagnosticArray) -> None:
        seen['driver'] = msg.status[0].message if msg.status else ''

    monitor.create_subscription(Imu, IMU_TOPIC, on_imu, stream_qos())
    monitor.create_subscription(DiagnosticArray, DIAG_IK_TOPIC, on_ik, stream_qos())
    monitor.create_subscription(DiagnosticArray, DIAG_DRIVER_TOPIC, on_driver, stream_qos())
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(monitor)
    status = 0
    try:
        start('bag_recorder', [str(opts.out), '--storage', opts.storage]
              + (['--view'] if view else []))
        names = ['cueing_node', 'platform_sim_node', 'inverse_kinematics_node',
                 'workspace_limits_node', 'motion_monitor_node', 'perception_node']
        if opts.driver and not opts.driver_beside:
            names.remove('platform_sim_node')
        if view:
            names.append('visualization_node')
        for name in names:
            start(name, _ros_args(opts.params_file, overrides[name]))
        absent = {IMU_TOPIC, 'aircraft/angular_acceleration', 'aircraft/pilot_specific_force'}
        if opts.driver:
            start('motion_driver_node', _driver_args(opts, overrides['motion_driver_node']))
            if not opts.driver_beside:
                absent.add(DIAG_PLATFORM_GUARD_TOPIC)
        else:
            absent.add(DIAG_DRIVER_TOPIC)

        def matched() -> bool:
            return (all(monitor.count_subscribers(t) >= k + (1 if t == IMU_TOPIC else 0)
                        for t, k in expected.items())
                    and all(monitor.count_publishers(t) >= 1 for t in recorded_types(view)
                            if t not in absent))

        _spin_until(executor, matched, MATCH_TIMEOUT_S, 'node processes did not connect',
                    check_children)
        _spin_for(executor, 0.5)
        if opts.driver:
            _call_driver(executor, monitor, 'engage', check_children)
            _spin_until(executor, lambda: seen.get('driver') == 'online', DRIVER_RAMP_TIMEOUT_S,
                        'motion_driver_node did not get online', check_children)
        flight_args = dict(overrides['flight_signal_node'])
        flight_args['wait_for_subscribers'] = EXPECTED_SUBSCRIPTIONS[IMU_TOPIC] + 1
        start('flight_signal_node', _ros_args(opts.params_file, flight_args))
        _say_flying(case, duration_s, opts)
        flight = procs['flight_signal_node']

        def flight_done() -> bool:
            if flight.poll() is None:
                return False
            if flight.returncode != 0:
                raise SimRunError(f'flight_signal_node (pid {flight.pid}) '
                                  f'{_how_it_ended(flight.returncode)}; run stopped, '
                                  f'{opts.out} holds what was recorded until then')
            finished.add('flight_signal_node')
            return True

        _spin_until(executor, flight_done, duration_s / opts.time_scale + MATCH_TIMEOUT_S,
                    'flight signal did not end', check_children)
        # (with the driver in place its ramp after the watchdog answers later still)
        _spin_until(executor, lambda: seen['last_ik_ns'] >= seen['last_imu_ns'],
                    FINISH_TIMEOUT_S, 'the last sample was not answered', check_children)
        if opts.driver:
            _call_driver(executor, monitor, 'park', check_children)
            _spin_until(executor, lambda: seen.get('driver') in ('parked', 'estop'),
                        DRIVER_RAMP_TIMEOUT_S, 'motion_driver_node did not park',
                        check_children)
        _spin_for(executor, 0.5)  # limits and diagnostics of the last sample
        check_children()
        finished.add('bag_recorder')
        recorder = procs['bag_recorder']
        recorder.send_signal(signal.SIGTERM)  # the normal end: closes the bag, exit 0
        if recorder.wait(timeout=FINISH_TIMEOUT_S) != 0:
            raise SimRunError(f'bag_recorder {_how_it_ended(recorder.returncode)}')
        print(f"motion_cueing_sim: case {case.name}, {seen['imu']} samples in {opts.out} "
              '(processes)', file=sys.stderr)
        return 0
    except SimRunError:
        status = 1
        raise
    finally:
        problems = _stop_processes(procs, signalled=_stopped())
        monitor.destroy_node()
        rclpy.try_shutdown(context=context)
        remove_orphaned_shm(shm_before)
        if status == 0:  # a dying node is the one line of the error; else say what failed
            for line in problems:
                print(f'motion_cueing_sim: warning: {line}', file=sys.stderr)


def main(args: Sequence[str] | None = None) -> int:
    """Run the closed-loop simulator (console script ``motion_cueing_sim``)."""
    install_stop_handlers()  # again (idempotent): main() may be called without startup.py
    opts = _parser().parse_args(sys.argv[1:] if args is None else list(args))
    try:
        _params, case, duration_s = _check(opts)
        if opts.processes:
            return run_processes(opts, case, duration_s)
        return run_in_process(opts, case, duration_s)
    except (ParamsError, SimError, ValueError) as exc:
        print(f'motion_cueing_sim: error: {exc}', file=sys.stderr)
        return 2
    except SimRunError as exc:
        print(f'motion_cueing_sim: error: {exc}', file=sys.stderr)
        return 1
    except SimInterrupted:
        kept = (f'the bag {opts.out} is complete with what was recorded until then'
                if Path(opts.out).exists() else f'nothing written to {opts.out}')
        return report_stop('motion_cueing_sim', kept, ends_by_itself=True)


if __name__ == '__main__':
    raise SystemExit(main())
