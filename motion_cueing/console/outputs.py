# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Outputs that are complete or absent: written beside their place, moved in at the end.

A tool stopped half-way (Ctrl-C, SIGTERM, an error) must not leave half a report,
a CSV without its figures or a bag without its index where its outputs belong.
:class:`Staged` gives the tool a directory of the same name in a hidden sibling
(``PARENT/.NAME.partial-PID/NAME``: same file system, and files named after their
directory, as rosbag2 names its storage file, keep the final name); on success
:meth:`Staged.commit` moves it into place with the stop signals held back, on any
exception the staging directory is removed. An existing directory keeps the files
the tool does not write (a report replaces its own files, nothing else).
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
from types import TracebackType
from typing import Sequence

from motion_cueing.console.interrupt import held, keep

PARTIAL = '.partial-'


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return pid != os.getpid()


def _remove_abandoned(final: Path) -> None:
    """Remove the staging areas of ``final`` left by killed runs (SIGKILL, power cut)."""
    if not final.parent.is_dir():
        return
    for area in final.parent.glob(f'.{final.name}{PARTIAL}*'):
        pid = area.name[len(final.name) + 1 + len(PARTIAL):].split('-')[0]
        if pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(area, ignore_errors=True)


def _replace(src: Path, dst: Path) -> None:
    """Move ``src`` onto ``dst`` (a directory replaces a directory of that name)."""
    if dst.is_dir() and not dst.is_symlink():
        old = dst.with_name(f'.{dst.name}{PARTIAL}{os.getpid()}-old')
        dst.rename(old)
        src.rename(dst)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(src, dst)


class Staged:
    """A directory output written in a hidden sibling and moved into ``final`` at the end.

    Use as a context manager (commits on success, discards on an exception) or call
    :meth:`commit` / :meth:`discard`. ``path`` is where the tool writes. ``merge``:
    an existing ``final`` keeps its other files (else it is replaced as a whole).
    The staging area is made at once: an unwritable place fails here, before any work.
    """

    def __init__(self, final: Path | str, *, merge: bool = True, create: bool = True) -> None:
        """Stage ``final``; ``create``: make ``path`` (else only its parent, e.g. for a bag)."""
        self.final = Path(final)
        self.merge = merge
        self.area = self.final.parent / f'.{self.final.name}{PARTIAL}{os.getpid()}'
        self.path = self.area / self.final.name
        self.done = False
        _remove_abandoned(self.final)
        self.final.parent.mkdir(parents=True, exist_ok=True)
        self.area.mkdir()
        if create:
            self.path.mkdir()

    def commit(self) -> Path:
        """Move the staged outputs into ``final`` (signals held back); return ``final``."""
        with held():
            if self.merge and self.final.is_dir():
                for entry in sorted(self.path.iterdir()):
                    _replace(entry, self.final / entry.name)
                self.path.rmdir()
            elif self.final.exists():
                _replace(self.path, self.final)
            else:
                self.path.rename(self.final)
            self.area.rmdir()
            self.done = True
            keep(f'{self.final} is complete')  # what a stop now would leave
        return self.final

    def discard(self) -> None:
        """Remove the staged outputs (signals held back: the removal is not cut short)."""
        with held():
            shutil.rmtree(self.area, ignore_errors=True)
        self.done = True

    def __enter__(self) -> Staged:
        """Return self (write into ``self.path``)."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Commit on success, discard on an exception (and let it propagate)."""
        if self.done:
            return
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def staged_bag(final: Path | str) -> Staged:
    """Return a :class:`Staged` for a new bag directory ``final`` (a writer makes ``path``)."""
    return Staged(final, merge=False, create=False)


def commit_all(staged: Sequence[Staged]) -> None:
    """Commit several staged outputs together (a stop meanwhile waits until all are in)."""
    with held():
        for item in staged:
            item.commit()
        keep(' and '.join(str(item.final) for item in staged) + ' complete')


def discard_all(staged: Sequence[Staged]) -> None:
    """Discard every staged output not committed yet."""
    for item in staged:
        if not item.done:
            item.discard()
