# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Run every benchmark and write its JSON and figures into one directory.

Usage: python -m bench --out out/bench [--only NAME,...]
(names: limits, report, full_recording, figures, perception_memory, cueing, input_hold,
tuning, nodes, contention, monitor, bridge, view, mpc)
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
import platform
import sys
import time
import traceback

BENCHMARKS = ('limits', 'report', 'full_recording', 'figures', 'perception_memory', 'cueing',
              'input_hold', 'tuning', 'nodes', 'contention', 'monitor', 'bridge', 'view', 'mpc')


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks; return 0 if all ran, 1 if one failed."""
    parser = argparse.ArgumentParser(prog='python -m bench', description=__doc__)
    parser.add_argument('--out', type=Path, default=Path('out/bench'),
                        help='directory for <name>.json and figures (default out/bench)')
    parser.add_argument('--only', default=','.join(BENCHMARKS),
                        help='comma-separated subset of: ' + ', '.join(BENCHMARKS))
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.only.split(',') if n.strip()]
    unknown = sorted(set(names) - set(BENCHMARKS))
    if unknown:
        print(f'error: unknown benchmark(s): {", ".join(unknown)}', file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    overview: dict[str, object] = {'machine': platform.platform(),
                                   'python': platform.python_version()}
    failed = False
    for name in names:
        print(f'== bench {name}', flush=True)
        start = time.perf_counter()
        try:
            module = importlib.import_module(f'bench.{name}')
            result = module.run(args.out)
        except Exception:  # noqa: BLE001 - report and go on with the others
            traceback.print_exc()
            overview[name] = {'error': 'failed, see the log above'}
            failed = True
            continue
        overview[name] = {'wall_s': round(time.perf_counter() - start, 2),
                          'json': str(args.out / f'{name}.json'),
                          **{k: v for k, v in result.items()
                             if isinstance(v, (int, float, str, bool))}}
        print(json.dumps(overview[name], indent=2), flush=True)
    (args.out / 'overview.json').write_text(json.dumps(overview, indent=2) + '\n')
    print(f'benchmark results in {args.out}/', flush=True)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
