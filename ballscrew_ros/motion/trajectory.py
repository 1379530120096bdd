# SPDX-License-Identifier: Apache-2.0
"""Joint trajectories as ros2_control's JointTrajectoryController interpolates them.

Between two points the spline is linear when the points have positions only, cubic (Hermite)
with positions and velocities, quintic with accelerations too; the segment before the first
point starts at the axis' state when the trajectory is taken (its time 0 = then); after the last
point the position is held. A new trajectory replaces the old one.

The axis follows the spline through the ruckig profile (motion/profile.py), aimed each period at
the spline's state LOOKAHEAD ahead with that as its minimum duration: on a spline within the
limits that reproduces it (≈1 µm on cubic and quintic splines at 1 ms), and where the spline asks
for more than the limits (a velocity step of a linear one) the axis is clipped to them.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass

from ballscrew_ros.errors import CommandError
from ballscrew_ros.servo import ServoLimits

#: how far ahead on the spline the profile aims [s] (rounded to whole output periods)
LOOKAHEAD = 0.01


@dataclass(frozen=True)
class TrajectoryPoint:
    """A point at ``time`` [s from the trajectory's start]: position [m], optional velocity
    [m/s] and acceleration [m/s²] (None = not given)."""

    time: float
    position: float
    velocity: float | None = None
    acceleration: float | None = None


def check_points(points: tuple[TrajectoryPoint, ...], limits: ServoLimits) -> None:
    """CommandError naming the first point that is not finite, goes back in time, asks for a
    velocity or acceleration beyond the axis' envelope (limits.max_speed, max_acceleration: a
    spline between points within it that asks for more is clipped by the profile), or lies
    outside the soft travel limits, or fields given on some points only."""
    if not points:
        raise CommandError("the trajectory has no points")
    last = -math.inf
    for k, p in enumerate(points):
        for name in ("time", "position", "velocity", "acceleration"):
            value = getattr(p, name)
            if value is not None and not math.isfinite(value):
                raise CommandError(f"points[{k}].{name} = {value!r} is not finite")
        if p.time < 0.0 or p.time <= last:
            raise CommandError(
                f"points[{k}].time_from_start = {p.time:g} s is not after "
                + (f"points[{k - 1}] ({last:g} s)" if k else "0")
            )
        last = p.time
        for name, value, limit, key, unit in (
            ("velocities", p.velocity, limits.max_speed, "limits.max_speed", "m/s"),
            (
                "accelerations",
                p.acceleration,
                limits.max_acceleration,
                "limits.max_acceleration",
                "m/s^2",
            ),
        ):
            if value is not None and abs(value) > limit:
                raise CommandError(
                    f"points[{k}].{name} = {value:g} {unit} exceeds {key} = {limit:g} {unit}"
                )
        if not limits.travel_min <= p.position <= limits.travel_max:
            raise CommandError(
                f"points[{k}].positions = {p.position:.9g} m is outside the soft "
                f"travel limits [{limits.travel_min:.6f}, "
                f"{limits.travel_max:.6f}] m"
            )
    for name in ("velocity", "acceleration"):
        given = [getattr(p, name) is not None for p in points]
        if any(given) and not all(given):
            raise CommandError(
                f"{name} given on some points only (points[{given.index(False)}] "
                "has none): give it on every point or on none"
            )


@dataclass(frozen=True)
class _Segment:
    """p(τ) = Σ c_k τ^k on [t0, t1] (τ = t − t0)."""

    t0: float
    t1: float
    coefficients: tuple[float, ...]

    def sample(self, t: float) -> tuple[float, float, float]:
        tau = min(max(t - self.t0, 0.0), self.t1 - self.t0)
        c = self.coefficients
        p = sum(ck * tau**k for k, ck in enumerate(c))
        v = sum(k * ck * tau ** (k - 1) for k, ck in enumerate(c) if k >= 1)
        a = sum(k * (k - 1) * ck * tau ** (k - 2) for k, ck in enumerate(c) if k >= 2)
        return p, v, a


def _coefficients(
    a: tuple[float, float, float], b: tuple[float, float, float], duration: float, order: int
) -> tuple[float, ...]:
    """Linear (order 1), cubic (3) or quintic (5) from state a = (p, v, acc) to b over T."""
    (p0, v0, a0), (p1, v1, a1), T = a, b, duration
    if order == 1:
        return p0, (p1 - p0) / T
    if order == 3:
        return (
            p0,
            v0,
            (3 * (p1 - p0) - (2 * v0 + v1) * T) / T**2,
            (2 * (p0 - p1) + (v0 + v1) * T) / T**3,
        )
    return (
        p0,
        v0,
        a0 / 2,
        (20 * (p1 - p0) - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3),
        (30 * (p0 - p1) + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4),
        (12 * (p1 - p0) - 6 * (v1 + v0) * T - (a0 - a1) * T**2) / (2 * T**5),
    )


class Trajectory:
    """The spline through ``points`` starting at model time ``start`` from the state
    (position, velocity, acceleration); check the points first (:func:`check_points`)."""

    def __init__(
        self, points: tuple[TrajectoryPoint, ...], start: float, state: tuple[float, float, float]
    ) -> None:
        self.points = points
        self.start = start
        order = (
            5 if points[0].acceleration is not None else 3 if points[0].velocity is not None else 1
        )
        self.order = order
        segments = []
        t, prev = 0.0, state
        for p in points:
            now = (p.position, p.velocity or 0.0, p.acceleration or 0.0)
            if p.time > t:
                segments.append(
                    _Segment(start + t, start + p.time, _coefficients(prev, now, p.time - t, order))
                )
            t, prev = p.time, now
        self._segments = segments
        self._ends = [seg.t1 for seg in segments]  # rising: sample() bisects them
        self._hold = points[-1].position

    @property
    def end(self) -> float:
        """Model time of the last point [s]."""
        return self.start + self.points[-1].time

    def sample(self, t: float) -> tuple[float, float, float]:
        """Set-point (position, velocity, acceleration) at model time t."""
        # the first segment ending at or after t: a bisection, as the node samples a long
        # trajectory (a part program's 100 s block has 10 000 points) every output period
        k = bisect_left(self._ends, t)
        if t >= self.end or k == len(self._segments):
            return self._hold, 0.0, 0.0
        return self._segments[k].sample(t)
