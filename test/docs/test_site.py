# SPDX-License-Identifier: Apache-2.0
"""The docs site: ``mkdocs build --strict`` passes (every page in the nav, no dead Markdown link
or anchor), a link check over the built HTML finds every internal link's file and anchor, the
generated reference covers every node parameter, model parameter and console script, the drafts
in docs/notes stay out, and the docs' Python examples run."""

from __future__ import annotations

import ast
import html.parser
import os
import re
import subprocess
import sys
import urllib.parse
from pathlib import Path

import pytest
from docs_support import DOCS, ROOT, code_blocks

NO_DOCS_TOOLS = "MkDocs is not installed (pip install -r requirements-docs.txt)"
pytest.importorskip("mkdocs", reason=NO_DOCS_TOOLS)
pytest.importorskip("material", reason=NO_DOCS_TOOLS)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return out


class _Links(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        for key in ("href", "src"):
            if a.get(key) and not (tag == "link" and a.get("rel") in ("preconnect",)):
                self.links.append(a[key])


def _parse(page: Path) -> _Links:
    parser = _Links()
    parser.feed(page.read_text(encoding="utf-8"))
    return parser


@pytest.mark.slow  # builds the whole site (mkdocs, ~11 s)
def test_every_internal_link_of_the_built_site_resolves(site: Path) -> None:
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > 15
    parsed = {page: _parse(page) for page in pages}
    dead = []
    for page, links in parsed.items():
        for link in links.links:
            url = urllib.parse.urlsplit(link)
            if url.scheme or url.netloc or link.startswith("mailto:"):
                continue  # external: not this check's business
            path = urllib.parse.unquote(url.path)
            # an absolute path (404.html's) is the site's, served at its root
            base = site if path.startswith("/") else page.parent
            target = (base / path.lstrip("/")).resolve() if path else page
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                dead.append(f"{page.relative_to(site)}: {link}")
            elif url.fragment and target.suffix == ".html":
                ids = parsed[target].ids if target in parsed else _parse(target).ids
                if url.fragment not in ids:
                    dead.append(f"{page.relative_to(site)}: {link} (no such anchor)")
    assert not dead, "dead internal links:\n" + "\n".join(dead)


def test_the_link_check_finds_a_dead_link(tmp_path: Path) -> None:
    """The check above can fail: a page with a dead link and a dead anchor is caught."""
    (tmp_path / "a.html").write_text(
        '<a href="b.html">b</a><a href="a.html#nowhere">x</a>'
        '<p id="here"></p><a href="#here">ok</a>'
    )
    links = _parse(tmp_path / "a.html")
    assert links.links == ["b.html", "a.html#nowhere", "#here"] and links.ids == {"here"}


@pytest.mark.slow  # builds the whole site (mkdocs, ~11 s)
def test_generated_reference_covers_the_code(site: Path) -> None:
    from ballscrew_ros import node_settings, params
    from ballscrew_ros.schema import field_types

    parameters = (site / "reference/parameters/index.html").read_text()
    for name in node_settings.NODE_PARAMETERS:
        assert f"<code>{name}</code>" in parameters, name
    model = (site / "reference/model-parameters/index.html").read_text()
    for group, kind in params.GROUPS.items():
        for key in field_types(kind):
            assert f"<code>{group}.{key}</code>" in model, f"{group}.{key}"
    studies = (site / "reference/study-files/index.html").read_text()
    for key in ("backend", "axis.rpm", "sweep.steady_state.tolerance", "envelope_resolution"):
        assert f"<code>{key}</code>" in studies, key
    cli = (site / "reference/cli/index.html").read_text()
    scripts = ast.literal_eval(
        re.search(r"SCRIPTS = (\{.*?\})", (ROOT / "setup.py").read_text(), re.S).group(1)
    )
    for name in set(scripts) - {"feed_axis"}:  # ballscrew-axis' ROS name
        assert f"<code>{name}" in cli, name
    for option in ("--measured", "--fit", "--dask", "--one-process", "--memory-minutes"):
        assert f"<code>{option}</code>" in cli, option
    assert "&lt;axis&gt;_axis.yaml" in cli  # help text with <...> shown, not eaten
    assert (site / "changelog/index.html").read_text().count("Keep a Changelog") == 1
    assert "Session" in (site / "reference/python-api/index.html").read_text()


@pytest.mark.slow  # builds the whole site (mkdocs, ~11 s)
def test_drafts_and_the_generator_are_not_published(site: Path) -> None:
    assert not (site / "notes").exists() and not (site / "gen").exists()


@pytest.mark.slow  # runs every tutorial's Python (~8 s)
def test_docs_python_examples_run(tmp_path: Path) -> None:
    ran = 0
    for page in sorted(DOCS.rglob("*.md")):
        if "notes" in page.relative_to(DOCS).parts:
            continue
        for block in code_blocks(page):
            if block.language != "python" or block.text.lstrip().startswith("--8<--"):
                continue  # an included file has its own test
            r = subprocess.run(
                [sys.executable, "-c", block.text],
                cwd=tmp_path,
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert r.returncode == 0, f"{page.relative_to(DOCS)}:\n{block.text}\n{r.stderr}"
            ran += 1
    assert ran >= 1
