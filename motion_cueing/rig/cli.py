# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Console script ``motion_cueing_geometry``: your own rig's ``platform.*`` keys.

From the joint circles, the pair angles, the leg length or platform height and the
strokes (:class:`motion_cueing.rig.design.RigDesign`) it checks the rig, prints the
single-DOF ranges at the null pose and, with ``--out``, writes a complete parameters
file: the starting file (``--from``, default the packaged one) with its ``platform:``
block replaced. Without layout options it checks the starting file's own geometry.
``--figure`` draws the top and side view. Exit status 0; 1 if a check fails (no file
is written then); 2 with one line for bad arguments.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import re
import sys
from typing import Any, Sequence

import numpy as np

from motion_cueing.console.interrupt import held, keep, run_cli
from motion_cueing.model.params import (default_params_path, load_params, ParamsError,
                                        PlatformGeometry, read_ros_parameters_yaml)
from motion_cueing.rig.design import check, DOF_NAMES, RigDesign, RigError, RigReport

LAYOUT = ('base_radius_m', 'platform_radius_m', 'base_pair_angle_deg',
          'platform_pair_angle_deg')


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # type: ignore[override]
        self.exit(2, f'{self.prog}: error: {message}\n')


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog='motion_cueing_geometry',
                description=('Your own six-actuator motion base: platform.* keys from the '
                             'joint circles, the pair angles, the leg length or platform '
                             'height and the strokes; checks, single-DOF ranges, a drawing.'),
                epilog=('Layout as in the seed\'s Table 2.2 (docs/own_motion_base.md): '
                        'platform pairs centred at 0, -120, +120 deg, base pairs at +60, '
                        '-60, 180 deg, angles from x forward towards y right. Table 2.2 '
                        'is --base-radius-m 2.4863 --base-pair-angle-deg 14.34 '
                        '--platform-radius-m 2.1131 --platform-pair-angle-deg 4.133 '
                        '--neutral-length-m 3.38 --platform-height-m 2.58064.'))
    p.add_argument('--base-radius-m', type=float, help='radius of the lower joint circle, m')
    p.add_argument('--platform-radius-m', type=float,
                   help='radius of the upper joint circle, m')
    p.add_argument('--base-pair-angle-deg', type=float,
                   help='angle between the two lower joints of a pair, deg')
    p.add_argument('--platform-pair-angle-deg', type=float,
                   help='angle between the two upper joints of a pair, deg')
    p.add_argument('--neutral-length-m', type=float,
                   help='mid-stroke actuator length L (eq. 2-70), m; without it the null '
                        'pose is at mid-stroke')
    p.add_argument('--platform-height-m', type=float,
                   help='height of the upper joint plane above the lower one at the null '
                        'pose, m; without it the null pose is at mid-stroke')
    p.add_argument('--stroke-m', type=float,
                   help='half of the total extension range, m (default: the starting file)')
    p.add_argument('--usable-stroke-m', type=float,
                   help='half range actually used, m (default: the starting file)')
    p.add_argument('--leg-clearance-m', type=float, default=0.05,
                   help='smallest distance allowed between two legs, m (default 0.05)')
    p.add_argument('--from', dest='source', type=Path, default=None, metavar='FILE',
                   help='parameters file to start from (default: the packaged one)')
    p.add_argument('--out', type=Path, default=None, metavar='FILE',
                   help='write the complete parameters file here (must not exist)')
    p.add_argument('--figure', type=Path, default=None, metavar='PNG',
                   help='draw the rig (top and side view) into this PNG')
    return p


def _design(opts: Any, source: PlatformGeometry) -> RigDesign | None:
    given = [getattr(opts, k) is not None for k in LAYOUT]
    heights = (opts.neutral_length_m, opts.platform_height_m)
    if not any(given) and all(h is None for h in heights):
        return None  # check the starting file's own geometry
    if not all(given):
        missing = [f'--{k.replace("_", "-")}' for k, g in zip(LAYOUT, given) if not g]
        raise RigError('a layout needs ' + ', '.join(missing))
    return RigDesign(
        base_radius_m=opts.base_radius_m, platform_radius_m=opts.platform_radius_m,
        base_pair_angle_deg=opts.base_pair_angle_deg,
        platform_pair_angle_deg=opts.platform_pair_angle_deg,
        neutral_length_m=opts.neutral_length_m, platform_height_m=opts.platform_height_m,
        stroke_m=source.stroke_m if opts.stroke_m is None else opts.stroke_m,
        usable_stroke_m=(source.usable_stroke_m if opts.usable_stroke_m is None
                         else opts.usable_stroke_m))


