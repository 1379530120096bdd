# SPDX-License-Identifier: Apache-2.0
"""mkdocs hook (mkdocs.yml ``hooks:``): adds the generated reference pages (docs/gen/reference.py)
and the repository's CHANGELOG.md to the site at build time, so neither is a copy that drifts."""

from __future__ import annotations

import sys
from pathlib import Path

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files

sys.path.insert(0, str(Path(__file__).parent))
import reference  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def on_files(files: Files, config: MkDocsConfig) -> Files:
    for path, page in reference.PAGES.items():
        files.append(File.generated(config, path, content=page()))
    files.append(
        File.generated(
            config, "changelog.md", content=(ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
        )
    )
    return files
