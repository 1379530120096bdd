# SPDX-License-Identifier: Apache-2.0
"""The feed servo in model time: limits, stopping at the soft travel limits, timeout."""

from __future__ import annotations

import dataclasses

import pytest

from ballscrew_ros.servo import ProfileLimits, ServoLimits, feed_acceleration, travel_guard

LIMITS = ServoLimits(
    max_speed=0.5,
    max_acceleration=5.0,
    travel_min=0.1,
    travel_max=0.9,
    command_timeout=0.5,
    profile=ProfileLimits(velocity=0.25, acceleration=2.5, jerk=100.0),
)


def drive(commanded, position=0.5, velocity=0.0, period=1e-3, seconds=2.0, age=0.0):
    """Integrate the servo's decisions (exact for constant acceleration per period)."""
    trace = []
    for k in range(int(seconds / period)):
        d = feed_acceleration(
            LIMITS, commanded, age + k * period if age else 0.0, velocity, position, period
        )
        position += velocity * period + 0.5 * d.feed_acceleration * period**2
        velocity += d.feed_acceleration * period
        trace.append((position, velocity, d))
    return trace


def test_tracks_the_command_within_the_acceleration_limit():
    trace = drive(0.2, seconds=0.1)
    accels = [d.feed_acceleration for _, _, d in trace]
    assert max(accels) == pytest.approx(5.0) and trace[-1][1] == pytest.approx(0.2)


def test_speed_limit():
    trace = drive(2.0, seconds=0.3)
    assert trace[-1][1] == pytest.approx(0.5) and trace[-1][2].speed_limited


@pytest.mark.parametrize("speed", [0.5, -0.5, 0.05])
def test_stops_at_the_soft_limits_without_overshoot(speed):
    trace = drive(speed, seconds=0.5 / abs(speed) + 1.0)
    positions = [p for p, _, _ in trace]
    assert LIMITS.travel_min - 1e-9 <= min(positions) and max(positions) <= LIMITS.travel_max + 1e-9
    end = LIMITS.travel_max if speed > 0 else LIMITS.travel_min
    assert positions[-1] == pytest.approx(end, abs=2e-3)
    assert abs(trace[-1][1]) < 1e-9 and trace[-1][2].travel_limited


def test_timeout_ramps_to_zero():
    trace = drive(0.2, seconds=1.0, age=1e-9)
    assert trace[-1][2].timed_out and trace[-1][1] == pytest.approx(0.0, abs=1e-12)


def integrate(limits, accel_of, position, velocity, period=1e-3, seconds=2.0):
    """Positions and velocities under the accelerations ``accel_of(p, v)`` (exact per period)."""
    trace = []
    for _ in range(int(seconds / period)):
        a = accel_of(position, velocity)
        position += velocity * period + 0.5 * a * period**2
        velocity += a * period
        trace.append((position, velocity))
    return trace


@pytest.mark.parametrize("a_max", [5.0, 1e-6])
def test_d3_a_lowered_acceleration_limit_still_stops_inside_the_travel(a_max):
    # issue 16 D3: at 0.5 m/s near the end a limit of 1e-6 m/s² used to run the nut off the screw
    limits = dataclasses.replace(LIMITS, max_acceleration=a_max, command_timeout=0.0)
    trace = integrate(
        limits,
        lambda p, v: feed_acceleration(limits, 0.5, 0.0, v, p, 1e-3).feed_acceleration,
        position=0.80,
        velocity=0.5,
        seconds=3.0,
    )
    assert max(p for p, _ in trace) <= limits.travel_max + 1e-12
    assert abs(trace[-1][1]) < 1e-9 and trace[-1][0] == pytest.approx(0.9, abs=1e-6)


def test_cannot_stop_names_the_shortfall():
    limits = dataclasses.replace(LIMITS, max_acceleration=1e-6)
    assert "to stop" in limits.cannot_stop(0.8, 0.5)
    assert limits.cannot_stop(0.8, 0.0) == ""
    assert LIMITS.cannot_stop(0.8, 0.5) == ""


@pytest.mark.parametrize("accel", [100.0, -100.0, 0.0])
def test_travel_guard_holds_any_requested_acceleration(accel):
    # whatever a mode asks for, the guard keeps the nut inside [travel_min, travel_max]
    trace = integrate(
        LIMITS,
        lambda p, v: travel_guard(LIMITS, accel, v, p, 1e-3)[0],
        position=0.85,
        velocity=0.4,
        seconds=2.0,
    )
    positions = [p for p, _ in trace]
    assert LIMITS.travel_min - 1e-12 <= min(positions)
    assert max(positions) <= LIMITS.travel_max + 1e-12


def test_an_idle_axis_does_not_time_out():
    """Issue 22 item 7: a held command of 0 (never commanded, or told to stop) is no timeout:
    nothing to stop, nothing limited; a held motion command does time out."""
    idle = feed_acceleration(LIMITS, 0.0, 10.0, 0.0, 0.5, 1e-3)
    assert not idle.timed_out and idle.feed_acceleration == 0.0
    assert feed_acceleration(LIMITS, 0.1, 10.0, 0.0, 0.5, 1e-3).timed_out
