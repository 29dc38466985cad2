# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Run pure jobs on a Dask cluster, in the order they were given.

A job is ``function(shared, item)`` or ``function(item)`` with a module-level
``function`` (workers import it: the package must be installed on every worker) and
picklable arguments. ``shared`` is sent to every worker once (``scatter`` with
``broadcast``), not once per job. Results come back in the order of the items, so a
tool gives the same output on a cluster as on local processes. No ROS, no I/O here:
whatever a job writes goes where the job's arguments say (a path the workers can
reach: shared storage).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Iterator, Sequence


class ClusterError(RuntimeError):
    """The scheduler cannot be reached, or dask.distributed is not installed."""


def connect(address: str, *, timeout_s: float = 10.0) -> Any:
    """Return a ``dask.distributed.Client`` connected to the scheduler at ``address``.

    Raises :class:`ClusterError` (one line) if it cannot connect.
    """
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - a pinned requirement
        raise ClusterError('--scheduler needs dask.distributed (pip install '
                           '"dask[distributed]")') from None
    try:
        return Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ClusterError(f'cannot connect to the Dask scheduler {address}: {text}') from None


def _call_shared(function: Callable[[Any, Any], Any], item: Any, shared: Any) -> Any:
    return function(shared, item)


class DaskJobs:
    """Jobs of one tool on a Dask cluster: ``map`` in order, ``as_completed`` for progress.

    ``address``: the scheduler (``tcp://host:8786``, or a LocalCluster's address).
    ``shared``: data every job of :meth:`map_shared` gets as its first argument.
    Use as a context manager; closing cancels what is still running.
    """

    def __init__(self, address: str, *, shared: Any = None) -> None:
        """Connect; scatter ``shared`` to every worker once."""
        self.address = address
        self.client = connect(address)
        self._shared = None
        if shared is not None:
            self._shared = self.client.scatter(shared, broadcast=True, hash=False)
        self._pending: list[Any] = []

    def __enter__(self) -> DaskJobs:
        """Return self."""
        return self

    def __exit__(self, *_exc: object) -> None:
        """Cancel unfinished jobs and disconnect."""
        self.close()

    @property
    def workers(self) -> int:
        """Return the number of worker threads the cluster has now (all workers)."""
        info = self.client.scheduler_info()
        return int(sum(w.get('nthreads', 1) for w in info.get('workers', {}).values()))

    def _submit(self, function: Callable[..., Any], items: Sequence[Any], shared: bool
                ) -> list[Any]:
        # pure=False: every job runs (two equal items are two jobs, as on a local pool).
        if shared:
            futures = self.client.map(_call_shared, [function] * len(items), list(items),
                                      shared=self._shared, pure=False)
        else:
            futures = self.client.map(function, list(items), pure=False)
        self._pending = [f for f in self._pending if not f.done()] + list(futures)
        return list(futures)

    def map(self, function: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        """Return ``[function(item) for item in items]``, computed on the cluster."""
        futures = self._submit(function, list(items), False)
        return list(self.client.gather(futures))

    def map_shared(self, function: Callable[[Any, Any], Any], items: Iterable[Any]
                   ) -> list[Any]:
        """Return ``[function(shared, item) for item in items]``, computed on the cluster."""
        futures = self._submit(function, list(items), True)
        return list(self.client.gather(futures))

    def as_completed(self, function: Callable[[Any], Any], items: Iterable[Any]
                     ) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, function(items[index]))`` as the jobs finish."""
        from distributed import as_completed

        futures = self._submit(function, list(items), False)
        index = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(futures, loop=self.client.loop):
            yield index[future.key], future.result()

    def cancel_pending(self) -> None:
        """Cancel the jobs still running (after an interruption)."""
        pending = [f for f in self._pending if not f.done()]
        if pending:
            try:
                self.client.cancel(pending)
            except Exception:  # noqa: BLE001 - the scheduler may be gone already
                pass
        self._pending.clear()

    def close(self) -> None:
        """Cancel what is still running and disconnect (the cluster keeps running)."""
        self.cancel_pending()
        self.client.close()


def run_ordered(address: str, function: Callable[[Any], Any], items: Iterable[Any]
                ) -> list[Any]:
    """Return ``[function(item) for item in items]`` computed on the cluster at ``address``."""
    with DaskJobs(address) as jobs:
        return jobs.map(function, items)
