# SPDX-License-Identifier: Apache-2.0
"""The feed axis driven in-process as the node drives it, on the model's own clock (no
executor, no DDS, no wall clock; as ros2_controllers test a controller with update(time,
period) in a loop): the node's structure, settings and Session from parameter values
(axis/settings.py, axis/session_factory.py), the :class:`AxisDriver` taking command messages at
output-period boundaries, and the report /diagnostics is made from (ros/report.py, pure), fed
each rejection and each period's row as the node's simulation thread feeds it.

The command messages are rosbags' dataclasses (what replay feeds the driver; no ROS install
needed): test/ros/test_replay_decode.py shows that rclpy's message objects are taken alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ballscrew_ros.axis import outputs
from ballscrew_ros.axis.driver import AxisDriver, Handover, Received, Rejection
from ballscrew_ros.axis.session_factory import axis_session
from ballscrew_ros.axis.settings import Settings, runtime_settings, settings_values, structure
from ballscrew_ros.bag.types import typestore
from ballscrew_ros.node_settings import MODEL_PREFIX, node_defaults, node_model_overrides
from ballscrew_ros.params import load_params
from ballscrew_ros.ros.report import AxisReport
from ballscrew_ros.session import Samples, Session

#: the node tests' model (test/node_harness.py FAST_MODEL): a coarse Newmark step and a drive
#: cycle that is a whole number of those steps
FAST_MODEL = {"model.integrator.dt": 1e-4, "servo.cycle": 5e-4}
JOINT = "feed_axis_joint"
MOTOR_JOINT = "feed_axis_motor_joint"


def _type(name: str) -> Any:
    return typestore().types[name]


def _header(frame: str = "", stamp_s: float = 0.0) -> Any:
    sec = int(stamp_s // 1)
    return _type("std_msgs/msg/Header")(
        stamp=_type("builtin_interfaces/msg/Time")(sec=sec, nanosec=round((stamp_s - sec) * 1e9)),
        frame_id=frame,
    )


def _vector(name: str, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
    return _type(name)(x=x, y=y, z=z)


def twist(v: float, frame: str = "", stamp_s: float = 0.0, angular_y: float = 0.0) -> Any:
    """A cmd_vel TwistStamped: feed velocity v [m/s] on linear.z."""
    vec = "geometry_msgs/msg/Vector3"
    return _type("geometry_msgs/msg/TwistStamped")(
        header=_header(frame, stamp_s),
        twist=_type("geometry_msgs/msg/Twist")(
            linear=_vector(vec, z=v), angular=_vector(vec, y=angular_y)
        ),
    )


def wrench(fz: float, frame: str = "", torque_x: float = 0.0) -> Any:
    """A cmd_force WrenchStamped: force.z [N] (torque.x, which the axis ignores but checks)."""
    vec = "geometry_msgs/msg/Vector3"
    return _type("geometry_msgs/msg/WrenchStamped")(
        header=_header(frame),
        wrench=_type("geometry_msgs/msg/Wrench")(
            force=_vector(vec, z=fz), torque=_vector(vec, x=torque_x)
        ),
    )


def point(z: float, frame: str = "") -> Any:
    """A cmd_position PointStamped: the joint position target [m] on point.z."""
    return _type("geometry_msgs/msg/PointStamped")(
        header=_header(frame), point=_vector("geometry_msgs/msg/Point", z=z)
    )


def joint_state(
    names: Sequence[str],
    position: Sequence[float] = (),
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
) -> Any:
    """A joint_commands JointState (the float sequences as numpy arrays, as rosbags gives)."""
    return _type("sensor_msgs/msg/JointState")(
        header=_header(),
        name=list(names),
        position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float),
        effort=np.array(effort, dtype=float),
    )


def trajectory(
    points: Sequence[tuple[float, float, float | None]], joint: str = JOINT, stamp_s: float = 0.0
) -> Any:
    """A joint_trajectory of (time_from_start [s], position [m], velocity [m/s] or None),
    stamped ``stamp_s`` (model time: the clock of AxisRun's stamps)."""
    empty = np.zeros(0)
    pts = []
    for t, p, v in points:
        sec = int(t // 1)
        pts.append(
            _type("trajectory_msgs/msg/JointTrajectoryPoint")(
                positions=np.array([p]),
                velocities=empty if v is None else np.array([v]),
                accelerations=empty,
                effort=empty,
                time_from_start=_type("builtin_interfaces/msg/Duration")(
                    sec=sec, nanosec=round((t - sec) * 1e9)
                ),
            )
        )
    return _type("trajectory_msgs/msg/JointTrajectory")(
        header=_header(stamp_s=stamp_s), joint_names=[joint], points=pts
    )


class AxisRun:
    """One axis, as ``ballscrew-axis --ros-args -p name:=value ...`` would run it: ``values``
    are node parameters over the shipped defaults and FAST_MODEL (``model.group.key`` for the
    model). Every period's row is kept (:attr:`samples`)."""

    def __init__(self, **values: Any) -> None:
        given = {k.replace("__", "."): v for k, v in values.items()}
        self.values = {**node_defaults(), **FAST_MODEL, **given}
        model = {
            k.removeprefix(MODEL_PREFIX): v
            for k, v in self.values.items()
            if k.startswith(MODEL_PREFIX)
        }
        self.params = load_params(overrides={**node_model_overrides(), **model})
        self.structure = structure(self.values)
        session = axis_session(self.structure, self.params, self.values)
        self.frames = outputs.output_frames(
            self.structure, self.params, session.cascade is not None
        )
        self.driver = AxisDriver(
            session,
            runtime_settings(self.values),
            self.structure.frame_id,
            self.structure.joint_name,
            self.frames.motor_joint,
            self.values["servo.stream_stop_after"],
        )
        self.report = AxisReport(
            torque_limit=(self.params.drive.torque_limit if session.cascade is not None else None)
        )
        self._parts: list[Samples] = []
        self.last: Samples | None = None  # the last period's row
        self._handed = False  # the next boundary's hand-over is done (send)
        self.stamps_ns: list[int] = []  # each period's stamp [ns of model time]
        self.new_limits: list[tuple[float, str]] = []  # (model time, limit newly hit)

    @property
    def session(self) -> Session:
        return self.driver.session

    @property
    def t(self) -> float:
        """Model time [s]: the next boundary's."""
        return self.driver.model_time

    def settings(self, **values: Any) -> Settings:
        """Run-time settings: the current parameter values with ``values`` changed."""
        return runtime_settings(
            {**self.values, **{k.replace("__", "."): v for k, v in values.items()}}
        )

    def send(
        self, *commands: tuple[str, Any], settings: Settings | None = None, reset: bool = False
    ) -> list[Rejection]:
        """Hand over at the next boundary what arrived, as the node does: each (kind, message)
        received then (on /clock's timeline: stamps are model time); rejections are counted in
        the report. One hand-over per boundary, as the node's: at most one send between two
        periods."""
        assert not self._handed, "one hand-over per boundary"
        self._handed = True
        now = self.driver.model_time_ns
        rejected = self.driver.handover(
            Handover(
                received=[Received(kind, msg, now) for kind, msg in commands],
                settings=settings,
                reset=reset,
            )
        )
        if settings is not None:
            self.values.update(settings_values(settings))
        for r in rejected:
            self.report.reject(r.reason)
        return rejected

    def run(self, seconds: float) -> None:
        """Advance ``seconds`` of model time, one output period at a time."""
        for _ in range(round(seconds / self.session.output_period)):
            self.period()

    def period(self) -> Samples:
        """One output period (after the boundary's hand-over, empty if nothing was sent, as
        the node hands over at every boundary); its row (kept)."""
        if not self._handed:
            self.driver.handover(Handover())
        self._handed = False
        out, t_ns = self.driver.advance()
        self.stamps_ns.append(t_ns)
        row = Samples.concat([out])
        self._parts.append(row)
        self.last = row
        for name in self.report.sample(row, 0):
            self.new_limits.append((float(row.t[0]), name))
        return row

    @property
    def samples(self) -> Samples:
        if len(self._parts) > 1:
            self._parts = [Samples.concat(self._parts)]
        return self._parts[0] if self._parts else Samples()

    def joints(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What joint_states says each period: model time [s] (the session's: 0 again after a
        reset), position [m], velocity [m/s], effort [N]."""
        s = self.samples
        values = np.array([outputs.joint_values(s, i) for i in range(len(s))]).reshape(-1, 3)
        return (s.t.copy(), *values.T)

    def accel(self) -> np.ndarray:
        """worktable/accel's linear.z each period [m/s²]."""
        s = self.samples
        return np.array([outputs.worktable_acceleration(s, i)[2] for i in range(len(s))])

    def status(self) -> tuple[int, str, dict[str, str]]:
        """The report's level, message and key/values of /diagnostics now (the window ends)."""
        return self.report.summary(self.last, 0.0, {})

    def diagnostics(self) -> dict[str, str]:
        """The report's key/values of /diagnostics now (the window ends)."""
        return self.status()[2]
