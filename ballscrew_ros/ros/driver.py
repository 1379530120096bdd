"""Commands into a :class:`Session` at output-period boundaries, shared by the node and replay.

At each boundary the simulation thread hands over what arrived since the last one — command
messages as received (with the receive time their stamp is checked against), a new set of
run-time settings, a reset request — and the driver applies them in that order: reset, settings,
then each message checked with the settings now in force (the latest valid one wins). Because
replay feeds the same hand-overs from a bag through the same code, it applies every command at
the boundary where the live node applied it. No node, no publishing; message classes only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ballscrew_ros.ros.convert import CommandRejected, force_command, velocity_command
from ballscrew_ros.ros.settings import Settings
from ballscrew_ros.session import AxisCommand, Samples, Session

CMD_VEL = "cmd_vel"
CMD_FORCE = "cmd_force"


@dataclass(frozen=True)
class Received:
    """A command message as received; ``receive_ns`` is the time its stamp is checked against
    (the clock of the output stamps: ROS time of the run's start + model time)."""

    kind: str          # CMD_VEL or CMD_FORCE
    msg: Any
    receive_ns: int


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
    sum, so every stamp lies on the output grid."""

    def __init__(self, session: Session, settings: Settings, frame_id: str) -> None:
        self.session = session
        self.frame_id = frame_id
        self.travel = session.limits
        self.settings = settings
        self.velocity = session.command.feed_velocity
        self.force = session.command.force
        self.steps = 0
        self.last_velocity_time = 0.0
        self._use(settings)
        self._command(velocity_fresh=False)

    @property
    def model_time_ns(self) -> int:
        return round(self.steps * self.session.output_period * 1e9)

    @property
    def model_time(self) -> float:
        return self.model_time_ns * 1e-9

    def _use(self, settings: Settings) -> None:
        self.settings = settings
        self.session.limits = settings.limits(self.travel)

    def _command(self, velocity_fresh: bool) -> None:
        s = self.settings
        self.session.set_command(AxisCommand(feed_velocity=self.velocity, force=self.force,
                                             amplitude=s.amplitude, omega=s.omega),
                                 velocity_fresh=velocity_fresh)

    def handover(self, h: Handover) -> list[Rejection]:
        """Apply what arrived; the messages that were not applied, with the reason."""
        if h.reset:
            self.session.reset()
            self.velocity = self.session.command.feed_velocity
            self.force = self.session.command.force
            self.last_velocity_time = self.model_time
        if h.settings is not None:
            self._use(h.settings)
        s = self.settings
        fresh = False
        rejected = []
        for r in h.received:
            now = r.receive_ns * 1e-9
            try:
                if r.kind == CMD_VEL:
                    self.velocity = velocity_command(r.msg, self.frame_id, now,
                                                     s.command_max_age, s.max_speed)
                    fresh = True
                else:
                    self.force = force_command(r.msg, self.frame_id, now,
                                               s.command_max_age, s.max_force)
            except CommandRejected as exc:
                rejected.append(Rejection(r, str(exc)))
        if h.reset or h.settings is not None or len(rejected) < len(h.received):
            self._command(velocity_fresh=fresh)
        if fresh:
            self.last_velocity_time = self.model_time
        return rejected

    def advance(self) -> tuple[Samples, int]:
        """One output period: its sample row and its stamp [ns of model time]."""
        out = self.session.advance(1)
        self.steps += 1
        return out, self.model_time_ns
