# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Shared node plumbing: the flat parameter set, QoS for 1 kHz streams, executors, main().

Every node declares the whole flat parameter set of ``config/motion_cueing.yaml``
(typed by its defaults) so that ``--ros-args --params-file FILE -p key:=value``
works for any of them, and builds :class:`~motion_cueing.model.params.MotionCueingParams`
from the declared values. A parameter override the node does not declare (a typo
in a params file or a ``-p``) is an error naming the nearest valid key (exit 2).
:func:`run_node` answers ``--help`` before ROS starts, prints one start-up line,
and stops on SIGINT/SIGTERM through a flag (:mod:`motion_cueing.nodes.startup`):
after Ctrl-C one line and exit 130, after SIGTERM exit 0. A parameter value of the
wrong type (``-p rate_hz:=15`` for a double) is one line saying what to write.
"""

from __future__ import annotations

import argparse
import difflib
import gc
import os
import sys
from typing import Any, Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from motion_cueing.nodes.startup import (ignore_further_signals, install_stop_handlers, node_help,
                                         report_stop, stop_requested, wants_help)

from motion_cueing.model.params import (default_flat_parameters, MotionCueingParams,
                                        params_from_flat, ParamsError)
# The step rule is core code: offline replays of recorded inputs use it too.
from motion_cueing.offline.recorded_input import MIN_STEP_S, nominal_step_s  # noqa: F401

# Topic names (relative; docs/interfaces.md and the brief's diagnostic topics).
IMU_TOPIC = 'aircraft/imu'
ANGULAR_ACCELERATION_TOPIC = 'aircraft/angular_acceleration'
ACTUATOR_COMMAND_TOPIC = 'motion/actuator_command'
PLATFORM_COMMAND_TOPIC = 'motion/platform_command'
ACTUATOR_FEEDBACK_TOPIC = 'motion/actuator_feedback'
PLATFORM_POSE_TOPIC = 'motion/platform_pose'
WORKSPACE_LIMITS_TOPIC = 'motion/workspace_limits'
DIAG_CENTROID_TOPIC = 'motion/diagnostics/centroid_specific_force'
DIAG_SCALED_TOPIC = 'motion/diagnostics/scaled_input'
DIAG_INERTIAL_TOPIC = 'motion/diagnostics/inertial_acceleration'
DIAG_PLATFORM_ACC_TOPIC = 'motion/diagnostics/platform_acceleration'
DIAG_TILT_TOPIC = 'motion/diagnostics/tilt_target'
DIAG_TILT_RATE_TOPIC = 'motion/diagnostics/tilt_rate'
DIAG_GAINS_TOPIC = 'motion/diagnostics/adaptive_gains'
DIAG_CUEING_STATE_TOPIC = 'motion/diagnostics/cueing_state'
DIAG_IK_TOPIC = 'motion/diagnostics/inverse_kinematics'
PILOT_SPECIFIC_FORCE_TOPIC = 'aircraft/pilot_specific_force'
DIAG_PLATFORM_GUARD_TOPIC = 'motion/diagnostics/platform_guard'
DIAG_FINDINGS_TOPIC = 'motion/diagnostics/findings'
DIAG_MONITOR_TOPIC = 'motion/diagnostics/monitor'
DIAG_DRIVER_TOPIC = 'motion/diagnostics/driver'
# Published by flight_bridge_node only (not in TOPIC_TYPES: the simulator waits for those).
DIAG_BRIDGE_TOPIC = 'motion/diagnostics/bridge'
PERCEPTION_AIRPLANE_TOPIC = 'motion/perception/airplane'
PERCEPTION_SIMULATOR_TOPIC = 'motion/perception/simulator'
PERCEPTION_DIFFERENCE_TOPIC = 'motion/perception/difference'
DIAG_PERCEPTION_TOPIC = 'motion/diagnostics/perception'
VIEW_TOPIC = 'motion/visualization'
DIAG_VIEW_TOPIC = 'motion/diagnostics/visualization'

#: Every topic of this package with its message type, as rosbag2 names them.
TOPIC_TYPES: dict[str, str] = {
    IMU_TOPIC: 'sensor_msgs/msg/Imu',
    ANGULAR_ACCELERATION_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    ACTUATOR_COMMAND_TOPIC: 'sensor_msgs/msg/JointState',
    PLATFORM_COMMAND_TOPIC: 'geometry_msgs/msg/PoseStamped',
    ACTUATOR_FEEDBACK_TOPIC: 'sensor_msgs/msg/JointState',
    PLATFORM_POSE_TOPIC: 'geometry_msgs/msg/PoseStamped',
    WORKSPACE_LIMITS_TOPIC: 'sensor_msgs/msg/JointState',
    DIAG_CENTROID_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    DIAG_SCALED_TOPIC: 'sensor_msgs/msg/Imu',
    DIAG_INERTIAL_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    DIAG_PLATFORM_ACC_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    DIAG_TILT_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    DIAG_TILT_RATE_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    DIAG_GAINS_TOPIC: 'sensor_msgs/msg/JointState',
    DIAG_CUEING_STATE_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    DIAG_IK_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    PILOT_SPECIFIC_FORCE_TOPIC: 'geometry_msgs/msg/Vector3Stamped',
    DIAG_PLATFORM_GUARD_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    DIAG_FINDINGS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    DIAG_MONITOR_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    DIAG_DRIVER_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    PERCEPTION_AIRPLANE_TOPIC: 'sensor_msgs/msg/Imu',
    PERCEPTION_SIMULATOR_TOPIC: 'sensor_msgs/msg/Imu',
    PERCEPTION_DIFFERENCE_TOPIC: 'sensor_msgs/msg/Imu',
    DIAG_PERCEPTION_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
}

#: Topics of the 3D view (visualization_node): recorded when asked (``bag_recorder
#: --view``, ``motion_cueing_sim --view``), not by default.
VIEW_TOPIC_TYPES: dict[str, str] = {
    VIEW_TOPIC: 'visualization_msgs/msg/MarkerArray',
    DIAG_VIEW_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
}

DEFAULT_QOS_DEPTH = 500


class NodeConfigError(ValueError):
    """A node parameter is invalid (beyond what MotionCueingParams checks)."""


class OneLineArgumentParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Print ``prog: error: message`` as one line and exit 2."""
        print(f'{self.prog}: error: {message}', file=sys.stderr)
        raise SystemExit(2)


