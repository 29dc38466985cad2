# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""Code checks run as tests, as in ros2/examples: flake8, pep257, copyright, mypy.

Plus the project's own rule: the numerical core imports no ROS and no matplotlib at
module level (STYLE.md habit 1), so notebooks and offline tools can use it.
"""

import ast
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
CODE_DIRS = ['motion_cueing', 'workspace_limits', 'test', 'bench', 'setup.py']
CORE_PACKAGES = ['motion_cueing', 'workspace_limits']


def _python_files():
    files = []
    for entry in CODE_DIRS:
        path = ROOT / entry
        if path.is_file():
            files.append(path)
        elif path.is_dir():
            files.extend(sorted(path.rglob('*.py')))
    return files


def _core_files():
    out = []
    for pkg in CORE_PACKAGES:
        for f in sorted((ROOT / pkg).rglob('*.py')):
            if 'nodes' not in f.relative_to(ROOT).parts:
                out.append(f)
    return out


@pytest.mark.linter
def test_flake8():
    from ament_flake8.main import main_with_errors

    rc, errors = main_with_errors(argv=[str(p) for p in CODE_DIRS if (ROOT / p).exists()])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)


@pytest.mark.linter
def test_pep257():
    from ament_pep257.main import main

    # ament's convention, also accepting the summary on the docstring's first line.
    rc = main(argv=['--add-ignore', 'D213', '--']
              + [str(ROOT / p) for p in CODE_DIRS if (ROOT / p).exists()])
    assert rc == 0, 'Found code style errors / warnings'


@pytest.mark.linter
def test_copyright_header():
    # ament_copyright is not published as a wheel; this checks the same promise.
    missing = [str(f.relative_to(ROOT)) for f in _python_files()
               if f.stat().st_size > 0
               and 'Copyright' not in f.read_text().splitlines()[0]]
    assert not missing, 'files without a copyright line: ' + ', '.join(missing)
    licensed = [f for f in _python_files() if f.stat().st_size > 0
                and 'SPDX-License-Identifier: Apache-2.0' in f.read_text()[:300]]
    assert len(licensed) == len([f for f in _python_files() if f.stat().st_size > 0])


def _module_level_imports(tree):
    for node in tree.body:
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_core_has_no_ros_or_matplotlib_imports():
    offenders = []
    for f in _core_files():
        tree = ast.parse(f.read_text())
        for name in _module_level_imports(tree):
            top = name.split('.')[0]
            if top in ('rclpy', 'matplotlib') or top.endswith('_msgs'):
                offenders.append(f'{f.relative_to(ROOT)}: {name}')
        # anywhere in the file, ROS is never imported by the core
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ''])
                for name in names:
                    top = name.split('.')[0]
                    if top == 'rclpy' or top.endswith('_msgs'):
                        offenders.append(f'{f.relative_to(ROOT)}: {name} (nested)')
    assert not offenders, 'ROS/matplotlib imports in the numerical core: ' + \
        '; '.join(sorted(set(offenders)))


def test_mypy_core():
    files = [str(f) for f in _core_files()]
    proc = subprocess.run(
        [sys.executable, '-m', 'mypy', '--ignore-missing-imports', '--no-error-summary',
         '--follow-imports=silent', '--cache-dir', str(ROOT / 'out' / 'mypy_cache'),
         *files],
        cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
