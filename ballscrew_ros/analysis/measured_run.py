# SPDX-License-Identifier: Apache-2.0
"""A measured test run: the feed motion (position or velocity), the axial force on the table
(optional) and the worktable acceleration, each on its own time base, from a table (columns) or
a bag (topics). Units are converted here, at the edge, to SI."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ballscrew_ros.analysis import loaders, motion
from ballscrew_ros.analysis.loaders import LoadError, Signal
from ballscrew_ros.units import MM_PER_MIN

#: position and velocity units → factor to m, m/s
POSITION_UNITS = {"mm": 1e-3, "m": 1.0}
VELOCITY_UNITS = {"mm/min": MM_PER_MIN, "m/s": 1.0}


@dataclass(frozen=True)
class RunChannels:
    """Where the channels are: column names of a table, or topics of a bag."""

    accel: str
    position: str | None = None
    velocity: str | None = None
    force: str | None = None
    accel_units: str = "m/s2"  # g | m/s2
    position_units: str = "mm"  # mm | m
    velocity_units: str = "mm/min"  # mm/min | m/s
    time_column: str | None = None
    rate: float | None = None  # [Hz], a table without a time column
    axis: str = "z"  # axis of a bag's acceleration and force vectors
    cutoff_hz: float = motion.DEFAULT_CUTOFF_HZ
    motor: str | None = None  # measured motor torque or current (optional)
    motor_units: str = "N m"  # N m | A (a current: torque = K_t · current)
    motor_joint: str = "feed_axis_motor_joint"  # a bag's JointState: whose effort


@dataclass(frozen=True)
class MeasuredRun:
    """What was measured, in SI units, each channel on its own uniform time base."""

    source: str
    motion: motion.FeedMotion
    motion_from: str  # "position" or "velocity" and the channel
    accel: Signal  # [m/s²]
    force: Signal | None  # [N]
    #: the motor torque [N m] or current [A] (source_units says which), if measured
    motor: Signal | None = None

    @property
    def start(self) -> float:
        return float(self.motion.t[0])

    @property
    def end(self) -> float:
        return float(self.motion.t[-1])


#: units of a measured motor channel: a torque, or a current (the twin multiplies by K_t)
MOTOR_UNITS = ("N m", "A")


def load_run(path: str | Path, channels: RunChannels) -> MeasuredRun:
    """Read and check a measured run; anything missing or inconsistent is a LoadError that
    names the channel."""
    path = Path(path)
    if (channels.position is None) == (channels.velocity is None):
        raise LoadError("give exactly one of the position and the velocity channel")
    accel = loaders.load_signal(
        path,
        channels.accel,
        rate=channels.rate,
        units=channels.accel_units,
        time_column=channels.time_column,
        axis=channels.axis,
    )
    if channels.position is not None:
        scale = _unit(POSITION_UNITS, channels.position_units, "position")
        what, name = "position", channels.position
    else:
        assert channels.velocity is not None  # exactly one of the two, checked above
        scale = _unit(VELOCITY_UNITS, channels.velocity_units, "velocity")
        what, name = "velocity", channels.velocity
    raw = loaders.load_signal(
        path,
        name,
        rate=channels.rate,
        time_column=channels.time_column,
        bag_field=loaders.joint_field(what),
    )
    force = (
        loaders.load_signal(
            path,
            channels.force,
            rate=channels.rate,
            units="N",
            time_column=channels.time_column,
            bag_field=loaders.force_field(channels.axis),
        )
        if channels.force
        else None
    )
    motor = _motor_signal(path, channels) if channels.motor else None
    build = motion.from_position if what == "position" else motion.from_velocity
    feed = build(raw.times, raw.values * scale, channels.cutoff_hz)
    feed = _common_span(
        feed,
        [("acceleration", accel)]
        + ([("force", force)] if force is not None else [])
        + ([("motor", motor)] if motor is not None else []),
        path.name,
    )
    return MeasuredRun(
        source=path.name,
        motion=feed,
        motion_from=f"{what} {raw.name!r}",
        accel=accel,
        force=force,
        motor=motor,
    )


def _motor_signal(path: Path, channels: RunChannels) -> Signal:
    """The measured motor torque or current: a table's column, or a bag's JointState effort of
    the motor joint."""
    if channels.motor_units not in MOTOR_UNITS:
        raise LoadError(
            f"motor units {channels.motor_units!r}: expected one of {', '.join(MOTOR_UNITS)}"
        )
    return loaders.load_signal(
        path,
        channels.motor,
        rate=channels.rate,
        units=channels.motor_units,
        time_column=channels.time_column,
        bag_field=loaders.effort_field(channels.motor_joint),
    )


def _unit(table: dict[str, float], units: str, what: str) -> float:
    if units not in table:
        raise LoadError(f"{what} units {units!r}: expected one of {', '.join(table)}")
    return table[units]


#: a channel may start or end this much inside the motion's span [s] (sensor latencies,
#: acquisition start-up); the run is then cut to the span all channels cover
COVER_SLACK = 0.05


def _common_span(
    feed: motion.FeedMotion, others: list[tuple[str, Signal]], where: str
) -> motion.FeedMotion:
    """The motion cut to the span every channel covers; a channel that covers less than the
    motion by more than COVER_SLACK is a LoadError naming it."""
    lo, hi = float(feed.t[0]), float(feed.t[-1])
    for what, sig in others:
        end = sig.start_time + (sig.values.size - 1) / sig.rate
        if sig.start_time > feed.t[0] + COVER_SLACK or end < feed.t[-1] - COVER_SLACK:
            raise LoadError(
                f"{where}: the {what} channel {sig.name!r} covers {sig.start_time:.6g}–"
                f"{end:.6g} s, less than the motion ({feed.t[0]:.6g}–{feed.t[-1]:.6g} s)"
            )
        lo, hi = max(lo, sig.start_time), min(hi, end)
    keep = (feed.t >= lo) & (feed.t <= hi)
    return motion.FeedMotion(
        t=feed.t[keep],
        position=feed.position[keep],
        velocity=feed.velocity[keep],
        acceleration=feed.acceleration[keep],
    )
