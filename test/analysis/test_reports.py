# SPDX-License-Identifier: Apache-2.0
"""The HTML page of a Markdown report (reports.html_report, python-markdown): a standalone
page whose structure is the report's — headings, a table with its header row, a list, bold and
code spans, an image by its relative path — read back with html.parser."""

from __future__ import annotations

from html_support import parse_page

from ballscrew_ros.analysis import reports

REPORT = """# Comparison report

Units: m/s²; offset removal `mean`; predicted ball passage **123.4 Hz** (model).

## Channels

| | source | RMS |
|---|---|---|
| measured | run.csv [acc] | 0.5 |
| sim | twin [a < b & c] | 0.4 |

- measured, Welch peaks: 100 Hz (0.1)
- sim, Welch peaks: none

## Figures

![spectra](spectra_overlay.png)
"""


def test_a_report_becomes_a_standalone_page() -> None:
    page = reports.html_report(REPORT, title="Comparison report")
    parsed = parse_page(page)
    assert parsed.doctype is not None and parsed.doctype.lower() == "doctype html"
    (title,) = parsed.all("title")
    assert title.text == "Comparison report" and title.parents == ("html", "head")
    assert parsed.all("meta")[0].attrs["charset"] == "utf-8"
    assert [h.text for h in parsed.all("h1") + parsed.all("h2")] == [
        "Comparison report",
        "Channels",
        "Figures",
    ]
    # the table: one header row of three cells, two body rows, the cell text escaped and back
    (table,) = parsed.all("table")
    assert "body" in table.parents
    assert [th.text for th in parsed.all("th")] == ["", "source", "RMS"]
    assert all("thead" in th.parents for th in parsed.all("th"))
    cells = [td.text for td in parsed.all("td")]
    assert cells == ["measured", "run.csv [acc]", "0.5", "sim", "twin [a < b & c]", "0.4"]
    assert "a &lt; b &amp; c" in page
    items = parsed.all("li")
    assert [li.text for li in items] == [
        "measured, Welch peaks: 100 Hz (0.1)",
        "sim, Welch peaks: none",
    ]
    assert all(li.parents[-1] == "ul" for li in items)
    # inline spans inside the paragraph
    (strong,) = parsed.all("strong")
    (code,) = parsed.all("code")
    assert strong.text == "123.4 Hz" and strong.parents[-1] == "p"
    assert code.text == "mean" and code.parents[-1] == "p"
    # the image by its path relative to the page, so the page moves with its PNGs
    (img,) = parsed.all("img")
    assert img.attrs == {"alt": "spectra", "src": "spectra_overlay.png"}
    assert "<style>" in page and "img{max-width:100%}" in page


def test_the_title_is_escaped() -> None:
    (title,) = parse_page(reports.html_report("# x\n", title="a <b>")).all("title")
    assert title.text == "a <b>"
