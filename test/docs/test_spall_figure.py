# SPDX-License-Identifier: Apache-2.0
"""examples/spall_envelopes.py, the imperfections guide's figure: it runs, writes a PNG and
finds each spall's strongest envelope line at its characteristic frequency (1 %)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "spall_envelopes.py"


@pytest.mark.slow
def test_spall_figure_shows_each_line(tmp_path: Path) -> None:
    out = tmp_path / "spalls.png"
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    found = re.findall(r"strongest envelope line (\S+) Hz, \w+ (\S+) Hz", r.stdout)
    assert len(found) == 3, r.stdout
    for got, expected in found:
        assert float(got) == pytest.approx(float(expected), rel=0.01)
