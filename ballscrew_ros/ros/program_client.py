# SPDX-License-Identifier: Apache-2.0
"""A part program sent to a running feed_axis node, and its table read back from the node's own
recording (lossless, at the full rate, with the model time at which the node took each block).

Per block (motion/program.py plans them): a new load first (the excitation parameters, then
cmd_force), then the block's joint_trajectory (which holds the position for the load's lead);
the next block goes out once joint_states shows the block's time has passed. Model time is read from
the joint_states stamps, so this works with and without /clock and at any speed_factor.

A LOAD beyond the node's limits.max_force (the node would refuse the cmd_force), and a program
longer than the client can read back from the node's recording at its publish_rate and
pose_rate (motion/program.py ``max_series_duration``), are refused before anything is sent.
SIGINT and SIGTERM are a feed hold: the client stops the axis (a velocity-only joint_commands
of 0, which the node ramps down at limits.max_acceleration), stops the recording if it started
it, and raises :class:`LiveInterrupted` saying where the axis stopped; the caller exits
128 + the signal's number.
"""

from __future__ import annotations

import json
import math
import signal
import threading
import time
from array import array
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.client import Client
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis.outputs import SERVO_STATE
from ballscrew_ros.bag.metadata import METADATA_FILE
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.motion.gcode import Program, ProgramError
from ballscrew_ros.motion.program import (
    LOAD_LEAD,
    SETTLE,
    EnvelopeError,
    PlannedBlock,
    ProgramRun,
    Series,
    envelope_breach,
    plan_live,
    tabulate,
)
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import ModelParams
from ballscrew_ros.recording import KEY_ORIGIN, KEY_TOPICS
from ballscrew_ros.ros.environment import keep_discovery_local
from ballscrew_ros.ros.readback import OutputReader, Take
from ballscrew_ros.ros.recorder import STARTED, recording_path

#: the motor torque's and its saturation's indices in servo/state
SERVO_TORQUE = SERVO_STATE.index("motor_torque_Nm")
SERVO_SATURATED = SERVO_STATE.index("torque_saturated")
#: how far the axis may be from program zero when a live program starts [m]
AT_ZERO = 1e-4
#: model time waited past a block's end before the next is sent [s]
END_MARGIN = 0.02
#: below this speed [m/s] a feed hold has stopped the axis
STOPPED_SPEED = 1e-4
#: wall time a feed hold waits for the axis to stop and the recording to close [s]
HOLD_WAIT = 30.0
NOT_SET = ParameterType.PARAMETER_NOT_SET


class LiveError(BallscrewError, RuntimeError):
    """The node is not there, not at program zero, or stopped answering."""


class _Signalled(Exception):
    """A SIGINT or SIGTERM arrived (raised where the client waits, never inside rclpy)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class LiveInterrupted(LiveError):
    """The program was stopped by a signal: the axis was held, the text says where."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """128 + the signal's number (130 for SIGINT, 143 for SIGTERM), as a shell reports it."""
        return 128 + self.signum


@dataclass(frozen=True)
class LiveRun:
    run: ProgramRun
    bag: Path
    planned: list[PlannedBlock]


def trajectory_msg(pb: PlannedBlock, joint: str) -> JointTrajectory:
    """The block as a joint_trajectory (stamp 0: from when the node takes it)."""
    m = JointTrajectory(joint_names=[joint])
    for p in pb.points:
        sec, nsec = divmod(round(p.time * 1e9), 1_000_000_000)
        m.points.append(
            JointTrajectoryPoint(
                positions=[p.position],
                velocities=[p.velocity],
                accelerations=[p.acceleration],
                time_from_start=Duration(sec=sec, nanosec=nsec),
            )
        )
    return m


#: role → its type and the float64 fields the series takes of a message (servo_state in servo
#: mode only; each a field as recorded, so that they can be read at the node's offsets)
SERIES_FIELDS: dict[str, tuple[type, Take]] = {
    "joint_states": (JointState, lambda m: (m.position[0], m.velocity[0])),
    "deflection": (Vector3Stamped, lambda m: (m.vector.z,)),
    "accel": (AccelStamped, lambda m: (m.accel.linear.z,)),
    "following_error": (Float64, lambda m: (m.data,)),
    "contact": (Float64MultiArray, lambda m: (m.data[0], m.data[1])),  # loaded balls per side
    "servo_state": (Float64MultiArray, lambda m: (m.data[SERVO_TORQUE], m.data[SERVO_SATURATED])),
}
#: the roles of which the series takes only the log times (not deserialized)
COMMAND_ROLES = ("joint_trajectory", "cmd_force")


