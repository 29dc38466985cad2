# Copyright 2026 The motion_cueing authors
# SPDX-License-Identifier: Apache-2.0
"""The project documents itself: no tracked file points at documents outside it.

The external contract is ``docs/interfaces.md`` and the seed's errata are
``docs/errata.md``; nothing outside ``.ci/`` may refer to the notes they were
written from (their names are assembled here so that this file passes its own test).
"""

from __future__ import annotations

from pathlib import Path
import re
import subprocess

import pytest

from conftest import REPO_ROOT

FORBIDDEN = ('../' + 'shared', 'INTERFACES' + '.md', 'SEED' + '_NOTES')


def _tracked_files() -> list[str]:
    res = subprocess.run(['git', 'ls-files'], cwd=REPO_ROOT, capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip('not a git checkout')
    return [f for f in res.stdout.splitlines() if not f.startswith('.ci/')]


def test_no_tracked_file_points_outside_the_project():
    files = _tracked_files()
    assert 'docs/interfaces.md' in files and 'docs/errata.md' in files
    hits = []
    for name in files:
        path = Path(REPO_ROOT) / name
        if not path.is_file():
            continue  # deleted in the working tree
        data = path.read_bytes()
        for needle in FORBIDDEN:
            if needle.encode() in data:
                hits.append(f'{name}: {needle}')
    assert not hits, hits


def test_every_erratum_pointer_names_an_item_of_docs_errata():
    text = (Path(REPO_ROOT) / 'docs/errata.md').read_text()
    items = {int(m) for m in re.findall(r'^\| (\d+) \|', text, flags=re.M)}
    assert items == set(range(1, 14))
    cited = set()
    for name in _tracked_files():
        path = Path(REPO_ROOT) / name
        if path.suffix not in ('.py', '.md', '.yaml') or not path.is_file():
            continue
        for m in re.finditer(r'docs/errata\.md items? ([\d, and]+)', path.read_text()):
            cited |= {int(n) for n in re.findall(r'\d+', m.group(1))}
    assert cited and cited <= items


def test_docs_name_files_and_modules_that_exist():
    # After the layout moved (README "Layout"), every path or module the docs name
    # must still be there.
    import importlib.util

    missing = []
    for name in _tracked_files():
        if not (name.endswith('.md') or name.endswith('.yaml') or name.endswith('.py')):
            continue
        path = Path(REPO_ROOT) / name
        if not path.is_file():
            continue
        text = path.read_text()
        for m in re.finditer(r'(?<![\w/.])((?:motion_cueing|workspace_limits|test|bench)'
                             r'/[\w/]+\.(?:py|yaml|md))', text):
            if re.search('[A-Z]{3,}', m.group(1)):
                continue  # a placeholder such as scenarios/NAME.yaml
            if not (Path(REPO_ROOT) / m.group(1)).exists():
                missing.append(f'{name}: {m.group(1)}')
        for m in re.finditer(r'(?<![\w/.])((?:motion_cueing|workspace_limits)(?:\.\w+)+)', text):
            dotted = m.group(1)
            parts = dotted.split('.')
            # the longest importable prefix must leave at most one attribute name
            found = False
            for k in range(len(parts), 0, -1):
                try:
                    spec = importlib.util.find_spec('.'.join(parts[:k]))
                except (ImportError, ValueError):
                    spec = None
                if spec is not None:
                    found = len(parts) - k <= 2  # module.Class.method at most
                    break
            if not found:
                missing.append(f'{name}: {dotted}')
    assert not missing, missing


def test_every_docs_page_says_its_question_and_is_in_the_index():
    # One page per question: each opens (after its title) with the question it answers,
    # and docs/README.md lists every page; the README stays short and points there.
    docs = Path(REPO_ROOT) / 'docs'
    index = (docs / 'README.md').read_text()
    for page in sorted(docs.glob('*.md')):
        lines = [ln for ln in page.read_text().splitlines() if ln.strip()]
        assert lines[0].startswith('# ') and lines[1].startswith('This page answers: '), page
        if page.name != 'README.md':
            assert f']({page.name})' in index, f'{page.name} missing from docs/README.md'
    readme = (Path(REPO_ROOT) / 'README.md').read_text()
    # Short: the task table, a paragraph per wing (bridges, driver, view, MPC, cluster),
    # the layout and the key benchmarks; the rest lives in docs/ (it was 800 lines).
    assert len(readme.splitlines()) <= 300
    assert 'docs/errata.md' in readme and '## I want to ...' in readme


def test_the_readme_task_table_names_every_console_script_and_make_target():
    from conftest import console_scripts

    readme = (Path(REPO_ROOT) / 'README.md').read_text()
    table = readme.split('## I want to ...', 1)[1].split('\n## ', 1)[0]
    rows = [ln for ln in table.splitlines() if ln.startswith('| ')]
    commands = ' '.join(row.split(' | ')[1] for row in rows[1:])  # after the header
    phony = re.search(r'^\.PHONY:(.*)$', (Path(REPO_ROOT) / 'Makefile').read_text(), re.M)
    targets = phony.group(1).split()
    missing = [s for s in console_scripts() if f'`{s}' not in commands]
    missing += [t for t in targets if f'`make {t}`' not in commands]
    assert not missing, f'not in the README task table ("I want to ..."): {missing}'
