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


# The architecture: every import points down this list (README, "Layout"). A module
# belongs to the longest prefix that names it; imports under ``if TYPE_CHECKING:`` are
# annotations only and do not count.
LAYERS = [
    ['motion_cueing.console'],  # stdlib only: the stop rule every console script shares
    ['motion_cueing.model', 'motion_cueing'],
    ['motion_cueing.drivers'],
    ['motion_cueing.bridges'],
    ['workspace_limits.exact', 'workspace_limits.seed_method', 'workspace_limits.batch_fk',
     'workspace_limits.filtering', 'workspace_limits.compute', 'workspace_limits'],
    ['motion_cueing.rig'],
    ['motion_cueing.view'],
    ['motion_cueing.perception'],
    ['motion_cueing.flight'],
    ['workspace_limits.io'],
    ['motion_cueing.offline'],
    ['workspace_limits.criteria'],
    ['motion_cueing.cluster'],
    ['motion_cueing.omct'],
    ['motion_cueing.tuning'],
    ['workspace_limits.report'],
    ['workspace_limits.monitor'],
    ['motion_cueing.nodes'],
]
# Upward imports allowed, each with its reason.
UPWARD_ALLOWED = {
    ('motion_cueing.omct.cli', 'motion_cueing.nodes.omct_nodes'):
        '--through-nodes runs the OMCT on the ROS 2 nodes; imported only when asked',
}


def _layer(module):
    best = None
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + '.')) and (
                    best is None or len(prefix) > best[1]):
                best = (index, len(prefix))
    return None if best is None else best[0]


def _runtime_imports(tree):
    """Yield (line, module) of every absolute import outside ``if TYPE_CHECKING:``."""
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and 'TYPE_CHECKING' in ast.unparse(node.test):
            typing_only.update(id(n) for n in ast.walk(node))
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module
            for alias in node.names:  # from package import module
                yield node.lineno, node.module + '.' + alias.name


def test_every_package_module_has_a_layer():
    for pkg in CORE_PACKAGES:
        for f in (ROOT / pkg).rglob('*.py'):
            module = '.'.join(f.relative_to(ROOT).with_suffix('').parts)
            assert _layer(module.removesuffix('.__init__')) is not None, module


def test_imports_point_down_the_layers():
    offenders = []
    for pkg in CORE_PACKAGES:
        for f in sorted((ROOT / pkg).rglob('*.py')):
            module = '.'.join(f.relative_to(ROOT).with_suffix('').parts)
            module = module.removesuffix('.__init__')
            mine = _layer(module)
            for line, name in _runtime_imports(ast.parse(f.read_text())):
                theirs = _layer(name)
                if theirs is None or theirs <= mine:
                    continue
                if any(module == a and (name == b or name.startswith(b + '.'))
                       for a, b in UPWARD_ALLOWED):
                    continue
                offenders.append(f'{f.relative_to(ROOT)}:{line} imports {name}')
    assert not offenders, 'imports pointing up the layers: ' + '; '.join(offenders)


def test_no_file_name_prefix_stands_in_for_a_folder():
    # Three files of one folder sharing the word before their first underscore
    # (after ``test_``) are a folder waiting to be made.
    tracked = subprocess.run(['git', 'ls-files', '*.py'], cwd=ROOT, capture_output=True,
                             text=True).stdout.split()
    if not tracked:
        pytest.skip('not a git checkout')
    groups = {}
    for name in tracked:
        path = Path(name)
        key = path.stem.removeprefix('test_').split('_')[0]
        groups.setdefault((str(path.parent), key), []).append(path.name)
    crowded = {f'{d}/{k}*': v for (d, k), v in groups.items() if len(v) >= 3}
    assert not crowded, crowded
