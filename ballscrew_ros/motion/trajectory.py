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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np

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


class TrajectoryPoints(Sequence[TrajectoryPoint]):
    """Points as arrays [s from the trajectory's start, m, m/s, m/s²]: ``velocity`` and
    ``acceleration`` None when no point gives them. What a joint_trajectory message decodes to
    (axis/trajectory_message.py) without a Python object per point, which at 10 000 points
    took the simulation thread ~100 ms; a sequence of :class:`TrajectoryPoint` as well."""

    def __init__(
        self,
        time: np.ndarray,
        position: np.ndarray,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        self.time = np.asarray(time, dtype=float)
        self.position = np.asarray(position, dtype=float)
        self.velocity = None if velocity is None else np.asarray(velocity, dtype=float)
        self.acceleration = None if acceleration is None else np.asarray(acceleration, dtype=float)

    @classmethod
    def of(cls, points: Sequence[TrajectoryPoint]) -> TrajectoryPoints:
        """``points`` as arrays (themselves if they are); CommandError for a velocity or an
        acceleration given on some points only."""
        if isinstance(points, TrajectoryPoints):
            return points
        given = {}
        for name in ("velocity", "acceleration"):
            mask = [getattr(p, name) is not None for p in points]
            if any(mask) and not all(mask):
                raise CommandError(
                    f"{name} given on some points only (points[{mask.index(False)}] "
                    "has none): give it on every point or on none"
                )
            given[name] = [getattr(p, name) for p in points] if any(mask) else None
        return cls(
            np.array([p.time for p in points], dtype=float),
            np.array([p.position for p in points], dtype=float),
            None if given["velocity"] is None else np.array(given["velocity"], dtype=float),
            None if given["acceleration"] is None else np.array(given["acceleration"], dtype=float),
        )

    def __len__(self) -> int:
        return len(self.time)

    @overload
    def __getitem__(self, k: int) -> TrajectoryPoint: ...

    @overload
    def __getitem__(self, k: slice) -> Sequence[TrajectoryPoint]: ...

    def __getitem__(self, k: int | slice) -> TrajectoryPoint | Sequence[TrajectoryPoint]:
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        v, a = self.velocity, self.acceleration
        return TrajectoryPoint(
            float(self.time[k]),
            float(self.position[k]),
            None if v is None else float(v[k]),
            None if a is None else float(a[k]),
        )

    def __eq__(self, other: object) -> bool:
        if other is self:  # the trajectory followed, set again with a new load (no copy)
            return True
        if not isinstance(other, TrajectoryPoints):  # a tuple of points is another trajectory
            return NotImplemented
        o = other
        return all(
            (x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
            for x, y in (
                (self.time, o.time),
                (self.position, o.position),
                (self.velocity, o.velocity),
                (self.acceleration, o.acceleration),
            )
        )

    def __hash__(self) -> int:
        return hash(
            tuple(
                None if x is None else x.tobytes()
                for x in (self.time, self.position, self.velocity, self.acceleration)
            )
        )


def _first(bad: np.ndarray) -> int:
    """The index of the first True of ``bad``, or its length."""
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.size else len(bad)


def check_points(points: Sequence[TrajectoryPoint], limits: ServoLimits) -> None:
    """CommandError naming the first point that is not finite, goes back in time, asks for a
    velocity or acceleration beyond the axis' envelope (limits.max_speed, max_acceleration: a
    spline between points within it that asks for more is clipped by the profile), or lies
    outside the soft travel limits, or fields given on some points only. Vectorized: the
    message names the first point that fails and, on it, the first of these checks."""
    if not len(points):
        raise CommandError("the trajectory has no points")
    pts = TrajectoryPoints.of(points)
    t, x = pts.time, pts.position
    given = {
        name: values
        for name, values in (
            ("time", t),
            ("position", x),
            ("velocity", pts.velocity),
            ("acceleration", pts.acceleration),
        )
        if values is not None
    }
    envelope = {
        "velocity": ("velocities", limits.max_speed, "limits.max_speed", "m/s"),
        "acceleration": (
            "accelerations",
            limits.max_acceleration,
            "limits.max_acceleration",
            "m/s^2",
        ),
    }
    # (check, its bad points), in the order they are judged on one point
    checks = [(("finite", name), ~np.isfinite(v)) for name, v in given.items()]
    checks.append((("time", ""), (t < 0.0) | (t <= np.concatenate(([-math.inf], t[:-1])))))
    checks += [
        (("envelope", name), np.abs(given[name]) > envelope[name][1])
        for name in envelope
        if name in given
    ]
    checks.append((("travel", ""), ~((limits.travel_min <= x) & (x <= limits.travel_max))))
    first = [(_first(bad), order) for order, (_, bad) in enumerate(checks)]
    k, order = min(first)  # the first point, on it the first check
    if k == len(pts):
        return
    (kind, name) = checks[order][0]
    if kind == "finite":
        raise CommandError(f"points[{k}].{name} = {float(given[name][k])!r} is not finite")
    if kind == "time":
        raise CommandError(
            f"points[{k}].time_from_start = {t[k]:g} s is not after "
            + (f"points[{k - 1}] ({t[k - 1]:g} s)" if k else "0")
        )
    if kind == "envelope":
        field, limit, key, unit = envelope[name]
        raise CommandError(
            f"points[{k}].{field} = {given[name][k]:g} {unit} exceeds {key} = {limit:g} {unit}"
        )
    raise CommandError(
        f"points[{k}].positions = {x[k]:.9g} m is outside the soft travel limits "
        f"[{limits.travel_min:.6f}, {limits.travel_max:.6f}] m"
    )


def _evaluate(c: list[float], tau: float) -> tuple[float, float, float]:
    """p(τ) = Σ c_k τ^k and its first two derivatives."""
    p = sum(ck * tau**k for k, ck in enumerate(c))
    v = sum(k * ck * tau ** (k - 1) for k, ck in enumerate(c) if k >= 1)
    a = sum(k * (k - 1) * ck * tau ** (k - 2) for k, ck in enumerate(c) if k >= 2)
    return p, v, a


def _coefficients(
    a: tuple[np.ndarray, np.ndarray, np.ndarray],
    b: tuple[np.ndarray, np.ndarray, np.ndarray],
    duration: np.ndarray,
    order: int,
) -> list[np.ndarray]:
    """Linear (order 1), cubic (3) or quintic (5) from states a = (p, v, acc) to b over T,
    per segment (arrays)."""
    (p0, v0, a0), (p1, v1, a1), T = a, b, duration
    if order == 1:
        return [p0, (p1 - p0) / T]
    if order == 3:
        return [
            p0,
            v0,
            (3 * (p1 - p0) - (2 * v0 + v1) * T) / T**2,
            (2 * (p0 - p1) + (v0 + v1) * T) / T**3,
        ]
    return [
        p0,
        v0,
        a0 / 2,
        (20 * (p1 - p0) - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3),
        (30 * (p0 - p1) + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4),
        (12 * (p1 - p0) - 6 * (v1 + v0) * T - (a0 - a1) * T**2) / (2 * T**5),
    ]


class Trajectory:
    """The spline through ``points`` starting at model time ``start`` from the state
    (position, velocity, acceleration); check the points first (:func:`check_points`)."""

    def __init__(
        self, points: Sequence[TrajectoryPoint], start: float, state: tuple[float, float, float]
    ) -> None:
        pts = TrajectoryPoints.of(points)
        self.points = pts
        self.start = start
        self.order = 5 if pts.acceleration is not None else 3 if pts.velocity is not None else 1
        n = len(pts)
        zeros = np.zeros(n)
        ends = (
            pts.position,
            zeros if pts.velocity is None else pts.velocity,
            zeros if pts.acceleration is None else pts.acceleration,
        )
        # segment k runs from point k-1 (the axis' state for the first) to point k; a first
        # point at time 0 has none (checked times rise strictly after it)
        begins = tuple(np.concatenate(([s], e[:-1])) for s, e in zip(state, ends))
        t_begin = np.concatenate(([0.0], pts.time[:-1]))
        keep = pts.time > t_begin
        coefficients = _coefficients(
            tuple(b[keep] for b in begins),  # type: ignore[arg-type]
            tuple(e[keep] for e in ends),  # type: ignore[arg-type]
            pts.time[keep] - t_begin[keep],
            self.order,
        )
        # one row per segment; sample() takes its row as plain floats (a list of every row
        # took ~5 ms at 10 000 points, on the simulation thread)
        self._coefficients = np.column_stack(coefficients)
        self._t0: list[float] = (start + t_begin[keep]).tolist()
        self._ends: list[float] = (start + pts.time[keep]).tolist()  # rising: bisected
        self._hold = float(pts.position[-1])
        self.end = start + float(pts.time[-1])  # model time of the last point [s]

    def sample(self, t: float) -> tuple[float, float, float]:
        """Set-point (position, velocity, acceleration) at model time t."""
        # the first segment ending at or after t: a bisection, as the node samples a long
        # trajectory (a part program's 100 s block has 10 000 points) every output period
        k = bisect_left(self._ends, t)
        if t >= self.end or k == len(self._ends):
            return self._hold, 0.0, 0.0
        t0 = self._t0[k]
        return _evaluate(self._coefficients[k].tolist(), min(max(t - t0, 0.0), self._ends[k] - t0))
