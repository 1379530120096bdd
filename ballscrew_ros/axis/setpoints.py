# SPDX-License-Identifier: Apache-2.0
"""The fine interpolator of a drive for a stream of position samples (a ros2_control
``joint_commands`` stream at ~100 Hz with irregular gaps): it turns the samples into a set-point
at every output period, as a CNC drive's fine interpolator turns the coarse interpolator's
points into position-loop set-points.

- **Interpolation behind a playout delay**: the set-point plays the stream a delay D behind
  the newest sample and interpolates linearly between the received samples. D is one stream
  interval T (a running mean of the gaps between samples), plus twice the stream's jitter J (a
  running mean of how far a gap is from T, as an adaptive jitter buffer sizes itself; at most
  ``stop_after`` intervals), plus the braking time v/(2a) from the stream's speed v. D changes
  at no more than half the playout speed, so the set-point slows or hurries while the buffer
  grows or shrinks, never jumps.
- **A late sample is bridged by the buffer**: while the next sample is late, the set-point goes
  on through the samples it holds; it is never extrapolated past the newest sample, which a
  stream that stops there would have to be reversed to reach.
- **Smooth stop**: the set-point's speed is held to what lets it stop where the samples ahead
  of it end or turn, at ``deceleration`` (v ≤ √(2·a·d), d the distance left to there), so a
  stream that stays late ends in a braked stop at its newest position, and the axis ends where
  the commands sent it.
- **No reversal the commands did not ask for**: the set-point follows the interpolated stream,
  never passing it, so it moves back only where the samples do. It closes a gap (a stall, a
  jump of the commands) within that braking envelope and ``max_velocity``.

Pure and ROS-free, in model time; called once per output period (test/axis/test_setpoints.py
drives it on a synthetic clock).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

#: weight of the newest gap in the running means of the stream's interval and jitter
INTERVAL_WEIGHT = 0.2
#: the playout delay is the interval plus this many times the jitter
JITTER_MARGIN = 2.0
#: the playout delay changes at most this fast [s/s]: the set-point plays at 0.5–1.5× speed
DELAY_RATE = 0.5
#: the newest samples the stream's speed (for the braking time) is taken over: long enough
#: that a late sample and the one bunched with it do not make a fast stream of it
SPEED_WINDOW = 8
#: samples held for the interpolation: the playout delay is at most (1 + stop_after) intervals
#: plus the braking time (50 ms at 0.25 m/s and 2.5 m/s²), which 64 samples of a stream as fast
#: as the node's 1 kHz output still cover
HISTORY = 64


@dataclass(frozen=True)
class StreamSettings:
    """``stop_after``: the most missing intervals the playout buffer bridges before the smooth
    stop; its deceleration [m/s²]; the largest set-point speed [m/s]; the interval assumed until
    two samples arrived [s]."""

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
        self.jitter = 0.0
        self.delay = self.interval
        self._times = [t]
        self._positions = [position]
        self.speed = 0.0
        self._position = position
        self._time = t

    def push(self, t: float, position: float) -> None:
        """A sample received at model time t (a second one at the same time replaces it)."""
        last_t = self._times[-1]
        if t <= last_t:
            self._positions[-1] = position
        else:
            gap = t - last_t
            if len(self._times) > 1:
                self.jitter += INTERVAL_WEIGHT * (abs(gap - self.interval) - self.jitter)
                self.interval += INTERVAL_WEIGHT * (gap - self.interval)
            elif gap < 4 * self.interval:
                self.interval = gap
            self._times.append(t)
            self._positions.append(position)
            del self._times[:-HISTORY], self._positions[:-HISTORY]
        times, xs = self._times[-SPEED_WINDOW:], self._positions[-SPEED_WINDOW:]
        span = times[-1] - times[0]
        path = sum(abs(b - a) for a, b in zip(xs, xs[1:]))
        #: the stream's recent speed along its path [m/s]
        self.speed = path / span if span > 0 else 0.0

    def _track(self, tau: float) -> tuple[float, int]:
        """The stream interpolated at tau, held at its first and newest samples; and the index
        of the first sample still ahead of tau."""
        times, xs = self._times, self._positions
        k = bisect_right(times, tau)
        if k == 0:
            return xs[0], 0
        if k == len(times):
            return xs[-1], k
        t0, t1, x0, x1 = times[k - 1], times[k], xs[k - 1], xs[k]
        return x0 + (x1 - x0) * (tau - t0) / (t1 - t0), k

    def sample(self, t: float) -> Setpoint:
        """The set-point at t (t increasing from call to call)."""
        s = self.settings
        dt = t - self._time
        # T plus the jitter margin (the late intervals bridged), plus the braking time v/(2a)
        # that lets the set-point stop at the newest sample from the stream's speed
        bridged = min(s.stop_after * self.interval, JITTER_MARGIN * self.jitter)
        target = self.interval + bridged + self.speed / (2.0 * s.deceleration)
        change = max(-DELAY_RATE * dt, min(DELAY_RATE * dt, target - self.delay))
        self.delay += change
        x_track, ahead = self._track(t - self.delay)
        step = x_track - self._position
        # as fast as lets it stop where the samples ahead turn or end (the newest sample, on a
        # stream that goes one way), and no faster than max_velocity
        buffered = self._positions[max(ahead - 1, 0) :]
        turn = max(buffered) if step > 0.0 else min(buffered)
        left = max((turn - self._position) * math.copysign(1.0, step), 0.0)
        reach = min(s.max_velocity, math.sqrt(2.0 * s.deceleration * left)) * dt
        limited = max(-reach, min(reach, step))
        previous = self._position
        self._position += limited
        self._time = t
        return Setpoint(self._position, (self._position - previous) / dt if dt > 0 else 0.0)
