# SPDX-License-Identifier: Apache-2.0
"""The feed motion reconstructed from a measured run (analysis/motion.py): a log that starts and
ends at a constant feed gives that feed from its first to its last sample."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.analysis import motion


@pytest.mark.parametrize("rate", [1000.0, 10_000.0])
def test_constant_feed_from_the_first_sample(rate: float) -> None:
    t = 3.7 + np.arange(int(0.5 * rate)) / rate  # a log's clock, 0.5 s at 0.4 m/s
    m = motion.from_position(t, 0.123 + 0.4 * (t - t[0]))
    assert np.abs(m.velocity - 0.4).max() < 1e-6 * 0.4
    assert np.abs(m.acceleration).max() < 1e-3
    again = motion.from_velocity(t, np.full(t.size, 0.4))
    assert np.abs(again.velocity - 0.4).max() < 1e-9


def test_a_feed_change_is_kept_and_its_edges_are_smooth() -> None:
    """0.04 → 0.08 m/s in 40 ms (as a CNC ramps): the reconstruction follows it within 1 %, and
    the constant stretches at both ends stay constant."""
    rate = 2000.0
    t = np.arange(int(1.0 * rate)) / rate
    ramp = np.clip((t - 0.5) / 0.04, 0.0, 1.0)
    v = 0.04 + 0.04 * 0.5 * (1 - np.cos(np.pi * ramp))
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / rate)])
    m = motion.from_position(t, x)
    assert np.abs(m.velocity - v).max() < 0.01 * 0.08
    ends = (t < 0.3) | (t > 0.8)
    assert np.abs(m.velocity[ends] - v[ends]).max() < 1e-5
