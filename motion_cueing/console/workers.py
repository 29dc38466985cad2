# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Worker processes that leave Ctrl-C to their parent (docs/nodes.md, "Stopping").

A terminal's Ctrl-C reaches every process of the foreground group: worker
processes would each raise KeyboardInterrupt and print a traceback, while the
parent waits for them. Here workers start with SIGINT blocked (inherited through
fork and exec, so also while a spawned worker imports) and then ignored; on a stop
the parent kills them at once instead of waiting for their tasks.
"""

from __future__ import annotations

from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
import signal
from types import TracebackType
from typing import Any, Callable, Iterator


@contextmanager
def sigint_blocked() -> Iterator[None]:
    """Block SIGINT in this thread while worker processes start (they inherit the mask).

    A SIGINT meanwhile is delivered to this process when the block ends.
    """
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def ignore_sigint(initializer: Callable[..., Any] | None = None, *initargs: Any) -> None:
    """Worker initializer: ignore SIGINT, then run ``initializer(*initargs)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*initargs)


class WorkerPool(ProcessPoolExecutor):
    """A ProcessPoolExecutor whose workers ignore Ctrl-C; left by an exception, it kills them.

    Workers are started (lazily, by ``submit``) with SIGINT blocked; leaving the
    ``with`` block by an exception (a stop) cancels what has not started and kills
    the workers instead of waiting for their running tasks.
    """

    def __init__(self, max_workers: int | None = None, mp_context: Any = None,
                 initializer: Callable[..., Any] | None = None, initargs: tuple[Any, ...] = ()
                 ) -> None:
        """Create the pool (arguments as ProcessPoolExecutor's)."""
        super().__init__(max_workers=max_workers, mp_context=mp_context,
                         initializer=ignore_sigint, initargs=(initializer, *initargs))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Submit ``fn(*args, **kwargs)``; a worker started for it has SIGINT blocked."""
        with sigint_blocked():
            return super().submit(fn, *args, **kwargs)

    def kill(self) -> None:
        """Cancel pending tasks and kill the workers now (their running tasks are lost)."""
        processes = list((getattr(self, '_processes', None) or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.kill()
        for process in processes:
            process.join(timeout=5.0)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> bool | None:
        """Shut down normally after success; kill the workers after an exception."""
        if exc_type is not None:
            self.kill()
            return None
        return super().__exit__(exc_type, exc, tb)
