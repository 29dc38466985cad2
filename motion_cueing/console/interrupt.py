# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The stop rule of every console script (docs/nodes.md, "Stopping: Ctrl-C and SIGTERM").

- Ctrl-C (SIGINT): the script stops cleanly, prints one line on stderr,
  ``PROG: stopped by Ctrl-C (SIGINT); <what was kept>``, and exits 130 (128 + 2).
- SIGTERM: the same line with ``SIGTERM``. A tool that ends by itself when its work
  is done (offline run, report, OMCT, tuning, bag recovery, simulator) exits 143
  (128 + 15): its work was not done. A node, the recorder and the player, which are
  normally ended by a supervisor, exit 0: SIGTERM is how they are meant to end.
- Outputs are complete or absent (:mod:`motion_cueing.console.outputs`); no traceback.

:func:`run_cli` gives a ROS-free command-line tool this rule: its ``main`` runs with
handlers that raise :class:`Interrupted` (a ``KeyboardInterrupt``) on the first
SIGINT or SIGTERM; signals during the clean-up after it are only recorded, so the
clean-up is not cut short. The nodes get the same rule through
``motion_cueing.nodes.startup`` (a flag instead of an exception: nothing may be
raised inside rclpy's C++ callbacks).
"""

from __future__ import annotations

from contextlib import contextmanager
import signal
import sys
import threading
from typing import Any, Callable, Iterator, Sequence

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: The kept-note before a tool has written anything.
NOTHING_WRITTEN = 'nothing written'

_STATE: dict[str, Any] = {'armed': False, 'signum': None, 'kept': NOTHING_WRITTEN,
                          'held': False, 'pending': None}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived while :func:`run_cli` ran the tool."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal_name(signum))
        self.signum = signum


def signal_name(signum: int) -> str:
    """Return how the stop line names ``signum``: 'Ctrl-C (SIGINT)' or 'SIGTERM'."""
    if signum == signal.SIGINT:
        return 'Ctrl-C (SIGINT)'
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f'signal {signum}'


def stop_line(prog: str, signum: int, kept: str) -> str:
    """Return the one line a stopped script prints (without newline)."""
    return f'{prog}: stopped by {signal_name(signum)}; {kept}'


def exit_status(signum: int, *, ends_by_itself: bool = True) -> int:
    """Return the exit status after a stop by ``signum`` (module docstring)."""
    if signum == signal.SIGINT:
        return EXIT_SIGINT
    if signum == signal.SIGTERM:
        return EXIT_SIGTERM if ends_by_itself else EXIT_OK
    return 128 + int(signum)


def _on_signal(signum: int, frame: Any) -> None:
    if _STATE['signum'] is None:
        _STATE['signum'] = signum
    if not _STATE['armed']:
        return  # a clean-up after a stop runs on
    if _STATE['held']:
        _STATE['pending'] = signum
        return
    _STATE['armed'] = False  # the clean-up that follows is not cut short
    raise Interrupted(signum)


@contextmanager
def held() -> Iterator[None]:
    """Hold a stop back while the block runs (e.g. outputs being moved into place).

    A signal meanwhile is raised as :class:`Interrupted` when the block has completed.
    The Python-level handler always runs in the main thread, so this holds whatever
    thread of the process the kernel delivered the signal to.
    """
    outer = _STATE['held']
    _STATE['held'] = True
    try:
        yield
    finally:
        _STATE['held'] = outer
    if not outer and _STATE['pending'] is not None and _STATE['armed']:
        signum = _STATE['pending']
        _STATE.update(pending=None, armed=False)
        raise Interrupted(signum)


def install() -> bool:
    """Make SIGINT and SIGTERM raise :class:`Interrupted` once (False: not the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return False
    _STATE.update(armed=True, signum=None, kept=NOTHING_WRITTEN, held=False, pending=None)
    for signum in STOP_SIGNALS:
        signal.signal(signum, _on_signal)
    return True


def rearm() -> None:
    """Let the next signal raise again.

    For a tool that goes on after a stop: the tuner writes its best result so far,
    and a second Ctrl-C abandons that. The first signal stays :func:`received`.
    """
    _STATE.update(armed=True, pending=None)


def received() -> int | None:
    """Return the first stop signal received since :func:`install` (None: none)."""
    return _STATE['signum']


def keep(text: str) -> None:
    """Say what a stop now would leave (the end of the stop line), e.g. 'DIR is complete'."""
    _STATE['kept'] = text


def kept() -> str:
    """Return the current kept-note (:func:`keep`)."""
    return str(_STATE['kept'])


def ignore_signals() -> None:
    """Ignore SIGINT and SIGTERM from now on (the process is about to exit).

    The interpreter's finalization resets Python-level handlers; a signal then
    would kill the process (status -2) after a clean stop. An ignored one stays so.
    """
    if threading.current_thread() is threading.main_thread():
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)


def run_cli(prog: str, main: Callable[[Sequence[str] | None], int],
            argv: Sequence[str] | None = None) -> int:
    """Run ``main(argv)`` under the stop rule; return its exit status.

    A stop prints :func:`stop_line` with the note of :func:`keep` and returns 130
    (SIGINT) or 143 (SIGTERM). As a console script (``argv`` None) the signals are
    ignored afterwards; called with an argument list (tests, other tools) the
    previous handlers are restored.
    """
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    installed = install()
    try:
        try:
            status = int(main(argv) or 0)
        except KeyboardInterrupt as exc:  # Interrupted, or one a library re-raised
            _STATE['armed'] = False
            signum = getattr(exc, 'signum', None) or received() or signal.SIGINT
            print(stop_line(prog, signum, kept()), file=sys.stderr, flush=True)
            return exit_status(signum)
        signum = received() if installed else None
        if signum is not None and status == EXIT_OK:
            # Stopped after the work was done and kept (e.g. while committing outputs).
            print(stop_line(prog, signum, kept()), file=sys.stderr, flush=True)
            return exit_status(signum)
        return status
    finally:
        _STATE['armed'] = False
        if installed:
            if argv is None:
                ignore_signals()
            else:
                for signum, handler in previous.items():
                    signal.signal(signum, handler)
