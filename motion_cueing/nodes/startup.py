# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Console-script entry points of the ROS scripts: signals from the first instant, ``--help``.

Every node, ``bag_recorder``, ``bag_player`` and ``motion_cueing_sim`` start here.
This module imports nothing heavy (no rclpy, no numpy), so that:

- SIGINT and SIGTERM are caught before anything else is imported: they only set a
  flag (:func:`stop_requested`) that the node's spin loop and start-up check. No
  exception is ever raised inside rclpy's C++ callbacks (a KeyboardInterrupt there
  aborts the process with ``terminate called after throwing ... pybind11``), so a
  node stops cleanly whether it is starting, spinning or shutting down.
- The stop rule of every console script (:mod:`motion_cueing.console.interrupt`):
  Ctrl-C (SIGINT) prints one line ``NODE: stopped by Ctrl-C (SIGINT); ...`` and exits
  130; SIGTERM, the normal way a supervisor ends a node, exits 0 without a line.
- ``NODE --help`` prints the usage, the node's parameters and topics, read from the
  node module's source (its ``declare(...)``, ``create_publisher`` and
  ``create_subscription`` calls), without starting ROS.

``python -m motion_cueing.nodes.startup NODE [args]`` runs a node the same way
(the simulator starts its node processes so).
"""

from __future__ import annotations

import ast
import importlib
import os
import signal
import sys
from typing import Any, Sequence

from motion_cueing.console.interrupt import EXIT_OK, exit_status, stop_line

#: Node modules of this package (console script name = module name).
NODE_MODULES = ('cueing_node', 'platform_sim_node', 'inverse_kinematics_node',
                'workspace_limits_node', 'perception_node', 'motion_monitor_node',
                'flight_signal_node', 'motion_driver_node', 'flight_bridge_node',
                'visualization_node')
#: Other scripts started through this module (own argparse --help): console scripts and
#: what the simulator starts as processes.
OTHER_MODULES = ('bag_recorder', 'bag_player', 'sim')

_STOP: dict[str, Any] = {'signal': None}


def _on_signal(signum: int, frame: Any) -> None:
    _STOP['signal'] = signum


def install_stop_handlers() -> None:
    """Make SIGINT and SIGTERM set the stop flag instead of raising (main thread only)."""
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)


def ignore_further_signals() -> None:
    """Ignore SIGINT and SIGTERM from now on (the process is about to exit).

    The interpreter's finalization resets Python-level handlers to the default
    action, so a second Ctrl-C during it would kill the process (status -2) after
    a clean shutdown; an ignored signal stays ignored.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def stop_requested() -> bool:
    """Return whether SIGINT or SIGTERM arrived since :func:`install_stop_handlers`."""
    return _STOP['signal'] is not None


def stop_signal() -> int | None:
    """Return the first stop signal received (None: none)."""
    return _STOP['signal']


def stop_status(*, ends_by_itself: bool = False) -> int:
    """Return the exit status of a stopped script (0 if none).

    130 after SIGINT; after SIGTERM 0 for a node (its normal end), 143 for a tool
    that ``ends_by_itself``.
    """
    signum = _STOP['signal']
    return EXIT_OK if signum is None else exit_status(signum, ends_by_itself=ends_by_itself)


def report_stop(prog: str, kept: str = 'shut down cleanly', *, ends_by_itself: bool = False
                ) -> int:
    """Print the stop line and return :func:`stop_status`.

    The line is printed after SIGINT, and after any stop of a tool that
    ``ends_by_itself`` (a node ends silently on SIGTERM, its normal end).
    """
    signum = _STOP['signal']
    if signum is not None and (ends_by_itself or signum == signal.SIGINT):
        print(stop_line(prog, signum, kept), file=sys.stderr, flush=True)
    return stop_status(ends_by_itself=ends_by_itself)


def wants_help(own_args: Sequence[str]) -> bool:
    """Return whether the script's own arguments (not ROS's) ask for help."""
    return any(a in ('-h', '--help') for a in own_args)


# --------------------------------------------------------------------- help text

def _source(module: str) -> tuple[str, ast.Module]:
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), module + '.py')
    with open(path, encoding='utf-8') as f:
        text = f.read()
    return text, ast.parse(text)


def _constants(*modules: str) -> dict[str, str]:
    """Return {NAME: 'value'} of the module-level ``NAME = constant`` of ``modules``."""
    out = {}
    for module in modules:
        _text, tree = _source(module)
        for stmt in tree.body:
            if (isinstance(stmt, ast.Assign) and len(stmt.targets) == 1
                    and isinstance(stmt.targets[0], ast.Name)
                    and isinstance(stmt.value, ast.Constant)):
                out[stmt.targets[0].id] = str(stmt.value.value)
    return out


def _call_name(call: ast.Call) -> str:
    f = call.func
    return f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ''


