# SPDX-License-Identifier: Apache-2.0
"""The README stays short, links only to files that exist, shows examples/drive_axis.py as it
is, and, like every user page of the docs, names no defect ids (those are the changelog's)."""

from __future__ import annotations

import re
import urllib.parse

from docs_support import DOCS, ROOT

README_MAX_LINES = 200
#: the reliability review's and the stress suite's defect ids, and what only a history says
DEV_LOG = re.compile(
    r"\[(?:D\d+|S\d+)\b|\b(?:D1[0-3]|D[1-9]|S[12])\b(?= fixed|\]|,)|pre-fix|"
    r"issue[- ]1\d\b|py-spy"
)


def test_readme_shows_the_drive_example_as_it_is() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    shown = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    script = (ROOT / "examples" / "drive_axis.py").read_text(encoding="utf-8")
    assert script.endswith("\n" + shown), "README's script differs from examples/drive_axis.py"


def test_readme_is_short_and_links_resolve() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= README_MAX_LINES
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", readme):
        if not urllib.parse.urlsplit(target).scheme:
            assert (ROOT / target).exists(), f"README links to {target}, which does not exist"
    assert "docs/images/demo_run.png" in readme


def test_user_docs_name_no_defect_ids() -> None:
    pages = [
        ROOT / "README.md",
        *(p for p in DOCS.rglob("*.md") if "notes" not in p.relative_to(DOCS).parts),
    ]
    for page in pages:
        for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
            assert not DEV_LOG.search(line), f"{page.relative_to(ROOT)}:{number}: {line}"
    assert DEV_LOG.search("| soak | … | ≤ 0.05: ok [D13 fixed] |")  # the check can fail


def test_readme_and_the_ros2_control_tutorial_show_one_hardware_description() -> None:
    def xml(path):
        return re.search(r"```xml\n(.*?)```", path.read_text(encoding="utf-8"), re.S).group(1)

    assert xml(ROOT / "README.md") == xml(DOCS / "tutorials" / "ros2-control.md")