def series_from_bag(bag: Path, bulk: bool = True) -> tuple[Series, list[float], float]:
    """The published series of a recording (with the motor torque and its saturation of
    servo/state when the node ran the servo drive), the model times [s] at which the node took
    each joint_trajectory, and that of the first command recorded.

    One pass over the bag, keeping of each message only the floats the series needs (8 bytes
    each): the rclpy messages themselves, kept in lists, took 233 MiB and 55 s per minute of a
    run at 1 kHz joint rate (max_series_duration bounds a live program by this). The node's
    outputs are read in bulk at the offsets of their fixed layouts (ros/readback.py; through
    rclpy, message by message, the read-back took 31-41 s per minute at pose_rate 1000 Hz,
    now 7-9 s, nearly all of it mcap's). ``bulk=False`` reads every message through rclpy:
    the reference that the bulk read equals, and is timed against (``ballscrew-bench
    readback``)."""
    custom = dict(bag_info(bag).metadata.custom_data)
    try:
        topics = json.loads(custom[KEY_TOPICS])
    except (KeyError, ValueError):
        raise LiveError(
            f"{bag}: not a feed_axis recording (no topic roles in custom_data)"
        ) from None
    try:
        # ROS time of model time 0: the times are model times, subtracted in integer ns (as
        # float seconds since 1970 they are 0.24 µs apart: a 1.149 s program lasted
        # 1.1489999294281006 s)
        origin = int(custom.get(KEY_ORIGIN, "0"))
    except ValueError:
        raise LiveError(f"{bag}: custom_data {KEY_ORIGIN} is not an integer") from None
    servo = "servo_state" in topics  # servo mode: the drive's quantities per joint row
    takes = {r: f for r, f in SERIES_FIELDS.items() if servo or r != "servo_state"}
    role_of = {topics[role]: role for role in (*takes, *COMMAND_ROLES)}
    times = {role: array("q") for role in role_of.values()}  # log times [ns]
    reader = OutputReader(takes, bulk)
    # in the file's order, each topic put in log-time order below (mcap's own ordering took
    # about 40 % of its reading time)
    for m in read_messages(bag, topics=role_of, log_time_order=False):
        role = role_of[m.topic]
        times[role].append(m.log_time_ns)
        if role in takes:
            reader.add(role, m.data)
    seconds: dict[str, np.ndarray] = {}
    rows: dict[str, np.ndarray] = {}
    for role in list(times):
        ns = np.frombuffer(times.pop(role), np.int64)  # (the log times go with it)
        # a stable sort where the file is out of log-time order: ties stay in the file's order,
        # as mcap orders them
        order = None if np.all(ns[1:] >= ns[:-1]) else np.argsort(ns, kind="stable")
        seconds[role] = ((ns if order is None else ns[order]) - origin) * 1e-9
        if role in takes:
            read = reader.pop_rows(role)
            rows[role] = read if order is None else read[order]
    t_out, t_joint = seconds["deflection"], seconds["joint_states"]

    def at(role: str, k: int, t: np.ndarray) -> np.ndarray:
        """Field ``k`` of ``role`` at the times ``t`` (the node stamps a period's outputs alike:
        the same rows, unless the recording lost some)."""
        own = seconds[role]
        i = np.searchsorted(own, t)  # t is in log-time order: i[-1] is the largest
        if t.size and (i[-1] >= own.size or not np.array_equal(own[i], t)):
            raise LiveError(f"{bag}: {topics[role]} misses messages of the recorded periods")
        return rows[role][i, k] if t.size else np.zeros(0)

    series = Series(
        t=t_out,
        deflection_z=at("deflection", 0, t_out),
        acceleration_z=at("accel", 0, t_out),
        t_joint=t_joint,
        position=at("joint_states", 0, t_joint),
        velocity=at("joint_states", 1, t_joint),
        following_error=at("following_error", 0, t_joint),
        loaded_balls=at("contact", 0, t_joint) + at("contact", 1, t_joint),
        motor_torque=at("servo_state", 0, t_joint) if servo else None,
        torque_saturated=at("servo_state", 1, t_joint) if servo else None,
    )
    starts = seconds["joint_trajectory"].tolist()
    first = min([*starts, *seconds["cmd_force"].tolist()], default=math.nan)
    return series, starts, first


