# SPDX-License-Identifier: Apache-2.0
"""Commands into a :class:`Session` at output-period boundaries, shared by the node and replay.

At each boundary the simulation thread hands over what arrived since the last one — command
messages as received (with the receive time their stamp is checked against), a new set of
run-time settings, a reset request — and the driver applies them in that order: reset, settings,
then each message checked with the settings now in force (the latest valid one wins). Because
replay feeds the same hand-overs from a bag through the same code, it applies every command at
the boundary where the live node applied it. No node, no publishing, no ROS import: the
messages are read by their fields (axis/commands.py), rclpy's and rosbags' alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from ballscrew_ros.axis.commands import (
    CommandRejected,
    force_command,
    joint_command,
    position_command,
    torque_command,
    trajectory_command,
    velocity_command,
)
from ballscrew_ros.axis.setpoints import SetpointStream, StreamSettings
from ballscrew_ros.axis.settings import Settings
from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.types import decode_cdr
from ballscrew_ros.operating_point import Load
from ballscrew_ros.session import (
    POSITION,
    STREAM,
    TORQUE,
    TRAJECTORY,
    VELOCITY,
    AxisCommand,
    Samples,
    Session,
    periods_ns,
)

CMD_VEL = "cmd_vel"
CMD_FORCE = "cmd_force"
CMD_POSITION = "cmd_position"
JOINT_COMMANDS = "joint_commands"
JOINT_TRAJECTORY = "joint_trajectory"
#: every command kind (topic role), as received, recorded and replayed
COMMAND_KINDS = (CMD_VEL, CMD_FORCE, CMD_POSITION, JOINT_COMMANDS, JOINT_TRAJECTORY)
#: a joint_commands position stream older than this gives no velocity estimate [s]
STREAM_GAP = 0.1


@dataclass(frozen=True)
class Received:
    """A command message as received: ``receive_ns`` on the clock of the output stamps (origin +
    model time when it was taken), ``node_ns`` on the node clock (ROS time) then, or None on
    /clock (where the two are one). Its stamp is fresh within command_max_age of the span
    between the two: a command stamped with the twin's own latest stamp, and one stamped with
    another node's ROS time, while the model lags (:meth:`window`)."""

    kind: str  # one of COMMAND_KINDS
    #: the message object (rclpy's, rosbags'), or its CDR bytes as the node takes it and a bag
    #: holds it, of the ROS type ``msgtype``
    msg: Any
    receive_ns: int
    node_ns: int | None = None
    msgtype: str = ""

    def message(self) -> Any:
        """The message as the checks read it: CDR bytes read with rosbags' types (as replay
        read the bag before the node took bytes too: node and replay decode alike); a
        trajectory's bytes as they are (axis/trajectory_message.py reads them).
        CommandRejected for bytes that are not such a message."""
        if self.kind == JOINT_TRAJECTORY or not isinstance(self.msg, bytes):
            return self.msg
        try:
            return decode_cdr(self.msg, self.msgtype)
        except BagError as exc:
            raise CommandRejected(str(exc)) from None

    def window(self, max_age: float) -> tuple[float, float]:
        """(now, max_age) [s] for the stamp checks (a stamp within max_age of now): the span's
        centre and max_age widened by half the span; max_age 0 (off) stays off."""
        if max_age <= 0.0 or self.node_ns is None:
            return self.receive_ns * 1e-9, max_age
        lo, hi = sorted((self.receive_ns, self.node_ns))
        return (lo + hi) * 0.5e-9, max_age + (hi - lo) * 0.5e-9


@dataclass
class Handover:
    """What arrived during one output period."""

    received: list[Received] = field(default_factory=list)
    settings: Settings | None = None
    reset: bool = False


@dataclass(frozen=True)
class Rejection:
    received: Received
    reason: str


