# SPDX-License-Identifier: Apache-2.0
"""A position stream as a loaded machine delivers it (test_setpoints.py on the fine
interpolator, test_driver_late_stream.py through the servo drive): a ramp sent with random
10–40 ms gaps, then its end position held every 10 ms, as a controller at rest streams it;
three samples in ten reach the receiver up to 80 ms late, together with those sent after them."""

from __future__ import annotations

import numpy as np


def late_ramp(
    seed: int, ramp: int, hold: int, start: float, feed: float
) -> tuple[np.ndarray, np.ndarray]:
    """(arrival times from 0 [s], positions [m]): ``ramp`` gaps of the ramp from ``start`` at
    ``feed`` [m/s], then ``hold`` samples of its end; sample ``ramp`` is the ramp's last."""
    rng = np.random.default_rng(seed)
    sent = np.concatenate([[0.0], np.cumsum(rng.uniform(0.010, 0.040, ramp))])
    end = sent[-1]
    sent = np.concatenate([sent, end + 0.01 * np.arange(1, hold + 1)])
    positions = start + feed * np.minimum(sent, end)
    late = rng.uniform(0.0, 0.08, sent.size) * (rng.random(sent.size) < 0.3)
    return np.maximum.accumulate(sent + late), positions
