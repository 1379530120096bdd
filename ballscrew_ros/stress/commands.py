# SPDX-License-Identifier: Apache-2.0
"""Command messages for the node experiments: valid ones and the hostile variants of each input
the node offers, each with whether the node's documented checks must reject it (README: non-finite,
past the limits, wrong frame, stamped further than command_max_age from now). ``None`` marks a
variant whose handling is the node's choice (e.g. a position target past the travel: clamp or
refuse); those are sent but not counted."""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.params import load_params
from ballscrew_ros.session import default_limits

_NODE = node_defaults()  # the node's defaults, outside a namespace
FRAME, JOINT = _NODE["frame_id"], _NODE["joint_name"]
MAX_SPEED, MAX_FORCE, MAX_AGE = (
    _NODE[k] for k in ("limits.max_speed", "limits.max_force", "command_max_age")
)
STALE = 5.0  # s: an old or future stamp, well past command_max_age
NAN, INF = math.nan, math.inf


def travel() -> tuple[float, float]:
    """The soft travel limits of the nut [m] for the shipped parameters."""
    lim = default_limits(load_params())
    return lim.travel_min, lim.travel_max


@dataclass
class Variant:
    name: str
    make: Callable[[random.Random], Any]  # builds the message (stamped now)
    invalid: bool | None


def _stamp(header: Any, offset: float | None, frame: str) -> None:
    """Stamp ``offset`` s from now (None: a zero stamp) in ``frame``."""
    header.frame_id = frame
    if offset is not None:
        t = time.time_ns() + int(offset * 1e9)
        header.stamp.sec, header.stamp.nanosec = t // 1_000_000_000, t % 1_000_000_000


def cmd_vel_variants() -> list[Variant]:
    from geometry_msgs.msg import TwistStamped

    flip = [1.0]

    def vel(
        z: float | Callable[[random.Random], float],
        offset: float | None = 0.0,
        frame: str = FRAME,
        angular: float = 0.0,
    ) -> Callable[[random.Random], Any]:
        def make(rng: random.Random) -> Any:
            m = TwistStamped()
            _stamp(m.header, offset, frame)
            m.twist.linear.z = float(z(rng) if callable(z) else z)
            m.twist.angular.x = angular
            return m

        return make

    def reversal(_rng: random.Random) -> float:
        flip[0] = -flip[0]
        speed: float = flip[0] * MAX_SPEED
        return speed

    return [
        Variant("valid", vel(lambda r: r.uniform(-0.4, 0.4)), False),
        Variant("reversal at full speed", vel(reversal), False),
        Variant("-0.0", vel(-0.0), False),
        Variant("zero stamp", vel(0.1, offset=None), False),
        Variant("empty frame", vel(0.1, frame=""), False),
        Variant("NaN", vel(NAN), True),
        Variant("+inf", vel(INF), True),
        Variant("-inf", vel(-INF), True),
        Variant("1e308", vel(1e308), True),
        Variant("past max_speed", vel(MAX_SPEED * 1.2), True),
        Variant("NaN angular", vel(0.1, angular=NAN), True),
        Variant("wrong frame", vel(0.1, frame="map"), True),
        Variant("old stamp", vel(0.1, offset=-STALE), True),
        Variant("future stamp", vel(0.1, offset=STALE), True),
    ]


def cmd_force_variants() -> list[Variant]:
    from geometry_msgs.msg import WrenchStamped

    def force(
        z: float | Callable[[random.Random], float],
        x: float = 0.0,
        offset: float | None = 0.0,
        frame: str = FRAME,
        torque: float = 0.0,
    ) -> Callable[[random.Random], Any]:
        def make(rng: random.Random) -> Any:
            m = WrenchStamped()
            _stamp(m.header, offset, frame)
            m.wrench.force.z = float(z(rng) if callable(z) else z)
            m.wrench.force.x = x
            m.wrench.torque.y = torque
            return m

        return make

    return [
        Variant("valid", force(lambda r: r.uniform(-8000.0, 8000.0)), False),
        # policy-dependent: the servo drive refuses a load beyond what its motor holds
        # (Session.holding_force, 11.8 kN by default), the kinematic axis takes limits.max_force
        Variant("max_force", force(lambda r: r.choice((-MAX_FORCE, MAX_FORCE))), None),
        Variant("-0.0", force(-0.0), False),
        Variant("zero stamp", force(5000.0, offset=None), False),
        Variant("NaN", force(NAN), True),
        Variant("+inf", force(INF), True),
        Variant("1e9 N", force(1e9), True),
        Variant("1e308", force(1e308), True),
        Variant("NaN x", force(1000.0, x=NAN), True),
        Variant("NaN torque", force(1000.0, torque=NAN), True),
        Variant("wrong frame", force(1000.0, frame="map"), True),
        Variant("old stamp", force(1000.0, offset=-STALE), True),
        Variant("future stamp", force(1000.0, offset=STALE), True),
    ]


