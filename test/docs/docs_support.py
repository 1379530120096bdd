# SPDX-License-Identifier: Apache-2.0
"""What the docs tests read from the Markdown: fenced code blocks, with the reason a block is not
run (an HTML comment right above it: ``<!-- not run by the tutorial tests: REASON -->``)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
NOT_RUN = re.compile(r"<!--\s*not run by the tutorial tests:\s*(.*?)\s*-->\s*\Z", re.S)
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```\s*$", re.S | re.M)


@dataclass(frozen=True)
class Block:
    language: str
    text: str
    not_run: str  # why it is not run; empty = run


def code_blocks(page: Path) -> list[Block]:
    source = page.read_text(encoding="utf-8")
    out, end = [], 0
    for match in FENCE.finditer(source):
        before = source[end : match.start()]
        reason = NOT_RUN.search(before)
        out.append(Block(match.group(1), match.group(2), reason.group(1) if reason else ""))
        end = match.end()
    return out


def bash_script(page: Path) -> str:
    """The page's runnable bash blocks as one script, in their order."""
    return "\n".join(b.text for b in code_blocks(page) if b.language == "bash" and not b.not_run)