class _Client:
    def __init__(self, domain_id: int | None, node: str, wait: float) -> None:
        keep_discovery_local()
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node("ballscrew_program", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        #: how long a wait may see neither its end nor the node's model time move [s]
        self.wait = wait
        self.signalled: int | None = None  # set by the signal handlers of run_live
        self.holding = False  # a feed hold is under way: signals wait
        self.name = node.rstrip("/")
        ns = self.name.rsplit("/", 1)[0]
        self.last: JointState | None = None
        # depth 1: the newest joint state is the node's model time now (not a queued one)
        self.node.create_subscription(JointState, f"{ns}/joint_states", self._joint, 1)
        self.pub_traj = self.node.create_publisher(JointTrajectory, f"{ns}/joint_trajectory", 10)
        self.pub_force = self.node.create_publisher(WrenchStamped, f"{ns}/cmd_force", 10)
        self.pub_joint = self.node.create_publisher(JointState, f"{ns}/joint_commands", 10)
        self.set_params: Client[SetParameters.Request, SetParameters.Response] = (
            self.node.create_client(SetParameters, f"{self.name}/set_parameters")
        )
        self.get_params: Client[GetParameters.Request, GetParameters.Response] = (
            self.node.create_client(GetParameters, f"{self.name}/get_parameters")
        )
        # every service client is made here and matched before anything is sent: one made at
        # the end of a program, while the node published at 1 kHz, was once not matched within
        # the whole --timeout (the recording could not be stopped)
        self.record_start: Client[Trigger.Request, Trigger.Response] = self.node.create_client(
            Trigger, f"{self.name}/record/start"
        )
        self.record_stop: Client[Trigger.Request, Trigger.Response] = self.node.create_client(
            Trigger, f"{self.name}/record/stop"
        )
        self.services = (self.set_params, self.get_params, self.record_start, self.record_stop)

    def _joint(self, m: JointState) -> None:
        self.last = m

    @property
    def latest(self) -> JointState:
        """The newest joint state (read once the first has arrived: the program waits for it)."""
        assert self.last is not None
        return self.last

    @property
    def now(self) -> float:
        s = self.latest.header.stamp
        t: float = s.sec + s.nanosec * 1e-9
        return t

    def spin_until(
        self, done: Callable[[], bool], what: str, progress: Callable[[], float] | None = None
    ) -> None:
        """Spin until ``done``; LiveError after ``wait`` seconds without it, counted from the
        last change of ``progress`` when it is given (the node's model time: a block longer
        than ``wait`` runs as long as the node runs it)."""
        deadline = time.monotonic() + self.wait
        last = progress() if progress is not None else None
        while not done():
            if self.signalled is not None and not self.holding:
                raise _Signalled(self.signalled)
            self.ex.spin_once(timeout_sec=0.05)
            if progress is not None and progress() != last:
                last, deadline = progress(), time.monotonic() + self.wait
            if time.monotonic() > deadline:
                raise LiveError(
                    f"timed out waiting for {what}: "
                    + (
                        f"the node's model time stood at {last:.3f} s for {self.wait:g} s"
                        if progress is not None
                        else f"nothing within {self.wait:g} s"
                    )
                    + " (--timeout)"
                )

    def spin_until_time(self, t: float, what: str) -> None:
        """Until the node's model time (its joint_states stamp) reaches ``t`` [s], for as long
        as it moves."""
        self.spin_until(lambda: self.now >= t, what, progress=lambda: self.now)

    def wait_for_service(self, client: Client[Any, Any]) -> None:
        """Until ``client`` is matched to its server; LiveError naming what the ROS graph shows
        of the service when it is not."""
        try:
            self.spin_until(client.service_is_ready, f"the service {client.srv_name}")
        except LiveError as exc:
            servers = self.node.count_services(client.srv_name)
            raise LiveError(
                f"{exc}; the ROS graph shows {servers} server(s) of it"
                + (", and this client is matched to none" if servers else "")
            ) from None

    def call(self, client: Client[Any, Any], request: Any) -> Any:
        """The response of ``client``'s service to ``request``."""
        self.wait_for_service(client)
        future = client.call_async(request)
        self.spin_until(future.done, f"an answer from {client.srv_name}")
        return future.result()

    def parameters(self, names: list[str]) -> dict[str, Any]:
        """The node's values of ``names``; LiveError naming those it does not declare (a node
        of this name that is not a feed_axis, or of another version)."""
        res = self.call(self.get_params, GetParameters.Request(names=names))
        values = dict(zip(names, res.values))  # rclpy answers none when one is undeclared
        missing = [n for n in names if values.get(n, ParameterValue()).type == NOT_SET]
        if missing:
            raise LiveError(
                f"{self.name} does not declare the parameter(s) {', '.join(missing)}: "
                "is it a ballscrew_ros feed_axis node?"
            )
        return {n: rclpy.parameter.parameter_value_to_python(v) for n, v in values.items()}

    def close(self) -> None:
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


def _double(name: str, value: float | list[float]) -> Parameter:
    if isinstance(value, list):
        return Parameter(
            name=name,
            value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value
            ),
        )
    return Parameter(
        name=name,
        value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)),
    )


