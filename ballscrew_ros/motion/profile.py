# SPDX-License-Identifier: Apache-2.0
"""Jerk-, acceleration- and velocity-limited motion to a position target with ruckig (the online
trajectory generator MoveIt 2 and industrial controllers use), one output period at a time.

The model holds one feed acceleration per output period (solvers/newmark.py integrates it
exactly), so each period the profile is replanned from the axis' actual position and velocity
and the profile's own acceleration (the held one is its mean over the period, which lags by up
to j_max·T/2: replanning from it would realise half the jerk and overshoot), and the axis takes
ruckig's velocity at the end of the period with the constant acceleration that reaches it,
a = (v₁ − v₀)/T. That mean of a jerk-limited acceleration changes by at most j_max·T from one
period to the next, so the published feed acceleration respects the jerk limit too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError, Trajectory

from ballscrew_ros.servo import ProfileLimits


@dataclass(frozen=True)
class ProfileStep:
    """One period of the profile: the feed acceleration to hold, the set-point (ruckig's
    position at the end of the period) and whether the target is reached."""

    acceleration: float
    setpoint: float
    finished: bool


class PositionProfile:
    """Ruckig for one degree of freedom at the output period ``period`` [s]."""

    def __init__(self, period: float) -> None:
        self.period = period
        self._otg = Ruckig(1, period)
        self._in = InputParameter(1)
        self._out = OutputParameter(1)
        #: the profile's acceleration at the end of the last period [m/s²]; set it to the held
        #: acceleration when the profile takes over from another mode
        self.acceleration = 0.0

    def step(
        self,
        limits: ProfileLimits,
        position: float,
        velocity: float,
        target: float,
        target_velocity: float = 0.0,
        target_acceleration: float = 0.0,
        duration: float | None = None,
    ) -> ProfileStep:
        """The next period from the state (position [m], velocity [m/s]) toward ``target`` [m],
        reached at ``target_velocity`` and ``target_acceleration`` (clipped to the limits).
        A state outside the limits (a limit lowered while moving) is brought back inside by
        ruckig's brake pre-trajectory. ValueError if ruckig finds no profile."""
        if not math.isfinite(target):
            raise ValueError(f"target position {target!r} m is not finite")
        i = self._in
        i.current_position = [position]
        i.current_velocity = [velocity]
        i.current_acceleration = [self.acceleration]
        i.target_position = [target]
        v_f, a_f = reachable_target(limits, target_velocity, target_acceleration)
        i.target_velocity = [v_f]
        i.target_acceleration = [a_f]
        i.max_velocity = [limits.velocity]
        i.max_acceleration = [limits.acceleration]
        i.max_jerk = [limits.jerk]
        i.minimum_duration = duration
        try:
            result = self._otg.update(i, self._out)
        except RuckigError:  # an input ruckig refuses (a target state rounded at a limit)
            result = Result.ErrorInvalidInput
        if result not in (Result.Working, Result.Finished) and (v_f or a_f or duration):
            # the state aimed at cannot be reached: aim at rest there instead (always possible)
            i.target_velocity, i.target_acceleration = [0.0], [0.0]
            i.minimum_duration = None
            try:
                result = self._otg.update(i, self._out)
            except RuckigError:
                result = Result.ErrorInvalidInput
        if result not in (Result.Working, Result.Finished):
            raise ValueError(
                f"ruckig found no profile to {target:.6f} m from {position:.6f} m "
                f"at {velocity:g} m/s: {result.name}"
            )
        v1 = self._out.new_velocity[0]
        self.acceleration = self._out.new_acceleration[0]
        return ProfileStep(
            acceleration=(v1 - velocity) / self.period,
            setpoint=self._out.new_position[0],
            finished=result == Result.Finished,
        )


def reachable_target(
    limits: ProfileLimits, velocity: float, acceleration: float
) -> tuple[float, float]:
    """The target velocity and acceleration clipped to a state ruckig can reach within the
    limits: |v_f| ≤ v_max, |a_f| ≤ a_max, and an acceleration that a jerk-limited approach
    can have at v_f. Arriving at v_f with a_f against the motion means having been faster
    before by a_f²/(2 j_max) (ruckig's v_at_a_zero): so |a_f| ≤ √(2 j_max (v_max ∓ v_f))."""
    v_max, a_max, j_max = limits.velocity, limits.acceleration, limits.jerk
    v_f = max(-v_max, min(v_max, velocity))
    a_f = max(-a_max, min(a_max, acceleration))
    if a_f < 0.0:  # decelerating into the target: v_f + a_f²/(2j) ≤ v_max
        a_f = max(a_f, -math.sqrt(2.0 * j_max * max(0.0, v_max - v_f)))
    elif a_f > 0.0:  # v_f − a_f²/(2j) ≥ −v_max
        a_f = min(a_f, math.sqrt(2.0 * j_max * max(0.0, v_max + v_f)))
    return v_f, a_f


def profile_duration(limits: ProfileLimits, distance: float) -> float:
    """The time-optimal duration of a rest-to-rest move over ``distance`` [s] (for plans and
    for checking a program's duration)."""
    otg = Ruckig(1)
    i = InputParameter(1)
    i.current_position, i.current_velocity, i.current_acceleration = [0.0], [0.0], [0.0]
    i.target_position, i.target_velocity, i.target_acceleration = [distance], [0.0], [0.0]
    i.max_velocity, i.max_acceleration, i.max_jerk = (
        [limits.velocity],
        [limits.acceleration],
        [limits.jerk],
    )
    trajectory = Trajectory(1)
    otg.calculate(i, trajectory)
    return float(trajectory.duration)