def _number(value: float) -> str:
    text = repr(round(float(value), 6))
    return '0.0' if text == '-0.0' else text


def platform_block(geometry: PlatformGeometry, indent: str, note: str) -> list[str]:
    """Return the lines of a ``platform:`` block (``indent`` = the key's indentation)."""
    inner = indent + '  '
    lines = [f'{indent}platform:', f'{inner}# Written by motion_cueing_geometry '
             '(docs/own_motion_base.md):']
    lines += [f'{inner}# {line}' for line in note.splitlines()]
    lines.append(f'{inner}# Upper joints A_i,c in the platform frame, lower joints B_i in '
                 'motion_base_ned (z down).')
    for end, joints in (('upper', geometry.upper_joints_platform_m),
                        ('lower', geometry.lower_joints_base_m)):
        for k, axis in enumerate('xyz'):
            values = ', '.join(_number(v) for v in joints[:, k])
            lines.append(f'{inner}{end}_joints_{axis}_m: [{values}]')
    for key, value, comment in (
            ('neutral_length_m', geometry.neutral_length_m, 'L of eq. 2-70'),
            ('stroke_m', geometry.stroke_m, 'half of the total extension range, eq. 2-71'),
            ('usable_stroke_m', geometry.usable_stroke_m,
             'half range actually usable (hardware protection), 2.2.3'),
            ('da_scale_factor', geometry.da_scale_factor, 'D/A scale factor of eq. 2-72'),
            ('actuator_bandwidth_radps', geometry.actuator_bandwidth_radps,
             'first-order actuator model, eq. 2-73')):
        lines.append(f'{inner}{key}: {_number(value)}'.ljust(len(inner) + 32) + f'  # {comment}')
    return lines


def replace_platform_block(text: str, geometry: PlatformGeometry, note: str) -> str:
    """Return the parameters file ``text`` with its ``platform:`` block replaced."""
    lines = text.splitlines()
    start = next((i for i, ln in enumerate(lines) if re.match(r'^\s*platform:\s*(#.*)?$', ln)),
                 None)
    if start is None:
        raise RigError('the starting file has no platform: block')
    indent = lines[start][:len(lines[start]) - len(lines[start].lstrip())]
    end = start + 1
    while end < len(lines):
        stripped = lines[end].strip()
        depth = len(lines[end]) - len(lines[end].lstrip())
        if stripped and depth <= len(indent):
            break
        end += 1
    while end > start + 1 and not lines[end - 1].strip():
        end -= 1  # keep the blank lines after the block
    out = lines[:start] + platform_block(geometry, indent, note) + lines[end:]
    return '\n'.join(out) + '\n'


def _r(value: float, digits: int = 4) -> float:
    """Round for printing, without a negative zero."""
    return round(float(value), digits) + 0.0


def _print_report(geometry: PlatformGeometry, report: RigReport) -> None:
    q = report.quiescent_extension_m
    print(f'null pose: extensions {_r(np.min(q)):+.4f} .. {_r(np.max(q)):+.4f} m (usable stroke '
          f'+-{geometry.usable_stroke_m:g} m, stroke +-{geometry.stroke_m:g} m); legs at '
          f'least {report.min_leg_distance_m:.3f} m apart (legs {report.closest_legs[0]} and '
          f'{report.closest_legs[1]}); Jacobian condition {report.jacobian_condition:.3g}')
    if np.all(np.isfinite(report.lower_m)):
        print('single-DOF ranges at the null pose (usable stroke, the others held):')
        for k, name in enumerate(DOF_NAMES):
            lo, hi = report.lower_m[k], report.upper_m[k]
            if k < 3:
                print(f'  {name:<6} {lo:+.4f} .. {hi:+.4f} m')
            else:
                print(f'  {name:<6} {math.degrees(lo):+.2f} .. {math.degrees(hi):+.2f} deg')
    for problem in report.problems:
        print(f'problem: {problem}')


