# SPDX-License-Identifier: Apache-2.0
"""An HTML page read back with the standard library's parser: its elements in document order
(tag, attributes, the element's own text, the tags it sits in), for tests of the HTML reports."""

from __future__ import annotations

from dataclasses import dataclass
from html.parser import HTMLParser

#: elements that have no end tag
VOID = {"meta", "img", "br", "hr", "link", "input"}


@dataclass
class Element:
    tag: str
    attrs: dict[str, str | None]
    parents: tuple[str, ...]  # the enclosing tags, outermost first
    text: str = ""


class Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.elements: list[Element] = []
        self.doctype: str | None = None
        self.open: list[Element] = []  # the elements not closed yet, outermost first

    def handle_decl(self, decl: str) -> None:
        self.doctype = decl

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        el = Element(tag, dict(attrs), tuple(e.tag for e in self.open))
        self.elements.append(el)
        if tag not in VOID:
            self.open.append(el)

    def handle_endtag(self, tag: str) -> None:
        assert self.open and self.open[-1].tag == tag, f"</{tag}> closes {self.open[-1:]}"
        self.open.pop()

    def handle_data(self, data: str) -> None:
        for el in self.open:
            el.text += data

    def all(self, tag: str) -> list[Element]:
        return [e for e in self.elements if e.tag == tag]


def parse_page(page: str) -> Page:
    """The page's elements; fails on an element closed out of order or left open."""
    parsed = Page()
    parsed.feed(page)
    parsed.close()
    assert not parsed.open, f"left open: {[e.tag for e in parsed.open]}"
    return parsed
