# SPDX-License-Identifier: Apache-2.0
"""The feed servo of the virtual axis: speed and acceleration limits, soft travel limits and the
command timeout, in model time (so a replay reproduces a live run). Pure; no ROS.

Every mode (velocity, position, trajectory) ends in one feed acceleration held over the next
output period; :func:`travel_guard` then bounds it so the axis can always stop inside the soft
travel limits, whatever the limits in force (a limit too small to stop in the remaining travel
gives way to the deceleration that stops exactly at the limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ProfileLimits:
    """Limits of planned motion (position commands, trajectories, part programs) [m/s, m/s²,
    m/s³]: the node's servo.max_velocity, servo.max_acceleration, servo.max_jerk (their
    defaults: node_settings.default_profile, from config/feed_axis.yaml)."""

    velocity: float
    acceleration: float
    jerk: float

    def within(self, max_speed: float, max_acceleration: float) -> ProfileLimits:
        """These limits capped at the axis' envelope (limits.max_speed, limits.max_acceleration),
        as the node applies them: planned motion never asks more than the velocity mode may."""
        return ProfileLimits(
            min(self.velocity, max_speed), min(self.acceleration, max_acceleration), self.jerk
        )


@dataclass(frozen=True)
class ServoLimits:
    """Limits of the feed servo (SI): speed [m/s] and acceleration [m/s²] of the velocity mode
    and the axis' envelope (the travel guard brakes at max_acceleration), travel of the nut
    centre [m from the fixed end], command timeout [s of model time, 0 = off], and the limits
    of planned motion. No defaults: session.default_limits gives the node's (config/feed_axis.yaml)
    with the travel of a parameter set."""

    max_speed: float
    max_acceleration: float
    travel_min: float
    travel_max: float
    command_timeout: float
    profile: ProfileLimits

    def stopping_distance(self, velocity: float) -> float:
        """Distance to stop from ``velocity`` braking at max_acceleration, v²/(2a) [m]."""
        return velocity * velocity / (2.0 * self.max_acceleration)

    def cannot_stop(self, position: float, velocity: float) -> str:
        """Why the axis at (position, velocity) cannot stop inside the travel at these limits,
        or '' when it can."""
        room = self.travel_max - position if velocity > 0 else position - self.travel_min
        need = self.stopping_distance(velocity)
        if velocity != 0.0 and need > room:
            return (
                f"at {velocity:g} m/s the axis needs {need:.4g} m to stop at "
                f"max_acceleration = {self.max_acceleration:g} m/s^2 but has {room:.4g} m "
                "of travel left"
            )
        return ""


@dataclass(frozen=True)
class ServoDecision:
    """The feed acceleration to hold over the next output period, and why it was limited."""

    feed_acceleration: float
    target: float
    speed_limited: bool
    travel_limited: bool
    timed_out: bool


def _largest_acceleration(room: float, velocity: float, brake: float, period: float) -> float:
    """The largest a such that after one period at a the axis can still stop within ``room``
    ahead (motion toward the limit is positive), braking at ``brake`` in whole periods. The
    stopping distance d(u) = u²/(2b) + uT/2 bounds that of braking at b per period and ending
    with a partial one, and p + d(v) ≤ limit then holds every period: the root of
    vT + aT²/2 + d(v + aT) = room (constant acceleration per period)."""
    reach = room - 0.5 * velocity * period  # room left if the period ends at rest
    if reach <= 0.0:
        # even stopping within this period reaches the limit: stop now (the least overshoot),
        # and at rest at the limit do not accelerate toward it
        return -velocity / period if velocity > 0.0 else 0.0
    # u = v + aT solves u²/(2b) + uT − reach = 0
    u = brake * (-period + math.sqrt(period**2 + 2.0 * reach / brake))
    return (u - velocity) / period


def travel_guard(
    limits: ServoLimits, acceleration: float, velocity: float, position: float, period: float
) -> tuple[float, bool]:
    """``acceleration`` bounded so the axis can still stop inside the soft travel limits after
    this period; and whether it was lowered. The braking deceleration is max_acceleration, or,
    when that cannot stop in the travel left (a limit lowered while moving), the constant
    deceleration that stops exactly at the limit."""

    def brake(room: float, speed: float) -> float:
        free = room - 0.5 * speed * period
        if speed <= 0.0 or free <= 0.0:
            return limits.max_acceleration
        return max(limits.max_acceleration, speed * speed / (2.0 * free))

    room_up = limits.travel_max - position
    room_down = position - limits.travel_min
    a_hi = _largest_acceleration(room_up, velocity, brake(room_up, velocity), period)
    a_lo = -_largest_acceleration(room_down, -velocity, brake(room_down, -velocity), period)
    bounded = min(a_hi, max(a_lo, acceleration))
    return bounded, bounded != acceleration


def feed_acceleration(
    limits: ServoLimits,
    commanded: float,
    command_age: float,
    velocity: float,
    position: float,
    period: float,
) -> ServoDecision:
    """Acceleration-limited tracking of the commanded feed velocity over one period (velocity
    mode), bounded by :func:`travel_guard`; with no fresh command (age > timeout) the target
    is 0. A held command of 0 (an idle axis, or one never commanded) does not time out: there
    is no motion to stop, so nothing is limited."""
    timed_out = (
        limits.command_timeout > 0.0 and command_age > limits.command_timeout and commanded != 0.0
    )
    target = 0.0 if timed_out else commanded
    speed_limited = abs(target) > limits.max_speed
    target = max(-limits.max_speed, min(limits.max_speed, target))
    a_max = limits.max_acceleration
    accel = max(-a_max, min(a_max, (target - velocity) / period))
    accel, travel_limited = travel_guard(limits, accel, velocity, position, period)
    return ServoDecision(accel, target, speed_limited, travel_limited, timed_out)