def node_help(module: str) -> str:
    """Return the ``--help`` text of node ``module`` (read from its source)."""
    text, tree = _source(module)
    lines = text.splitlines()
    topics = _constants('common', module)
    doc = (ast.get_docstring(tree) or '').strip()
    summary = doc.split('\n\n')[0].replace('\n', ' ')
    params: list[str] = []
    subs: list[str] = []
    pubs: list[str] = []
    shared = False
    for call in ast.walk(tree):
        if not isinstance(call, ast.Call):
            continue
        name = _call_name(call)
        if name == 'declare_motion_cueing_parameters':
            shared = True
        elif (name == 'declare' and len(call.args) >= 3
              and isinstance(call.args[1], ast.Constant)):
            default = ast.get_source_segment(text, call.args[2]) or '?'
            default = topics.get(default, default)  # a named constant: its value
            line = lines[call.lineno - 1]
            note = line.split('#', 1)[1].strip() if '#' in line else ''
            params.append((f'  {call.args[1].value} (default {default})'
                           + (f': {note}' if note else ''), call.lineno))
        elif name in ('create_publisher', 'create_subscription') and len(call.args) >= 2:
            kind = call.args[0]
            topic = call.args[1]
            type_name = kind.id if isinstance(kind, ast.Name) else '?'
            topic_name = (topics.get(topic.id, topic.id) if isinstance(topic, ast.Name)
                          else str(topic.value) if isinstance(topic, ast.Constant) else '?')
            entry = (f'  {topic_name} ({type_name})', call.lineno)
            (pubs if name == 'create_publisher' else subs).append(entry)
    ordered = [e for e, _ in sorted(params, key=lambda p: p[1])]
    out = [f'usage: {module} [-h] [--ros-args [--params-file FILE] [-p NAME:=VALUE ...] '
           '[-r FROM:=TO ...]]', '', summary, '']
    out.append('subscribes:')
    out += [e for e, _ in sorted(subs, key=lambda s: s[1])] or ['  (none)']
    out.append('publishes:')
    out += [e for e, _ in sorted(pubs, key=lambda s: s[1])] or ['  (none)']
    out.append('parameters of this node (-p NAME:=VALUE, or a params-file section '
               f'"{module}:"):')
    out += ordered or ['  (none)']
    if shared:
        from motion_cueing.model.params import default_flat_parameters

        keys = sorted(default_flat_parameters())
        groups: dict[str, int] = {}
        for key in keys:
            group = key.split('.')[0] + '.*' if '.' in key else key
            groups[group] = groups.get(group, 0) + 1
        listing = ', '.join(g if n == 1 and not g.endswith('*') else f'{g} ({n})'
                            for g, n in groups.items())
        out += ['shared parameters (config/motion_cueing.yaml, --params-file FILE, or -p):',
                f'  {len(keys)} keys: {listing}']
    out += ['', 'An unknown parameter or a value of the wrong type is an error (exit 2). '
            'Ctrl-C stops the node (one line, exit 130), SIGTERM too (exit 0). More: '
            'docs/nodes.md.']
    return '\n'.join(out)


# ------------------------------------------------------------------ entry points

def _split_own(argv: Sequence[str]) -> list[str]:
    own: list[str] = []
    inside = False
    for arg in argv[1:]:
        if arg == '--ros-args':
            inside = True
        elif inside and arg == '--':
            inside = False
        elif not inside:
            own.append(arg)
    return own


def run(module: str, argv: Sequence[str] | None = None) -> int:
    """Run node or script ``module`` with ``argv`` (argv[0] = its name); return the status."""
    install_stop_handlers()
    argv = list(sys.argv if argv is None else argv)
    if module in NODE_MODULES and wants_help(_split_own(argv)):
        print(node_help(module))
        return 0
    mod = importlib.import_module(f'motion_cueing.nodes.{module}')
    prog = 'motion_cueing_sim' if module == 'sim' else module
    if stop_requested():  # stopped while starting: nothing to clean up yet
        ignore_further_signals()
        return report_stop(prog, 'nothing started', ends_by_itself=module == 'sim')
    status = int(mod.main(argv[1:] if module == 'sim' else argv) or 0)
    ignore_further_signals()
    return status


def cueing_node() -> int:
    """Console script ``cueing_node``."""
    return run('cueing_node')


def platform_sim_node() -> int:
    """Console script ``platform_sim_node``."""
    return run('platform_sim_node')


def inverse_kinematics_node() -> int:
    """Console script ``inverse_kinematics_node``."""
    return run('inverse_kinematics_node')


def workspace_limits_node() -> int:
    """Console script ``workspace_limits_node``."""
    return run('workspace_limits_node')


def perception_node() -> int:
    """Console script ``perception_node``."""
    return run('perception_node')


def motion_monitor_node() -> int:
    """Console script ``motion_monitor_node``."""
    return run('motion_monitor_node')


def flight_signal_node() -> int:
    """Console script ``flight_signal_node``."""
    return run('flight_signal_node')


def motion_driver_node() -> int:
    """Console script ``motion_driver_node``."""
    return run('motion_driver_node')


def flight_bridge_node() -> int:
    """Console script ``flight_bridge_node``."""
    return run('flight_bridge_node')


def visualization_node() -> int:
    """Console script ``visualization_node``."""
    return run('visualization_node')


def bag_recorder() -> int:
    """Console script ``bag_recorder``."""
    return run('bag_recorder')


def bag_player() -> int:
    """Console script ``bag_player``."""
    return run('bag_player')


def motion_cueing_sim() -> int:
    """Console script ``motion_cueing_sim``."""
    return run('sim')


def _module_main() -> int:
    if len(sys.argv) < 2 or sys.argv[1] not in NODE_MODULES + OTHER_MODULES:
        print('usage: python -m motion_cueing.nodes.startup NODE [args]; NODE one of '
              + ', '.join(NODE_MODULES + OTHER_MODULES), file=sys.stderr)
        return 2
    return run(sys.argv[1], sys.argv[1:])


if __name__ == '__main__':
    raise SystemExit(_module_main())