def command_step_s(t_ns: int, last_t_ns: int | None, rate_hz: float,
                   clamp_factor: float) -> float:
    """Return the guard's step for an actuator command stamped ``t_ns``.

    :func:`nominal_step_s` after the previous command at ``last_t_ns``. A gap longer
    than ``clamp_factor`` / ``rate_hz``, or a stamp that is not after the last one (a
    settling clock switch), counts as a new start: one nominal step. Used by the
    platform simulator and the motion driver, which guard the same command stream.
    """
    if last_t_ns is not None and not (0 < t_ns - last_t_ns <= 1e9 * clamp_factor / rate_hz):
        last_t_ns = None
    return nominal_step_s(t_ns, last_t_ns, rate_hz, clamp_factor=clamp_factor)


def stream_qos(depth: int = DEFAULT_QOS_DEPTH) -> QoSProfile:
    """Return the QoS of every data stream: reliable, volatile, keep last ``depth``.

    A depth of a few hundred rides out the 10 .. 150 ms stalls of this VM at 1 kHz
    (measured on the build machine) without dropping messages.
    """
    if depth < 1:
        raise NodeConfigError(f'qos_depth must be >= 1, got {depth}')
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _plain(value: Any) -> Any:
    """Return a parameter value as the plain Python type params_from_flat expects."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return list(value)
    return value


_TYPE_WORDS = {'DOUBLE': 'a double', 'INTEGER': 'an integer', 'BOOL': 'a bool',
               'STRING': 'a string', 'DOUBLE_ARRAY': 'a list of doubles',
               'INTEGER_ARRAY': 'a list of integers', 'BOOL_ARRAY': 'a list of bools',
               'STRING_ARRAY': 'a list of strings', 'BYTE_ARRAY': 'a list of bytes'}


def _as_type(expected: str, text: str) -> str | None:
    """Return ``text`` (rclpy's rendering of the given value) written as ``expected``."""
    import ast

    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None
    items = value if isinstance(value, (list, tuple)) else [value]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
        return None
    if expected.startswith('DOUBLE'):
        out = [repr(float(v)) for v in items]
    elif expected.startswith('INTEGER') and all(float(v).is_integer() for v in items):
        out = [str(int(v)) for v in items]
    else:
        return None
    return f'[{",".join(out)}]' if isinstance(value, (list, tuple)) else out[0]


def parameter_type_error(name: str, exc: Exception) -> str:
    """Return one line for a parameter given a value of the wrong type: what to write.

    rclpy says "Trying to set parameter 'rate_hz' to '15' of type 'INTEGER', expecting
    type 'DOUBLE'"; this says "parameter rate_hz is a double: write 15.0 (15 is an
    integer)", for ``-p`` and params files alike (YAML reads 15 as an integer).
    """
    import re

    m = re.search(r"to '(.*)' of type '(\w+)', expecting type '(\w+)'", str(exc))
    if m is None:
        return f'parameter {name}: {str(exc).splitlines()[0] if str(exc) else exc!r}'
    given, given_type, expected = m.groups()
    what = _TYPE_WORDS.get(expected, expected.lower())
    was = _TYPE_WORDS.get(given_type, given_type.lower())
    if expected == 'BOOL':
        hint = 'write true or false'
    elif expected == 'STRING':
        hint = f"write it in quotes: -p \"{name}:='{given}'\" (YAML: '{given}')"
    else:
        written = _as_type(expected, given)
        hint = f'write {written}' if written is not None else f'write {what}'
    return f'parameter {name} is {what}: {hint} ({given} is {was})'


def declare_motion_cueing_parameters(node: Node, overrides: dict[str, Any] | None = None
                                     ) -> MotionCueingParams:
    """Declare the flat parameter set on ``node`` and return the typed parameters.

    ``overrides`` replace the packaged defaults as declaration defaults (the
    simulator uses it to set e.g. the case rate); ROS parameter overrides from the
    command line or a params file still win. Raises ParamsError.
    """
    flat = default_flat_parameters()
    flat.update(overrides or {})
    values: dict[str, Any] = {}
    for key, default in flat.items():
        try:
            values[key] = _plain(node.declare_parameter(key, default).value)
        except Exception as exc:  # noqa: BLE001 - rclpy raises several types here
            raise ParamsError(parameter_type_error(key, exc)) from None
    return params_from_flat(values, source=f'node {node.get_name()}')


def declare(node: Node, name: str, default: Any, *, any_type: bool = False) -> Any:
    """Declare one node-specific parameter and return its value (one-line errors).

    ``any_type``: accept any type on the command line (``-p case:=1`` is an integer).
    """
    from rcl_interfaces.msg import ParameterDescriptor

    descriptor = ParameterDescriptor(dynamic_typing=any_type)
    try:
        return _plain(node.declare_parameter(name, default, descriptor).value)
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types here
        raise NodeConfigError(parameter_type_error(name, exc)) from None


def make_executor(context: rclpy.context.Context | None = None, *, events: bool = True
                  ) -> rclpy.executors.Executor:
    """Return the EventsExecutor (low CPU at 1 kHz), or a SingleThreadedExecutor."""
    if events:
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except Exception:  # noqa: BLE001 - experimental API: fall back quietly
            pass
    return SingleThreadedExecutor(context=context)


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split ``argv`` (with argv[0]) into (the script's own arguments, rclpy's arguments).

    rclpy's part is ``argv[0]`` plus every ``--ros-args ... [--]`` section. Unlike
    rclpy's remove_ros_args, a ``FROM:=TO`` option value of the script stays the
    script's (rclpy would take it for a deprecated global remap rule).
    """
    argv = list(argv)
    own: list[str] = []
    ros = argv[:1]
    inside = False
    for arg in argv[1:]:
        if arg == '--ros-args':
            inside = True
        elif inside and arg == '--':
            inside = False
            continue
        (ros if inside else own).append(arg)
    return own, ros


def init_ros(args: Sequence[str] | None = None, **kwargs: Any) -> bool:
    """Call rclpy.init; on failure (e.g. a missing params file) print one line, return False."""
    argv = list(sys.argv if args is None else args)
    for flag, value in zip(argv, argv[1:]):
        if flag == '--params-file' and not os.path.isfile(value):
            print(f'error: parameters file {value} does not exist', file=sys.stderr)
            return False
    try:
        rclpy.init(args=argv, **kwargs)
    except Exception as exc:  # noqa: BLE001 - rcl reports bad arguments as RCLError
        text = str(exc).split(', at /')[0].replace('\n', ' ')
        print(f'error: cannot start ROS: {text}', file=sys.stderr)
        return False
    return True


def spin(executor: rclpy.executors.Executor, context: rclpy.context.Context | None = None
         ) -> None:
    """Spin until the context shuts down (Ctrl-C, SIGTERM).

    EventsExecutor.spin() of rclpy 7.1.6 does not return when a signal shuts the
    context down, so spin in bounded slices and check.
    """
    while rclpy.ok(context=context) and not stop_requested():
        try:
            executor.spin_once(timeout_sec=0.1)
        except Exception:  # noqa: BLE001 - a callback racing the shutdown of the context
            if rclpy.ok(context=context):
                raise
            return


def check_parameter_overrides(node: Node) -> None:
    """Raise NodeConfigError for a parameter override ``node`` did not declare.

    rclpy ignores overrides (``--params-file``, ``-p``) of undeclared parameters
    silently; a typo would then run with the default. The message names the key and
    the nearest declared one.
    """
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    declared = sorted(name for name in node._parameters)  # noqa: SLF001 - no public API
    for name in sorted(overrides):
        if name not in declared:
            nearest = difflib.get_close_matches(name, declared, n=1, cutoff=0.0)
            hint = f"; did you mean '{nearest[0]}'?" if nearest else ''
            raise NodeConfigError(f"unknown parameter '{name}' for {node.get_name()}{hint} "
                                  f'({node.get_name()} --help lists them)')


def params_files(argv: Sequence[str]) -> list[str]:
    """Return the ``--params-file`` arguments of ``argv``."""
    return [value for flag, value in zip(argv, argv[1:]) if flag == '--params-file']


def startup_line(node: Node, argv: Sequence[str]) -> str:
    """Return the node's one start-up line: name, pid, topics, rate, parameters file."""
    def names(endpoints: Any) -> str:
        topics = [e.topic_name.lstrip('/') for e in endpoints]
        topics = [t for t in topics if t not in ('rosout', 'parameter_events')]
        return ', '.join(topics) or '-'

    params = getattr(node, 'params', None)
    rate = getattr(node, 'rate_hz', None) or getattr(params, 'rate_hz', None)
    files = ', '.join(params_files(argv)) or 'none (packaged defaults)'
    return (f'{node.get_name()} (pid {os.getpid()}): subscribes {names(node.subscriptions)}; '
            f'publishes {names(node.publishers)}; rate_hz {rate}; parameters file {files}')


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None, *,
             spin_node: Callable[[rclpy.executors.Executor, Node], None] | None = None,
             name: str | None = None) -> int:
    """Run one node as a console script (Jazzy pattern); return the exit status.

    ``--help`` prints the node's usage, parameters and topics (before ROS starts).
    Configuration errors (an unknown parameter too) become one line on stderr and
    status 2. SIGINT or SIGTERM, at any moment, stops the node: after SIGINT one line
    and status 130, after SIGTERM status 0 (``startup.report_stop``).
    ``spin_node`` replaces the default "spin until shutdown" (a node that ends by
    itself).
    """
    install_stop_handlers()
    argv = list(sys.argv if args is None else args)
    prog = name or (os.path.basename(argv[0]).removesuffix('.py') if argv else 'node')
    own, _ros = split_ros_args(argv)
    if wants_help(own):
        module = getattr(factory, '__module__', '').rsplit('.', 1)[-1]
        print(node_help(module))
        return 0
    if own:
        print(f'{prog}: error: unrecognized arguments: {" ".join(own)} (parameters go after '
              '--ros-args: -p NAME:=VALUE; see --help)', file=sys.stderr)
        return 2
    # SIGINT/SIGTERM only set the stop flag (startup.py): rclpy's own handlers would
    # raise KeyboardInterrupt inside C++ callbacks, which aborts the process.
    if stop_requested() or not init_ros(argv, signal_handler_options=SignalHandlerOptions.NO):
        return report_stop(prog, 'nothing started') if stop_requested() else 2
    node = None
    status = 0
    label = prog
    kept = 'shut down cleanly'
    try:
        node = factory()
        label = node.get_name()
        check_parameter_overrides(node)
        print(startup_line(node, argv), file=sys.stderr, flush=True)
        executor = make_executor()
        executor.add_node(node)
        # Objects alive after set-up (modules, parameters, messages) never need
        # collecting: keep them out of the collector's way (shorter GC pauses at 1 kHz).
        gc.freeze()
        if stop_requested():
            pass
        elif spin_node is None:
            spin(executor)
        else:
            spin_node(executor, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParamsError, NodeConfigError, ValueError) as exc:
        print(f'{label}: error: {exc}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            note = getattr(node, 'stop_note', None)  # what a node has to say at its end
            if note is not None:
                kept = note()
            node.destroy_node()
        rclpy.try_shutdown()
        ignore_further_signals()
    if status == 0 and stop_requested():
        return report_stop(label, kept)
    return status