class AxisDriver:
    """The session plus the held command values; stamps are model time, continuous over resets:
    integer ns = output periods since the start (``steps``) × the output period, never a float
    sum, so every stamp lies on the output grid.

    The motion mode is the last valid motion command's: cmd_vel (and a velocity-only
    joint_commands) → velocity mode; cmd_position and a joint_commands position → position mode
    (ruckig); joint_trajectory → trajectory mode. A joint_commands position stream without
    velocities arrives at the velocity estimated from its last two positions (their model
    times), so a 100 Hz stream is followed smoothly rather than stopped at every sample; when no
    sample follows within 1.5 of the stream's interval, the last one becomes a stop there.
    """

    def __init__(
        self,
        session: Session,
        settings: Settings,
        frame_id: str,
        joint_name: str = "feed_axis_joint",
        motor_joint_name: str = "",
        stream_stop_after: float = 3.0,
    ) -> None:
        self.session = session
        self.frame_id = frame_id
        self.joint_name = joint_name
        #: servo mode's motor joint: joint_commands effort for it is a torque command
        self.motor_joint_name = motor_joint_name
        #: servo mode: a joint_commands position stream goes through the fine interpolator
        self.stream_stop_after = stream_stop_after
        self._setpoints: SetpointStream | None = None
        #: the motion of the command (mode, position, target velocity, trajectory, torque); the
        #: command sent is it with the driver's feed velocity and load
        self.motion = AxisCommand(mode=VELOCITY)
        #: the last joint_commands position: (model time, position, interval to the one before)
        self._stream: tuple[float, float, float] | None = None
        self.travel = session.limits
        self.settings = settings
        self.velocity = session.command.feed_velocity
        self.force = session.command.load.force
        self.steps = 0
        self.last_velocity_time = 0.0
        self._row = Samples.empty(1)  # each period's outputs (see advance)
        self._use(settings)
        self._command(velocity_fresh=False)

    @property
    def model_time_ns(self) -> int:
        return periods_ns(self.steps, self.session.output_period)

    @property
    def model_time(self) -> float:
        return self.model_time_ns * 1e-9

    def _use(self, settings: Settings) -> None:
        self.settings = settings
        self.session.limits = settings.limits(self.travel)

    def _command(self, velocity_fresh: bool) -> None:
        s, m = self.settings, self.motion
        load = Load.from_hz(self.force, s.amplitude, s.frequency)  # the parameters are in Hz
        self.session.set_command(
            replace(m, feed_velocity=self.velocity, load=load), velocity_fresh=velocity_fresh
        )

    @property
    def commanded_position(self) -> float:
        """The position target of the mode in force [m] (the nut position in velocity mode)."""
        m = self.motion
        if m.mode == POSITION:
            return m.position
        if m.mode == TRAJECTORY:
            return m.trajectory[-1].position
        return self.session.nut_position

    def cannot_stop(self, settings: Settings) -> str:
        """Why ``settings`` cannot take effect now (the axis could not stop inside the travel
        at its limits), or ''."""
        reason = settings.limits(self.travel).cannot_stop(
            self.session.feed_position, self.session.state.feed_velocity
        )
        return f"refused: {reason}" if reason else ""

    def _joint(self, msg: Any, now: float, max_age: float) -> None:
        drive = self.session.model.drive
        torque = (
            torque_command(msg, self.motor_joint_name, now, max_age, drive.torque_limit)
            if drive is not None
            else None
        )
        if torque is not None:
            self.motion, self._stream = AxisCommand(mode=TORQUE, torque=torque), None
            return
        lim = self.session.limits
        if drive is not None:
            c = joint_command(msg, self.joint_name, now, max_age, lim)
            if c.position is not None:
                self._stream_sample(c.position)
                return
        self._setpoints = None
        c = joint_command(msg, self.joint_name, now, max_age, lim)
        t = self.session.t
        if c.position is None:
            assert c.velocity is not None  # joint_command refuses an entry with neither
            self.velocity, self.motion = c.velocity, AxisCommand(mode=VELOCITY)
            self._stream = None
            return
        velocity, last = c.velocity, self._stream
        if velocity is None and last is not None and last[0] == t:  # two in one period
            velocity = self.motion.target_velocity
        elif velocity is None:
            velocity = (
                (c.position - last[1]) / (t - last[0])
                if last is not None and t - last[0] <= STREAM_GAP
                else 0.0
            )
        if last is None or last[0] != t:
            gap = t - last[0] if last is not None and t - last[0] <= STREAM_GAP else STREAM_GAP
            self._stream = (t, c.position, gap)
        self.motion = AxisCommand(mode=POSITION, position=c.position, target_velocity=velocity)

    def _stream_sample(self, position: float) -> None:
        """Servo mode: a joint_commands position joins the fine interpolator's stream (a new
        stream starts at rest where the session's set-point goes on from)."""
        t = self.session.t
        if self._setpoints is None or self.motion.mode != STREAM:
            profile = self.settings.profile
            self._setpoints = SetpointStream(
                StreamSettings(
                    stop_after=self.stream_stop_after,
                    deceleration=profile.acceleration,
                    max_velocity=profile.velocity,
                ),
                self.session.set_point_start(STREAM)[0],
                t,
            )
        self._setpoints.push(t, position)
        self.motion, self._stream = AxisCommand(mode=STREAM, position=position), None

    def handover(self, h: Handover) -> list[Rejection]:
        """Apply what arrived; the messages that were not applied, with the reason."""
        if h.reset:
            self.session.reset()
            self.velocity = self.session.command.feed_velocity
            self.force = self.session.command.load.force
            self.motion, self._stream = AxisCommand(mode=VELOCITY), None
            self.last_velocity_time = self.model_time
        if h.settings is not None:
            self._use(h.settings)
        s = self.settings
        lim = self.session.limits
        fresh = False
        rejected = []
        for r in h.received:
            now, max_age = r.window(s.command_max_age)
            try:
                msg = r.message()
                if r.kind == CMD_VEL:
                    self.velocity = velocity_command(msg, self.frame_id, now, max_age, s.max_speed)
                    self.motion, self._stream = AxisCommand(mode=VELOCITY), None
                    fresh = True
                elif r.kind == CMD_FORCE:
                    force = force_command(msg, self.frame_id, now, max_age, s.max_force)
                    try:  # servo mode: no more than the motor holds
                        self.session.check_load(force)
                    except ValueError as exc:
                        raise CommandRejected(f"wrench.force.z: {exc}") from None
                    self.force = force
                elif r.kind == CMD_POSITION:
                    self.motion = AxisCommand(
                        mode=POSITION,
                        position=position_command(msg, self.frame_id, now, max_age, lim),
                    )
                    self._stream = None
                elif r.kind == JOINT_COMMANDS:
                    self._joint(msg, now, max_age)
                    fresh = self.motion.mode == VELOCITY
                else:
                    self.motion = AxisCommand(
                        mode=TRAJECTORY,
                        trajectory=trajectory_command(
                            msg, self.joint_name, now, max_age, lim, r.receive_ns
                        ),
                        trajectory_start=self.session.t,
                    )
                    self._stream = None
            except CommandRejected as exc:
                rejected.append(Rejection(r, str(exc)))
        stream, m = self._stream, self.motion
        stream_ended = (
            stream is not None
            and m.mode == POSITION
            and m.target_velocity != 0.0
            and self.session.t - stream[0] > 1.5 * stream[2]
        )
        if stream_ended:
            self.motion = AxisCommand(mode=POSITION, position=m.position)
        if h.reset or h.settings is not None or len(rejected) < len(h.received) or stream_ended:
            self._command(velocity_fresh=fresh)
        if fresh:
            self.last_velocity_time = self.model_time
        return rejected

    def advance(self) -> tuple[Samples, int]:
        """One output period: its sample row and its stamp [ns of model time]. The row is the
        driver's own, overwritten by the next period (the node and replay are done with it by
        then; copy it to keep it)."""
        if self._setpoints is not None and self.motion.mode == STREAM:
            sp = self._setpoints.sample(self.session.t + self.session.output_period)
            self.motion = AxisCommand(mode=STREAM, position=sp.position)
            self._command(velocity_fresh=False)
        out = self.session.advance(1, self._row)
        self.steps += 1
        return out, self.model_time_ns