@contextmanager
def _signals_noted(c: _Client) -> Iterator[None]:
    """SIGINT and SIGTERM only note the signal on ``c`` while the program runs (in the main
    thread; elsewhere the process' handlers stay)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def note(signum: int, _frame: FrameType | None) -> None:
        c.signalled = signum

    previous = {sig: signal.signal(sig, note) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _feed_hold(
    c: _Client, joint: str, bag: Path | None, started: bool, where: str, zero: float, signum: int
) -> LiveInterrupted:
    """Stop the axis (velocity 0 at limits.max_acceleration), stop the recording when this
    client started it, and the LiveInterrupted that says where the axis stopped."""
    c.holding = True
    c.wait = HOLD_WAIT
    notes = []
    try:
        c.pub_joint.publish(JointState(name=[joint], velocity=[0.0]))
        c.spin_until(lambda: abs(c.latest.velocity[0]) < STOPPED_SPEED, "the axis to stop")
        notes.append(
            f"the axis stopped at {(c.latest.position[0] - zero) * 1e3:.3f} mm from "
            f"program zero ({c.latest.position[0]:.6f} m)"
        )
        if bag is not None and started:
            stopped = c.call(c.record_stop, Trigger.Request())
            if stopped.success:
                c.spin_until(lambda: (bag / METADATA_FILE).is_file(), f"{bag} to be finalized")
                notes.append(f"the recording {bag} is closed")
            else:
                notes.append(f"the recording {bag} did not stop: {stopped.message}")
        elif bag is not None:
            notes.append(f"the node goes on recording to {bag} (it was recording before)")
    except LiveError as exc:
        notes.append(f"the feed hold did not complete: {exc}")
    name = signal.Signals(signum).name
    return LiveInterrupted(f"{name}: program stopped {where}; " + "; ".join(notes), signum)


def run_live(
    program: Program,
    params: ModelParams,
    out: Path,
    *,
    node: str = "/feed_axis",
    domain_id: int | None = None,
    wait: float = 600.0,
    lead: float = LOAD_LEAD,
) -> LiveRun:
    """Send ``program`` to the running node ``node`` and tabulate its recording; the node must
    be at program zero, its start position (call its ~/reset first). LiveError, ProgramError
    (a LOAD beyond the node's limits.max_force, a program longer than its recording can be read
    back, motion/program.py ``plan_live``: before anything is sent), EnvelopeError (the node's
    model left the physical envelope), LiveInterrupted (SIGINT/SIGTERM: the axis was held)."""
    c = _Client(domain_id, node, wait)
    with _signals_noted(c):
        return _run_live(c, program, params, out, node, lead)


def _run_live(
    c: _Client, program: Program, params: ModelParams, out: Path, node: str, lead: float
) -> LiveRun:
    bag: Path | None = None
    p: dict[str, Any] = {}
    we_started, where, zero = False, "before its first block", math.nan
    try:
        c.spin_until(lambda: c.last is not None, f"{node}'s joint_states")
        for client in c.services:  # every one the program needs, before anything is sent
            c.wait_for_service(client)
        p = c.parameters(
            [
                "start_position",
                "joint_name",
                "servo.max_velocity",
                "servo.max_acceleration",
                "servo.max_jerk",
                "limits.max_speed",
                "limits.max_acceleration",
                "limits.max_force",
                "publish_rate",
                "pose_rate",
            ]
        )
        # the whole program, checked against the node's limits and rates before anything is
        # sent: a program that cannot run is refused with the axis and the recording untouched
        live = plan_live(program, params, p, lead)
        limits, zero, planned = live.limits, live.zero, live.planned
        if abs(c.latest.position[0] - zero) > AT_ZERO:
            raise LiveError(
                f"the axis is at {c.latest.position[0]:.6f} m, program zero (its start "
                f"position) is {zero:.6f} m: call {node}/reset first"
            )
        started = c.call(c.record_start, Trigger.Request())
        named = recording_path(started.message)
        if named is None:  # not recording, and no usable record.path: record into --out
            out.mkdir(parents=True, exist_ok=True)
            res = c.call(
                c.set_params,
                SetParameters.Request(
                    parameters=[
                        Parameter(
                            name="record.path",
                            value=ParameterValue(
                                type=ParameterType.PARAMETER_STRING,
                                string_value=str((out / "bag").absolute()),
                            ),
                        )
                    ]
                ),
            )
            started = c.call(c.record_start, Trigger.Request())
            named = recording_path(started.message)
            if named is None:
                raise LiveError(
                    f"the node cannot record: {started.message} ({res.results[0].reason})"
                )
        bag = Path(named)
        we_started = started.message == STARTED.format(path=named)
        c.spin_until(lambda: c.pub_traj.get_subscription_count() > 0, "joint_trajectory")
        load, t_end = Load(), c.now
        for pb in planned:
            if not pb.points:
                continue
            if pb.block.load != load:
                load = pb.block.load
                res = c.call(
                    c.set_params,
                    SetParameters.Request(
                        parameters=[
                            _double("excitation.amplitude", list(load.amplitude)),
                            _double("excitation.frequency", load.frequency_hz),
                        ]
                    ),
                )
                refused = [r.reason for r in res.results if not r.successful]
                if refused:
                    raise ProgramError(
                        f"line {pb.block.line}: the node refused the load: {refused[0]}"
                    )
                force = WrenchStamped()
                force.wrench.force.x, force.wrench.force.y, force.wrench.force.z = load.force
                c.pub_force.publish(force)
            where = f"in line {pb.block.line} ({pb.block.text})"
            c.pub_traj.publish(trajectory_msg(pb, p["joint_name"]))
            # the node takes it at c.now or a little later: wait a margin past the block
            t_end = c.now + pb.total + END_MARGIN
            c.spin_until_time(t_end, f"the end of line {pb.block.line}")
        where = "after its last block, while the axis settled"
        c.spin_until_time(t_end + SETTLE, "the axis to settle")
        stopped = c.call(c.record_stop, Trigger.Request())
        if not stopped.success:
            raise LiveError(f"the recording did not finalize: {stopped.message}")
        # ~/record/stop answers once the stop is queued; the simulation thread finalizes the
        # bag, and metadata.yaml (written atomically) is the last thing it writes
        c.spin_until(lambda: (bag / METADATA_FILE).is_file(), f"{bag} to be finalized")
    except _Signalled as sig:
        if not p:  # nothing was sent yet: nothing to hold
            raise LiveInterrupted(
                f"{signal.Signals(sig.signum).name}: program stopped before "
                "anything was sent to the node",
                sig.signum,
            ) from None
        raise _feed_hold(c, p["joint_name"], bag, we_started, where, zero, sig.signum) from None
    finally:
        c.close()
    series, starts, first = series_from_bag(bag)
    breach = envelope_breach(series, limits)
    if breach:
        raise EnvelopeError(f"the node's model left the physical envelope: {breach}")
    taken = iter(starts[-sum(1 for pb in planned if pb.points) :])
    block_starts = [next(taken) if pb.points else math.nan for pb in planned]
    ends = [s + pb.total for s, pb in zip(block_starts, planned) if pb.points]
    run = tabulate(planned, block_starts, series, zero, (max(ends) - first) if ends else 0.0)
    return LiveRun(run, bag, planned)
