# SPDX-License-Identifier: Apache-2.0
"""The feed motion of a measured run: velocity from a position record (zero-phase filtered
derivative), or the velocity as given, and the segments of constant feed. SI units (m, m/s)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from ballscrew_ros.analysis.signals import AnalysisError

#: low-pass before differentiating a position [Hz] (a feed drive's motion is far slower)
DEFAULT_CUTOFF_HZ = 50.0
#: Butterworth order of that low-pass (applied forward and backward: zero phase)
CUTOFF_ORDER = 4
#: the record is extended at each end (odd reflection, which continues a constant feed) by
#: this many periods of the cutoff, so that the filter has settled where the record begins
PAD_PERIODS = 10.0
#: a segment of constant feed: |feed acceleration| below this [m/s²] ...
CONSTANT_ACCELERATION = 0.05
#: ... for at least this long [s]
MIN_SEGMENT = 0.1


@dataclass(frozen=True)
class FeedMotion:
    """The worktable's nominal motion on a uniform time base: position [m] from the log's zero,
    feed velocity [m/s] and feed acceleration [m/s²] at the times t [s]."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def rate(self) -> float:
        return float((self.t.size - 1) / (self.t[-1] - self.t[0]))


def _lowpass(x: np.ndarray, rate: float, cutoff: float) -> np.ndarray:
    if cutoff >= rate / 2:
        return x
    sos = scipy.signal.butter(CUTOFF_ORDER, cutoff, "lowpass", fs=rate, output="sos")
    # scipy's default pad (27 samples here) is far shorter than the filter's settling time:
    # a log that starts at a constant feed would start with a spurious velocity transient
    pad = min(x.size - 1, math.ceil(PAD_PERIODS * rate / cutoff))
    filtered: np.ndarray = scipy.signal.sosfiltfilt(sos, x, padtype="odd", padlen=pad)
    return filtered


def from_position(
    t: np.ndarray, position: np.ndarray, cutoff: float = DEFAULT_CUTOFF_HZ
) -> FeedMotion:
    """v = d/dt of the zero-phase low-passed position (central differences), a = dv/dt."""
    _check(t, position, "position")
    rate = (t.size - 1) / (t[-1] - t[0])
    x = _lowpass(position, rate, cutoff)
    v = np.gradient(x, t)
    return FeedMotion(t=t, position=x, velocity=v, acceleration=np.gradient(v, t))


def from_velocity(
    t: np.ndarray, velocity: np.ndarray, cutoff: float = DEFAULT_CUTOFF_HZ
) -> FeedMotion:
    """The velocity as given (low-passed with zero phase), integrated for the position."""
    _check(t, velocity, "velocity")
    rate = (t.size - 1) / (t[-1] - t[0])
    v = _lowpass(velocity, rate, cutoff)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    return FeedMotion(t=t, position=x, velocity=v, acceleration=np.gradient(v, t))


def _check(t: np.ndarray, values: np.ndarray, what: str) -> None:
    if t.size != values.size or t.size < 8:
        raise AnalysisError(f"the {what} record needs at least 8 samples with times")
    if not (np.all(np.isfinite(values)) and np.all(np.diff(t) > 0)):
        raise AnalysisError(f"the {what} record must be finite with increasing times")


@dataclass(frozen=True)
class Segment:
    """A stretch of constant feed: [t_start, t_end] [s] at the mean feed velocity [m/s]."""

    t_start: float
    t_end: float
    feed_velocity: float


def constant_feed_segments(
    motion: FeedMotion,
    max_acceleration: float = CONSTANT_ACCELERATION,
    min_duration: float = MIN_SEGMENT,
) -> list[Segment]:
    """Maximal runs with |a_feed| ≤ max_acceleration lasting min_duration or longer, with the
    axis moving (a standstill is a segment of feed 0)."""
    steady = np.abs(motion.acceleration) <= max_acceleration
    edges = np.flatnonzero(np.diff(np.concatenate([[0], steady.astype(int), [0]])))
    segments = []
    for start, stop in zip(edges[::2], edges[1::2]):
        t0, t1 = float(motion.t[start]), float(motion.t[stop - 1])
        if t1 - t0 >= min_duration:
            segments.append(Segment(t0, t1, float(np.mean(motion.velocity[start:stop]))))
    return segments


def speed_bounds(motion: FeedMotion) -> tuple[float, float]:
    """(largest |v| [m/s], largest |a| [m/s²]) of the motion."""
    return float(np.max(np.abs(motion.velocity))), float(np.max(np.abs(motion.acceleration)))
