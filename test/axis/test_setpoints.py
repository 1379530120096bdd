# SPDX-License-Identifier: Apache-2.0
"""The fine interpolator for joint_commands streams (axis/setpoints.py) on a synthetic clock:
a 100 Hz position-only ramp with 10–40 ms random gaps (as TopicBasedSystem sends it) gives a
set-point that never moves back and lags steadily; so does one whose samples a loaded machine
delivers late and in bunches, and it still ends on the last sample; an on-time stream is
followed exactly one interval plus the braking time behind, from a ramp's start after a hold
and at 1 kHz and rapid feed too; a stream that stops ends in a smooth stop on its last sample;
a stream that reverses reverses."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from late_streams import late_ramp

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
    # the playout delay behind (interval 25 ms + 2 × jitter + v/(2a)), within 60 ms of motion
    assert 0.010 * FEED < steady.mean() < 0.060 * FEED
    assert steady.max() - steady.min() < 0.060 * FEED


def test_late_and_bunched_samples_never_move_it_back_and_it_ends_on_the_last():
    """A loaded machine: the commander's samples (positions at their send times) arrive up to
    80 ms late, a late one together with the next; the ramp then holds its end position, as a
    controller at rest streams it. The set-point never moves back (before, an extrapolation
    past the ramp's end was stepped back at max_velocity once the hold samples came) and ends
    on the last sample."""
    for seed in range(20):
        arrivals, positions = late_ramp(seed, 60, 49, 0.5, FEED)
        t, x, v = run(arrivals, positions, arrivals[-1] + 0.5)
        assert np.all(np.diff(x) >= 0.0) and v.min() >= 0.0, seed
        assert x[-1] == pytest.approx(positions[-1], abs=1e-12), seed


def test_on_time_stream_is_followed_one_interval_and_the_braking_time_behind():
    """On time, the playout delay is the interval T plus v/(2a), the time in which the
    set-point brakes to a stop at the newest sample should the next one not come. A ramp that
    starts after the stream held still is followed so from its start, without a burst."""

    def ideal(t: np.ndarray) -> np.ndarray:  # at rest, then a ramp from 0.3 s
        return 0.5 + FEED * np.maximum(t - 0.3, 0.0)

    arrivals = np.arange(0.0, 1.2, 0.01)
    t, x, v = run(arrivals, ideal(arrivals), 1.1)
    delay = 0.01 + FEED / (2 * SETTINGS.deceleration)
    steady = t > 0.5
    assert np.allclose(x[steady], ideal(t[steady] - delay), atol=1e-9)
    starting = t > 0.35
    assert np.all(ideal(t[starting] - delay) - x[starting] < FEED * 0.003)
    assert v.max() <= 1.5 * FEED


def test_a_1_khz_stream_at_rapid_feed_is_followed_the_whole_playout_delay_behind():
    """As fast as the node's output (one sample a period) at 0.2 m/s: the buffer holds the 41 ms
    of samples the playout delay T + v/(2a) reaches back, and the set-point moves at the
    stream's speed."""
    feed = 0.2
    arrivals = np.arange(0.0, 1.0, PERIOD)
    t, x, v = run(arrivals, 0.5 + feed * arrivals, 1.0)
    steady = (t > 0.4) & (t < 0.9)
    delay = PERIOD + feed / (2 * SETTINGS.deceleration)
    assert np.allclose(x[steady], 0.5 + feed * (t[steady] - delay), atol=feed * 2e-4)
    assert np.allclose(v[steady], feed, rtol=1e-6)


def test_a_stream_that_stops_ends_in_a_smooth_stop_on_its_last_sample():
    arrivals = np.arange(0.0, 0.5, 0.01)
    positions = 0.5 + FEED * arrivals
    t, x, v = run(arrivals, positions, 1.0)
    after = t > arrivals[-1]
    assert np.all(np.diff(v[after]) <= 1e-12)  # the speed only falls
    # braked at no more than the deceleration (a discrete envelope: one period's rounding)
    assert -np.diff(v[after]).max() <= SETTINGS.deceleration * PERIOD * 1.1
    assert abs(v[-1]) < 1e-9 and np.all(np.diff(x) >= 0.0)  # at rest, never back
    assert x[-1] == pytest.approx(positions[-1], abs=1e-12)  # no overrun to step back from
    # the buffer bridged the missing samples at full speed for one interval T; then the
    # set-point braked over v/a to its stop
    stopped = t[np.flatnonzero(v > 1e-9)[-1]]
    assert stopped - arrivals[-1] == pytest.approx(0.01 + FEED / SETTINGS.deceleration, abs=0.004)


def test_a_stream_that_starts_behind_the_setpoint_moving_away_is_reached():
    """A commander that starts 50 mm below where the axis is, streaming upwards: the set-point
    goes down to the stream and follows it (before, the guard against reversals held it 33 mm
    short for good: it moved down while the samples moved up)."""
    arrivals = np.concatenate([[0.0], 0.01 * np.arange(1, 30)])
    positions = np.concatenate([[0.5], 0.45 + 0.0005 * np.arange(29)])
    t, x, _ = run(arrivals, positions, 2.0)
    assert x[-1] == pytest.approx(positions[-1], abs=1e-12)


def test_a_stream_that_reverses_reverses_the_setpoint():
    arrivals = np.arange(0.0, 1.0, 0.01)
    positions = 0.5 + FEED * np.minimum(arrivals, 1.0 - arrivals)  # up, then down
    t, x, v = run(arrivals, positions, 1.0)
    assert v.min() < -0.9 * FEED and v.max() > 0.9 * FEED
    assert x[-1] < x.max() - 0.01


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(
            st.floats(0.0, 0.12),  # gap to the sample before [s]: bunched to 12 stalled periods
            st.floats(-0.02, 0.02),  # its step [m]
        ),
        min_size=1,
        max_size=40,
    )
)
def test_any_stream_keeps_the_setpoint_among_its_samples_and_ends_on_the_last(samples):
    """Whatever the arrivals and positions (a hostile or broken commander): the set-point never
    leaves the range of the start and the samples received, never moves more than
    max_velocity a period, and, once the stream rests, comes to rest on its last sample."""
    gaps, steps = (np.array(v) for v in zip(*samples))
    arrivals = np.cumsum(gaps)
    positions = 0.5 + np.cumsum(steps)
    positions = np.concatenate([[0.5], positions])
    arrivals = np.concatenate([[0.0], arrivals])
    until = arrivals[-1] + 2.0  # at 2.5 m/s² and 0.25 m/s, 40 × 2 cm is reached by then
    t, x, v = run(arrivals, positions, until)
    received = np.searchsorted(arrivals, t - PERIOD + 1e-12, side="right")  # pushed so far
    low = np.minimum.accumulate(positions)[received - 1]
    high = np.maximum.accumulate(positions)[received - 1]
    assert np.all(x >= low - 1e-12) and np.all(x <= high + 1e-12)
    assert np.all(np.abs(v) <= SETTINGS.max_velocity * (1 + 1e-9))
    assert x[-1] == pytest.approx(positions[-1], abs=1e-9)
