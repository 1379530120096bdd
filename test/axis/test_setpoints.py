# SPDX-License-Identifier: Apache-2.0
"""The fine interpolator for joint_commands streams (axis/setpoints.py) on a synthetic clock:
a 100 Hz position-only ramp with 10–40 ms random gaps (as TopicBasedSystem sends it) gives a
set-point that never moves back and lags steadily; an on-time stream is followed exactly one
interval behind; a stream that stops ends in a smooth stop; a stream that reverses reverses."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.axis.setpoints import SetpointStream, StreamSettings

PERIOD = 1e-3  # the node's output period
FEED = 0.05  # m/s (3 m/min)
SETTINGS = StreamSettings(stop_after=3, deceleration=2.5, max_velocity=0.25)


def run(arrivals: np.ndarray, positions: np.ndarray, until: float) -> tuple[np.ndarray, ...]:
    """Set-point (t, x, v) every output period; sample k is pushed in the first period that
    starts at or after its arrival time."""
    stream = SetpointStream(SETTINGS, float(positions[0]), 0.0)
    k = 1
    ts, xs, vs = [], [], []
    for n in range(1, round(until / PERIOD) + 1):
        t = n * PERIOD
        while k < arrivals.size and arrivals[k] <= t - PERIOD + 1e-12:
            stream.push(t - PERIOD, float(positions[k]))
            k += 1
        sp = stream.sample(t)
        ts.append(t)
        xs.append(sp.position)
        vs.append(sp.velocity)
    return np.array(ts), np.array(xs), np.array(vs)


def test_ramp_with_random_gaps_never_moves_back_and_lags_steadily():
    rng = np.random.default_rng(20)
    arrivals = np.concatenate([[0.0], np.cumsum(rng.uniform(0.010, 0.040, 120))])
    positions = 0.5 + FEED * arrivals  # what the commander wants at each send time
    t, x, v = run(arrivals, positions, arrivals[-1])
    assert np.all(np.diff(x) >= 0.0) and np.all(v >= 0.0)  # never backwards
    lag = 0.5 + FEED * t - x
    steady = lag[t > 0.5]
    # about one mean interval (25 ms) behind, within one longest gap of the stream
    assert 0.010 * FEED < steady.mean() < 0.060 * FEED
    assert steady.max() - steady.min() < 0.060 * FEED


def test_on_time_stream_is_followed_one_interval_behind():
    arrivals = np.arange(0.0, 1.0, 0.01)
    t, x, _ = run(arrivals, 0.5 + FEED * arrivals, 0.9)
    steady = t > 0.2
    assert np.allclose(x[steady], 0.5 + FEED * (t[steady] - 0.01), atol=1e-12)


def test_a_stream_that_stops_ends_in_a_smooth_stop():
    arrivals = np.arange(0.0, 0.5, 0.01)
    positions = 0.5 + FEED * arrivals
    t, x, v = run(arrivals, positions, 1.0)
    after = t > arrivals[-1]
    assert np.all(np.diff(v[after]) <= 1e-12)  # the speed only falls
    assert v[-1] == 0.0 and np.all(np.diff(x) >= 0.0)
    # extrapolated for stop_after intervals, then braked at the deceleration
    overrun = x[-1] - positions[-1]
    expected = FEED * 3 * 0.01 + FEED**2 / (2 * SETTINGS.deceleration)
    assert overrun == pytest.approx(expected, rel=0.05)


def test_a_stream_that_reverses_reverses_the_setpoint():
    arrivals = np.arange(0.0, 1.0, 0.01)
    positions = 0.5 + FEED * np.minimum(arrivals, 1.0 - arrivals)  # up, then down
    t, x, v = run(arrivals, positions, 1.0)
    assert v.min() < -0.9 * FEED and v.max() > 0.9 * FEED
    assert x[-1] < x.max() - 0.01
