"""The feed servo of the virtual axis: speed and acceleration limits, soft travel limits and the
command timeout, in model time (so a replay reproduces a live run). Pure; no ROS."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ServoLimits:
    """Limits of the feed servo (SI): speed [m/s], acceleration [m/s²], travel of the nut centre
    [m from the fixed end], command timeout [s of model time, 0 = off]."""

    max_speed: float = 0.5
    max_acceleration: float = 5.0
    travel_min: float = 0.1
    travel_max: float = 0.9
    command_timeout: float = 0.0


@dataclass(frozen=True)
class ServoDecision:
    """The feed acceleration to hold over the next output period, and why it was limited."""

    feed_acceleration: float
    target: float
    speed_limited: bool
    travel_limited: bool
    timed_out: bool


def feed_acceleration(limits: ServoLimits, commanded: float, command_age: float,
                      velocity: float, position: float, period: float) -> ServoDecision:
    """Acceleration-limited tracking of the commanded feed velocity over one period.

    The target is clipped to the speed limit and to the speed from which the axis can still stop
    before a soft travel limit, v = √(2 a_max d) with d the distance left after this period's
    travel; with no fresh command (age > timeout) it is 0.
    """
    timed_out = limits.command_timeout > 0.0 and command_age > limits.command_timeout
    target = 0.0 if timed_out else commanded
    speed_limited = abs(target) > limits.max_speed
    target = max(-limits.max_speed, min(limits.max_speed, target))
    a_max = limits.max_acceleration
    # the largest speed from which a stop at a_max still ends before the limit, v = √(2 a d),
    # with d less what this period travels (the decision holds for a whole period)
    room_up = limits.travel_max - position - max(velocity, 0.0) * period
    room_down = position - limits.travel_min - max(-velocity, 0.0) * period
    v_up = math.sqrt(2.0 * a_max * max(room_up, 0.0))
    v_down = math.sqrt(2.0 * a_max * max(room_down, 0.0))
    travel_limited = target > v_up or target < -v_down
    target = max(-v_down, min(v_up, target))
    accel = max(-a_max, min(a_max, (target - velocity) / period))
    return ServoDecision(accel, target, speed_limited, travel_limited, timed_out)