PROG = 'motion_cueing_geometry'


def main(args: Sequence[str] | None = None) -> int:
    """Run ``motion_cueing_geometry`` under the stop rule; return the exit status."""
    return run_cli(PROG, _main, args)


def _partial(path: Path) -> Path:
    """Return where ``path`` is written before it is moved into place (same suffix)."""
    return path.with_name(f'.{path.stem}.partial{path.suffix}')


def _move_into_place(partial: Path, final: Path) -> None:
    with held():  # a stop waits until the file is whole in its place
        partial.replace(final)
        keep(f'{final} is complete')


def _main(args: Sequence[str] | None = None) -> int:
    opts = _parser().parse_args(sys.argv[1:] if args is None else list(args))
    prog = PROG
    keep('nothing written')
    source = opts.source or default_params_path()
    try:
        if opts.out is not None and opts.out.exists():
            raise RigError(f'{opts.out} exists already; choose a new file')
        if opts.out is not None and not opts.out.absolute().parent.is_dir():
            raise RigError(f'the directory of {opts.out} does not exist')
        base = load_params(source).platform
        design = _design(opts, base)
        if not (math.isfinite(opts.leg_clearance_m) and opts.leg_clearance_m >= 0.0):
            raise RigError('--leg-clearance-m must be >= 0')
        if design is None:
            geometry = base
            note = f'checked as given in {source}'
        else:
            geometry = design.geometry(da_scale_factor=base.da_scale_factor,
                                       actuator_bandwidth_radps=base.actuator_bandwidth_radps)
        report = check(geometry, opts.leg_clearance_m)
        if design is not None:
            note = (f'base circle {design.base_radius_m:g} m, pairs '
                    f'{design.base_pair_angle_deg:g} deg; platform circle '
                    f'{design.platform_radius_m:g} m, pairs {design.platform_pair_angle_deg:g}'
                    f' deg;\nheight {design.height_m():.6g} m, L {design.length_m():.6g} m; '
                    f'null-pose extension {_r(np.mean(report.quiescent_extension_m)):.4f} m.')
            print(f'{prog}: {note.replace(chr(10), " ")}')
        else:
            print(f'{prog}: {note}')
    except (RigError, ParamsError, ValueError) as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 2
    _print_report(geometry, report)
    if opts.figure is not None:
        from motion_cueing.rig.drawing import draw_rig

        figure = Path(opts.figure)
        try:
            draw_rig(geometry, _partial(figure), title=_title(geometry))
            _move_into_place(_partial(figure), figure)
        finally:
            _partial(figure).unlink(missing_ok=True)
        print(f'wrote {figure}')
    if not report.ok:
        print(f'{prog}: the rig fails {len(report.problems)} check(s)'
              + ('; no file written' if opts.out is not None else ''), file=sys.stderr)
        return 1
    if opts.out is not None and design is not None:
        text = replace_platform_block(Path(source).read_text(), geometry, note)
        partial = _partial(opts.out)
        try:
            partial.write_text(text)
            written = load_params(partial).platform  # read back: the keys say what we meant
            for name in ('upper_joints_platform_m', 'lower_joints_base_m'):
                if np.max(np.abs(getattr(written, name) - getattr(geometry, name))) > 1e-6:
                    raise AssertionError(f'{opts.out}: {name} did not survive the writing')
            flat = read_ros_parameters_yaml(partial)
            _move_into_place(partial, opts.out)
        finally:
            partial.unlink(missing_ok=True)
        print(f'wrote {opts.out} ({sum(k.startswith("platform.") for k in flat)} platform.* '
              f'keys; everything else as in {source})')
    elif opts.out is not None:
        print(f'{prog}: no layout options: nothing to write', file=sys.stderr)
        return 2
    return 0


def _title(geometry: PlatformGeometry) -> str:
    q = float(np.mean(geometry.lower_joints_base_m[:, 2]))
    return (f'rig at the null pose: L {geometry.neutral_length_m:g} m, stroke '
            f'+-{geometry.stroke_m:g} m (usable +-{geometry.usable_stroke_m:g} m), '
            f'base joints {q:.4g} m below the platform')


if __name__ == '__main__':
    raise SystemExit(main())
