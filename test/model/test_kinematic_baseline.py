# SPDX-License-Identifier: Apache-2.0
"""drive.model = kinematic (the default) reproduces main's numbers from before the drive model
(issue 20): static solutions, 30 ms of dynamics with both backends and a ruckig move, each to
1e-9 of its largest magnitude."""

from __future__ import annotations

import json

import numpy as np
import pytest
from kinematic_figures import BASELINE, figures

REL = 1e-9


@pytest.fixture(scope="module")
def now() -> dict[str, list[float]]:
    return figures()


@pytest.mark.slow  # the module's runs take ~7 s (the full suite keeps the 1e-9 check)
@pytest.mark.parametrize("name", sorted(json.loads(BASELINE.read_text())))
def test_kinematic_mode_reproduces_main(now, name):
    before = np.array(json.loads(BASELINE.read_text())[name])
    after = np.array(now[name])
    assert after.shape == before.shape
    scale = float(np.abs(before).max())
    assert scale > 0.0
    assert float(np.abs(after - before).max()) <= REL * scale, name
