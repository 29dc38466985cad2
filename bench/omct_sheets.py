# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Make the OMCT sheets of docs/omct.md: both algorithms, and the adaptive one at three amplitudes.

``python -m bench.omct_sheets --out DIR`` writes DIR/omct_default.png (the full sheet of
the packaged parameters, adaptive and classical), DIR/omct_adaptive_amplitude.png
(tests 4, 6, 9 of the adaptive filter at amplitude scales 0.1, 1 and 3), and
the numbers of both as JSON (``--json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from motion_cueing.omct.analysis import run_omct
from motion_cueing.omct.sheet import plot_sheet
from motion_cueing.model.params import load_params

AMPLITUDE_TESTS = (4, 6, 9)
SCALES = (0.1, 1.0, 3.0)


def main() -> None:
    """Run both sheets."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--out', type=Path, default=Path('docs/img'))
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--json', type=Path, default=Path('out/omct/omct_sheets.json'),
                    help='where to write the numbers of both sheets')
    ap.add_argument('--both-json', type=Path, default=None,
                    help='omct.json of a finished `--algorithm both` run to reuse')
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    params = load_params()
    both = (json.loads(args.both_json.read_text()) if args.both_json
            else run_omct(params, 'both', workers=args.workers))
    plot_sheet(both, args.out / 'omct_default.png',
               title='OMCT of the packaged parameters: adaptive (seed) vs classical')
    amp = {}
    for scale in SCALES:
        res = run_omct(params, 'adaptive', AMPLITUDE_TESTS, scale, workers=args.workers)
        amp[f'adaptive x{scale:g}'] = res['adaptive']
    plot_sheet(amp, args.out / 'omct_adaptive_amplitude.png',
               title='OMCT of the adaptive filter at amplitude scales 0.1, 1 and 3')
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({'both': both, 'amplitude': amp}))


if __name__ == '__main__':
    main()