def cmd_position_variants() -> list[Variant]:
    from geometry_msgs.msg import PointStamped

    lo, hi = travel()

    def point(
        z: float | Callable[[random.Random], float],
        offset: float | None = 0.0,
        frame: str = FRAME,
        x: float = 0.0,
    ) -> Callable[[random.Random], Any]:
        def make(rng: random.Random) -> Any:
            m = PointStamped()
            _stamp(m.header, offset, frame)
            m.point.z = float(z(rng) if callable(z) else z)
            m.point.x = x
            return m

        return make

    return [
        Variant("valid", point(lambda r: r.uniform(lo, hi)), False),
        Variant("NaN", point(NAN), True),
        Variant("+inf", point(INF), True),
        Variant("1e308", point(1e308), None),
        Variant("past the travel", point(hi + 0.5), None),
        Variant("NaN x", point(0.5, x=NAN), True),
        Variant("wrong frame", point(0.5, frame="map"), True),
        Variant("old stamp", point(0.5, offset=-STALE), True),
        Variant("future stamp", point(0.5, offset=STALE), True),
    ]


def joint_commands_variants() -> list[Variant]:
    from sensor_msgs.msg import JointState

    lo, hi = travel()

    def joint(
        position: list[float] | Callable[[random.Random], list[float]],
        velocity: Sequence[float] = (),
        name: tuple[str, ...] = (JOINT,),
    ) -> Callable[[random.Random], Any]:
        def make(rng: random.Random) -> Any:
            m = JointState()
            _stamp(m.header, 0.0, "")
            m.name = list(name)
            m.position = list(position(rng) if callable(position) else position)
            m.velocity = list(velocity)
            return m

        return make

    return [
        Variant("valid", joint(lambda r: [r.uniform(lo, hi)]), False),
        Variant("NaN", joint([NAN]), True),
        Variant("-inf", joint([-INF]), True),
        Variant("NaN velocity", joint([0.5], velocity=[NAN]), True),
        Variant("past the travel", joint([hi + 0.5]), None),
        Variant("unknown joint", joint([0.5], name=("other_joint",)), None),
        Variant("lengths differ", joint([0.5, 0.6]), None),
    ]


def joint_trajectory_variants() -> list[Variant]:
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    lo, hi = travel()

    def trajectory(
        positions: list[float] | Callable[[random.Random], list[float]],
    ) -> Callable[[random.Random], Any]:
        def make(rng: random.Random) -> Any:
            m = JointTrajectory()
            m.joint_names = [JOINT]
            values = positions(rng) if callable(positions) else positions
            m.points = [
                JointTrajectoryPoint(
                    positions=[p], time_from_start=Duration(sec=0, nanosec=int((i + 1) * 2e8))
                )
                for i, p in enumerate(values)
            ]
            return m

        return make

    return [
        Variant("valid", trajectory(lambda r: sorted(r.uniform(lo, hi) for _ in range(3))), False),
        Variant("NaN point", trajectory([0.5, NAN]), True),
        Variant("inf point", trajectory([INF]), True),
        Variant("no points", trajectory([]), None),
        Variant("past the travel", trajectory([hi + 0.5]), None),
    ]


#: the inputs the suite knows: topic → (message type name, its variants)
INPUTS: dict[str, tuple[str, Callable[[], list[Variant]]]] = {
    "cmd_vel": ("geometry_msgs/msg/TwistStamped", cmd_vel_variants),
    "cmd_force": ("geometry_msgs/msg/WrenchStamped", cmd_force_variants),
    "cmd_position": ("geometry_msgs/msg/PointStamped", cmd_position_variants),
    "joint_commands": ("sensor_msgs/msg/JointState", joint_commands_variants),
    "joint_trajectory": ("trajectory_msgs/msg/JointTrajectory", joint_trajectory_variants),
}


def message_class(type_name: str) -> type:
    package, _, name = type_name.split("/")
    import importlib

    cls: type = getattr(importlib.import_module(f"{package}.msg"), name)
    return cls
