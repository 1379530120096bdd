# SPDX-License-Identifier: Apache-2.0
"""A measured test run: the feed motion (position or velocity), the axial force on the table
(optional) and the worktable acceleration, each on its own time base, from a table (columns) or
a bag (topics). Units are converted here, at the edge, to SI."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis import loaders, motion
from ballscrew_ros.analysis.loaders import LoadError, Signal
from ballscrew_ros.analysis.metrics import is_bag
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
    bag = path.exists() and is_bag(path)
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
        scale = _unit(VELOCITY_UNITS, channels.velocity_units, "velocity")
        what, name = "velocity", channels.velocity
    if bag:
        raw = _bag_signal(
            path,
            name,
            "sensor_msgs/msg/JointState",
            lambda m: (m.position if what == "position" else m.velocity)[0],
            f"JointState.{what}[0]",
        )
        force = (
            _bag_signal(
                path,
                channels.force,
                "geometry_msgs/msg/WrenchStamped",
                lambda m: getattr(m.wrench.force, channels.axis),
                f"wrench.force.{channels.axis}",
            )
            if channels.force
            else None
        )
    else:
        raw = loaders.load_signal(path, name, rate=channels.rate, time_column=channels.time_column)
        force = (
            loaders.load_signal(
                path,
                channels.force,
                rate=channels.rate,
                units="N",
                time_column=channels.time_column,
            )
            if channels.force
            else None
        )
    motor = _motor_signal(path, bag, channels) if channels.motor else None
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


def _motor_signal(path: Path, bag: bool, channels: RunChannels) -> Signal:
    """The measured motor torque or current: a table's column, or a bag's JointState effort of
    the motor joint (the feed_axis node's joint_states carries it in servo mode)."""
    if channels.motor_units not in MOTOR_UNITS:
        raise LoadError(
            f"motor units {channels.motor_units!r}: expected one of {', '.join(MOTOR_UNITS)}"
        )
    if not bag:
        return loaders.load_signal(
            path,
            channels.motor,
            rate=channels.rate,
            units=channels.motor_units,
            time_column=channels.time_column,
        )
    joint = channels.motor_joint

    def effort(m: Any) -> float:
        names = list(m.name)
        if joint not in names:
            raise IndexError(joint)  # named by _bag_signal's message
        return m.effort[names.index(joint)]

    sig = _bag_signal(
        path, channels.motor, "sensor_msgs/msg/JointState", effort, f"an effort of {joint}"
    )
    return replace(sig, source_units=channels.motor_units)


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


def _bag_signal(
    path: Path, topic: str, msgtype: str, value: Callable[[Any], float], field: str
) -> Signal:
    """One value per message of a topic of type ``msgtype``, timed by the header stamps (the
    log time where a stamp is zero)."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError
    from rosbags.typesys import Stores, get_typestore

    wanted = {topic, "/" + topic.lstrip("/"), topic.lstrip("/")}
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.LATEST)) as reader:
            conns = [c for c in reader.connections if c.topic in wanted]
            if not conns:
                known = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections}))
                raise LoadError(f"{path.name}: no topic {topic!r} (topics: {known or 'none'})")
            if any(c.msgtype != msgtype for c in conns):
                raise LoadError(
                    f"{path.name}: topic {topic!r} is {conns[0].msgtype}, expected {msgtype}"
                )
            times, values = [], []
            for conn, log_time, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = msg.header.stamp
                t = stamp.sec + 1e-9 * stamp.nanosec
                try:
                    values.append(float(value(msg)))
                except IndexError:
                    raise LoadError(
                        f"{path.name}: topic {topic!r}: a message without {field}"
                    ) from None
                times.append(t if t > 0 else 1e-9 * log_time)
    except (AnyReaderError, ReaderError) as exc:
        raise LoadError(f"{path.name}: not a readable bag ({exc})") from None
    where = f"{path.name}: topic {conns[0].topic}"
    if not values:
        raise LoadError(f"{where}: no messages")
    order = np.argsort(times, kind="stable")
    t_arr = np.asarray(times)[order]
    v = np.asarray(values)[order]
    if not np.all(np.isfinite(v)):
        raise LoadError(
            f"{where}: {np.count_nonzero(~np.isfinite(v))} value(s) of {field} are NaN or infinite"
        )
    rate, v = loaders.uniform(t_arr, v, where)
    return Signal(v, rate, f"{conns[0].topic}:{field}", path.name, "", float(t_arr[0]))
