"""The documentation: the README stays a first-hour page, docs/parameters.md is what the
schema says now, and no page links outside the repository or cites tracker issues."""

from __future__ import annotations

import re
from pathlib import Path

from oossim_ros.tools import param_table

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
PAGES = [README] + sorted((ROOT / 'docs').glob('*.md'))
README_MAX_LINES = 250
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)\)')
TRACKER = re.compile(r'\bissues?\s+#?\d', re.IGNORECASE)
UNSHIPPED = re.compile(r"\bDESIGN(\.md|'s| §)")      # the design notes outside the repository


def test_readme_is_at_most_250_lines():
    n = len(README.read_text().splitlines())
    assert n <= README_MAX_LINES, f'README.md has {n} lines (at most {README_MAX_LINES})'


def test_parameters_page_is_the_generated_one():
    page = (ROOT / 'docs/parameters.md').read_text()
    assert page == param_table.render(), (
        'docs/parameters.md differs from the schema: regenerate it with '
        f'`{param_table.COMMAND}`')


def test_parameters_page_names_every_parameter():
    from oossim_ros.config.schema import GRAPH, NODE_PARAMETERS
    page = param_table.render()
    assert page.splitlines()[0] == param_table.HEADER
    for spec in GRAPH + [s for specs in NODE_PARAMETERS.values() for s in specs]:
        assert f'| `{spec.name}` |' in page, spec.name
    for node in NODE_PARAMETERS:
        assert f'\n## {node}\n' in page, node


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r'[`*_]', '', heading.strip().lower())
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def _anchors(page: Path) -> set[str]:
    text = re.sub(r'```.*?```', '', page.read_text(), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r'^#{1,6}\s+(.+?)\s*$', text, re.M)}


def _links(page: Path) -> list[str]:
    text = re.sub(r'```.*?```', '', page.read_text(), flags=re.S)
    return [m.group(1) for m in LINK.finditer(text)]


def test_no_link_outside_the_repository_or_to_tracker_issues():
    for page in PAGES:
        text = page.read_text()
        rel = page.relative_to(ROOT)
        assert '../shared' not in text, f'{rel} names ../shared (not shipped)'
        hit = TRACKER.search(text)
        assert hit is None, f'{rel} cites a tracker issue: {hit.group(0)!r}'
        hit = UNSHIPPED.search(text)
        assert hit is None, f'{rel} cites design notes that are not shipped: {hit.group(0)!r}'


def test_every_relative_link_resolves_inside_the_repository():
    for page in PAGES:
        rel = page.relative_to(ROOT)
        for target in _links(page):
            if re.match(r'[a-z][a-z0-9+.-]*:', target):      # http:, https:, mailto:
                continue
            path, _, anchor = target.partition('#')
            dest = (page.parent / path).resolve() if path else page
            assert dest.is_relative_to(ROOT), f'{rel}: {target} leaves the repository'
            assert dest.exists(), f'{rel}: {target} does not exist'
            if anchor and dest.suffix == '.md':
                assert anchor in _anchors(dest), f'{rel}: {target}: no heading #{anchor}'


def test_readme_links_the_docs_pages():
    links = {t.partition('#')[0] for t in _links(README)}
    for name in ('design', 'parameters', 'results', 'analysis', 'physics', 'servicer',
                 'display', 'telepresence'):
        assert f'docs/{name}.md' in links, name
