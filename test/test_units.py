# SPDX-License-Identifier: Apache-2.0
"""The one mm/min ↔ m/s (and rpm → m/s) conversion, and that no module keeps its own copy."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ballscrew_ros.units import MM_PER_MIN, feed_from_mm_min, feed_from_rpm, feed_to_mm_min

ROOT = Path(__file__).resolve().parents[1]
#: what a private copy of the conversion looks like
COPY = re.compile(r"1e-3\s*/\s*60|60e3|6e4|60_?000\b|/\s*60\.0\s*\*\s*lead|lead\s*/\s*60")
#: copies still to be replaced by ballscrew_ros.units (files other branches are changing);
#: remove an entry when its copy goes — the test then keeps it gone
REMAINING: set[str] = set()


def test_feed_conversions():
    assert feed_from_mm_min(6000.0) == pytest.approx(0.1, rel=1e-15)
    assert feed_to_mm_min(feed_from_mm_min(250.0)) == pytest.approx(250.0, rel=1e-15)
    assert MM_PER_MIN * 60e3 == pytest.approx(1.0, rel=1e-15)
    # 600 rpm on a 16 mm lead: 9.6 m/min = 0.16 m/s (MODEL.md's operating point)
    assert feed_from_rpm(600.0, 16e-3) == pytest.approx(0.16, rel=1e-15)


def test_no_module_keeps_its_own_copy_of_the_conversion():
    found = set()
    for path in sorted((ROOT / "ballscrew_ros").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        code = "\n".join(line.split("#")[0] for line in path.read_text().splitlines())
        if rel != "ballscrew_ros/units.py" and COPY.search(code):
            found.add(rel)
    assert found <= REMAINING, f"use ballscrew_ros.units instead: {sorted(found - REMAINING)}"
    assert found == REMAINING, f"copies gone, drop them from REMAINING: {REMAINING - found}"
