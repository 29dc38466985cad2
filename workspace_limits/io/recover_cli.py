# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""``bag_recover BAG [--out BAG2] [--in-place]``: complete an unfinished rosbag2 recording.

Like ``ros2 bag reindex``: reads every complete message of a bag left by a killed
recorder (no metadata.yaml; mcap without summary and footer, maybe cut inside a
record; sqlite3 with a journal) and writes a complete, indexed bag in the same
storage: to ``--out`` (default ``BAG_recovered``), or over the original with
``--in-place`` (written beside it first, then swapped in). A complete bag is
left alone unless ``--out`` is given (then it is copied message by message).
Prints one line: what was recovered. Errors: one line, exit 2. Ctrl-C: one line,
exit 130; the new bag is written beside its place and moved in complete, BAG is
touched only by the final swap (:mod:`motion_cueing.console`).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Sequence

from motion_cueing.console.interrupt import EXIT_USAGE, held, keep, run_cli
from motion_cueing.console.outputs import staged_bag
from workspace_limits.io.recovery import (BagRecoveryError, describe, recover, unfinished_reason,
                                          write_recovered)

PROG = 'bag_recover'


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        print(f'{self.prog}: error: {message}', file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def _swap_in(new_dir: Path, bag: Path) -> None:
    """Replace the bag ``bag`` (directory or single file) by the bag directory ``new_dir``."""
    if bag.is_dir():
        old = bag.with_name(bag.name + '.unfinished')
        bag.rename(old)
        new_dir.rename(bag)
        # The storage file keeps the directory's name (rosbags names it after it).
        for file in bag.iterdir():
            if file.stem == new_dir.name:
                file.rename(bag / (bag.name + file.suffix))
        _rewrite_paths(bag / 'metadata.yaml', new_dir.name, bag.name)
        shutil.rmtree(old)
    else:
        storage = next(p for p in new_dir.iterdir() if p.suffix == bag.suffix)
        storage.replace(bag)
        shutil.rmtree(new_dir)


def _rewrite_paths(metadata: Path, old: str, new: str) -> None:
    text = metadata.read_text('utf8')
    for suffix in ('.mcap', '.db3'):
        text = text.replace(f'{old}{suffix}', f'{new}{suffix}')
    metadata.write_text(text, 'utf8')


def main(argv: Sequence[str] | None = None) -> int:
    """Run the console script; return the exit status (0, 2 bad input, 130 Ctrl-C)."""
    return run_cli(PROG, _main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = _Parser(prog=PROG, description=__doc__.splitlines()[0].split(': ', 1)[1])
    parser.add_argument('bag', help='rosbag2 directory, or a .mcap / .db3 file')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--out', default=None, help='new bag directory (must not exist)')
    where.add_argument('--in-place', action='store_true', help='repair BAG itself')
    opts = parser.parse_args(argv)
    bag = Path(opts.bag)
    try:
        if not bag.exists():
            raise BagRecoveryError(f'bag {bag} does not exist')
        reason = unfinished_reason(bag)
        if reason is None and opts.out is None:
            print(f'{PROG}: {bag} is complete; nothing to do', file=sys.stderr)
            return 0
        out = Path(opts.out) if opts.out else None
        if opts.in_place:
            out = bag.with_name(bag.stem + '.recovering')
        elif out is None:
            out = bag.with_name(bag.stem + '_recovered')
        if out.exists():
            raise BagRecoveryError(f'{out} exists already; choose another --out')
        keep(f'nothing written, {bag} untouched')
        recovered = recover(bag)
        staged = staged_bag(out)  # complete or absent: moved into place when written
        try:
            write_recovered(recovered, staged.path)
        except Exception as exc:  # noqa: BLE001 - rosbags WriterError, OSError
            staged.discard()
            raise BagRecoveryError(f'cannot write {out}: {exc}') from None
        except BaseException:
            staged.discard()
            raise
        with held():  # the new bag and the swap are done together, or not at all
            staged.commit()
            if opts.in_place:
                _swap_in(out, bag)
                out = bag
            keep(f'{out} is complete')
    except (BagRecoveryError, OSError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    what = describe(recovered) if reason else f'{bag}: {len(recovered.messages)} messages'
    print(f'{PROG}: {what}; wrote {out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
