# SPDX-License-Identifier: Apache-2.0
"""The fine interpolator of a drive for a stream of position samples (a ros2_control
``joint_commands`` stream at ~100 Hz with irregular gaps): it turns the samples into a set-point
at every output period, as a CNC drive's fine interpolator turns the coarse interpolator's
points into position-loop set-points.

- **Interpolation**: the set-point plays one sample interval T behind the newest sample and
  interpolates linearly between the received samples (T is the stream's interval, a running
  mean of the gaps between samples).
- **Extrapolation over a late sample**: when the next sample is late, the set-point goes on with
  the last segment's velocity, for up to ``stop_after`` intervals past the newest sample.
- **Smooth stop**: after that the set-point brakes to rest at ``deceleration``.
- **No reversal the commands did not ask for**: the set-point never moves against the direction
  of the newest segment (a late sample that the extrapolation overran is waited for, not
  stepped back to), and it never moves faster than ``max_velocity`` towards the track (catching
  up after a stop). A stream whose samples reverse reverses the set-point.

Pure and ROS-free, in model time; called once per output period (test/axis/test_setpoints.py
drives it on a synthetic clock).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: weight of the newest gap in the running mean of the stream's interval
INTERVAL_WEIGHT = 0.2


@dataclass(frozen=True)
class StreamSettings:
    """``stop_after`` missing intervals before the smooth stop; its deceleration [m/s²]; the
    largest set-point speed [m/s]; the interval assumed until two samples arrived [s]."""

    stop_after: float
    deceleration: float
    max_velocity: float
    nominal_interval: float = 0.01


@dataclass(frozen=True)
class Setpoint:
    """Position [m] and velocity [m/s] of the set-point at one instant."""

    position: float
    velocity: float


class SetpointStream:
    """Set-points from a stream of (time, position) samples; starts at rest at ``position``."""

    def __init__(self, settings: StreamSettings, position: float, t: float) -> None:
        self.settings = settings
        self.interval = settings.nominal_interval
        self._samples: list[tuple[float, float]] = [(t, position)]
        self._position = position
        self._time = t

    def push(self, t: float, position: float) -> None:
        """A sample received at model time t (a second one at the same time replaces it)."""
        last_t, _ = self._samples[-1]
        if t <= last_t:
            self._samples[-1] = (last_t, position)
            return
        if len(self._samples) > 1:
            self.interval += INTERVAL_WEIGHT * ((t - last_t) - self.interval)
        else:
            self.interval = t - last_t if t - last_t < 4 * self.interval else self.interval
        self._samples = [self._samples[-1], (t, position)]

    def _track(self, t: float) -> tuple[float, float]:
        """Where the interpolated (or extrapolated, or stopping) stream is at t: (x, v)."""
        s = self.settings
        (t0, x0), (t1, x1) = self._samples[0], self._samples[-1]
        tau = t - self.interval
        if len(self._samples) == 1 or t1 <= t0:
            return x1, 0.0
        v = (x1 - x0) / (t1 - t0)
        if tau <= t1:  # interpolation
            return x0 + v * max(tau - t0, 0.0), v
        late = tau - t1
        run = s.stop_after * self.interval
        if late <= run:  # extrapolation
            return x1 + v * late, v
        braking = late - run  # smooth stop, never reversing
        stop = abs(v) / s.deceleration
        b = min(braking, stop)
        sign = math.copysign(1.0, v)
        return (
            x1 + v * run + sign * (abs(v) * b - 0.5 * s.deceleration * b * b),
            sign * max(abs(v) - s.deceleration * braking, 0.0),
        )

    def sample(self, t: float) -> Setpoint:
        """The set-point at t (t increasing from call to call)."""
        dt = t - self._time
        x_track, v_track = self._track(t)
        (_, x0), (_, x1) = self._samples[0], self._samples[-1]
        direction = math.copysign(1.0, x1 - x0) if x1 != x0 else 0.0
        step = x_track - self._position
        if direction != 0.0 and step * direction < 0.0:
            step = 0.0  # wait: no unasked reversal
        reach = self.settings.max_velocity * dt
        limited = max(-reach, min(reach, step))
        previous = self._position
        self._position += limited
        self._time = t
        velocity = (
            v_track
            if limited == step and step != 0.0
            else ((self._position - previous) / dt if dt > 0 else 0.0)
        )
        return Setpoint(self._position, velocity)
