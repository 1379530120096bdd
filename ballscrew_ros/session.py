# SPDX-License-Identifier: Apache-2.0
"""A run of the virtual axis: commands in, decimated states out.

The one place where parameters, model, servo and integrator meet; the ROS node, the offline
simulator, replay and the studies all drive a :class:`Session` and never the physics directly.
Time is model time throughout (s); a command takes effect at the next output period.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ballscrew_ros.axis.cascade import (
    POSITION_LOOP,
    TORQUE_LOOP,
    VELOCITY_LOOP,
    CascadeServo,
    CascadeSettings,
)
from ballscrew_ros.errors import CommandError
from ballscrew_ros.model.build import N_DOF, build_model, check_physical
from ballscrew_ros.model.drive import MOTOR, NUT
from ballscrew_ros.model.dynamics import (
    DampingCoefficients,
    axis_matrices,
    damping_coefficients,
    drive_external_force,
    external_force,
)
from ballscrew_ros.motion.profile import PositionProfile
from ballscrew_ros.motion.trajectory import LOOKAHEAD, Trajectory, TrajectoryPoint, check_points
from ballscrew_ros.node_settings import default_cascade, node_defaults, node_profile
from ballscrew_ros.operating_point import DEFAULT_POSITION, Load
from ballscrew_ros.params import TRAVEL_MARGIN, ModelParams, ParameterError, nut_half_length
from ballscrew_ros.servo import ProfileLimits, ServoLimits, feed_acceleration, travel_guard
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND, StepBackend, make_backend
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.solvers.newmark import (
    BlockLoad,
    DriveCycles,
    IntegratorState,
    initial_acceleration,
)
from ballscrew_ros.solvers.static import static_equilibrium

#: set-point speed below which a velocity command of 0 has come to rest [m/s] (servo mode:
#: the ramp's last step leaves a rounding residue, not an exact 0)
STANDSTILL_SPEED = 1e-12
#: ξ change after which M and K_s are rebuilt for the new nut position.
XI_REBUILD = 1e-4
#: the most output a run keeps in memory (the samples; concatenating them needs twice that)
MAX_SAMPLE_BYTES = 1 << 30
#: the most Newmark steps a run may take (about a day on the fast path): beyond it the duration
#: or the step is a typo, and a step count this large no longer fits the kernels' integers
MAX_STEPS = 10**11


@dataclass
class Samples:
    """Decimated outputs, one row per output period (SI units)."""

    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    nut_position: np.ndarray = field(default_factory=lambda: np.zeros(0))  # m from the fixed end
    feed_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))  # m/s
    feed_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(0))  # m/s²
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, N_DOF)))
    v: np.ndarray = field(default_factory=lambda: np.zeros((0, N_DOF)))
    a: np.ndarray = field(default_factory=lambda: np.zeros((0, N_DOF)))
    contact_force: np.ndarray = field(default_factory=lambda: np.zeros((0, N_DOF)))
    loaded_balls: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    axial_load: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    mean_contact_angle: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    iterations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    external_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: bit 0 speed, 1 travel, 2 timeout
    limited: np.ndarray = field(default_factory=lambda: np.zeros(0))
    setpoint: np.ndarray = field(default_factory=lambda: np.zeros(0))  # commanded position [m]
    # the drive (servo mode; in kinematic mode the rigid screw's angle and speed, torque 0)
    motor_angle: np.ndarray = field(default_factory=lambda: np.zeros(0))  # θ_m [rad]
    motor_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))  # θ̇_m [rad/s]
    motor_torque: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [N m]
    velocity_error: np.ndarray = field(default_factory=lambda: np.zeros(0))  # ω* − ω [rad/s]
    torque_saturated: np.ndarray = field(default_factory=lambda: np.zeros(0))  # 1 = at the limit
    #: the drive DOFs (θ_m, θ_n) as absolute rotations from the start [rad], their rates
    #: [rad/s] and accelerations [rad/s²] (servo mode; zeros in kinematic mode)
    drive_q: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    drive_v: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    drive_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def __len__(self) -> int:
        return int(self.t.size)

    def following_error(self) -> np.ndarray:
        """Commanded minus actual travel [m]: the set-point less the joint position (nut
        position plus the worktable's dynamic displacement z_w), as joint_states reports it."""
        error: np.ndarray = self.setpoint - (self.nut_position + self.q[:, 2])
        return error

    @staticmethod
    def empty(n: int) -> Samples:
        """n rows to fill (zeros)."""
        return Samples(**{name: np.zeros((n, *row)) for name, row in _row_shapes().items()})

    @staticmethod
    def concat(parts: list[Samples]) -> Samples:
        if not parts:
            return Samples()
        return Samples(
            **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Samples)}
        )


@functools.cache
def _row_shapes() -> dict[str, tuple[int, ...]]:
    """The shape of one row of each Samples field (once: the node makes a Samples per period)."""
    blank = Samples()
    return {f.name: getattr(blank, f.name).shape[1:] for f in fields(Samples)}


#: the bytes of one Samples row
SAMPLE_ROW_BYTES: int = sum(column.nbytes for column in vars(Samples.empty(1)).values())


def periods_ns(periods: int, output_period: float) -> int:
    """Model time [ns] after ``periods`` output periods of ``output_period`` [s]: their count ×
    the period, never a float sum of steps (the stamps lie on the output grid)."""
    return round(periods * output_period * 1e9)


def max_run_duration(period: float, dt: float) -> float:
    """The longest run [s] whose samples at the output ``period`` [s] fit MAX_SAMPLE_BYTES and
    whose Newmark steps ``dt`` [s] stay within MAX_STEPS."""
    return min(MAX_SAMPLE_BYTES / SAMPLE_ROW_BYTES * period, MAX_STEPS * dt)


VELOCITY, POSITION, TRAJECTORY, TORQUE = "velocity", "position", "trajectory", "torque"
STREAM = "stream"
#: the command modes servo mode follows with its position loop
POSITION_LOOP_MODES = (POSITION, TRAJECTORY, STREAM)


@dataclass(frozen=True)
class AxisCommand:
    """What the axis is told to do (SI): the ``load`` on the worktable (F_0 + A sin ωt, F_0 and
    A [N], ω [rad/s]; by default none), and the motion in one of these modes:

    - ``velocity``: feed velocity target [m/s], acceleration-limited (``limits.*``);
    - ``position``: move the nut to ``position`` [m from the fixed end], arriving at
      ``target_velocity`` [m/s] (0 for a stop; a joint_commands stream sets it), with the
      jerk-, acceleration- and velocity-limited profile (ruckig, ``limits.profile``);
    - ``trajectory``: follow ``trajectory`` (times from ``trajectory_start``, model time [s]);
    - ``torque`` (servo mode only): the motor torque ``torque`` [N m], bypassing the loops,
      within drive.torque_limit; the travel guard still stops the axis inside the soft limits;
    - ``stream`` (servo mode only): the set-point moves linearly to ``position`` over the next
      output period (a fine interpolator's output, axis/setpoints.py, one period at a time).
    """

    feed_velocity: float = 0.0
    load: Load = Load()
    mode: str = VELOCITY
    position: float = 0.0
    target_velocity: float = 0.0
    trajectory: Sequence[TrajectoryPoint] = ()
    trajectory_start: float = 0.0
    torque: float = 0.0

    def check(self) -> None:
        """CommandError naming a value that is not finite, a negative ω or an unknown mode."""
        for name, value in (
            ("feed_velocity", self.feed_velocity),
            ("omega", self.load.omega),
            ("position", self.position),
            ("target_velocity", self.target_velocity),
            ("trajectory_start", self.trajectory_start),
            ("torque", self.torque),
            *((f"force[{i}]", x) for i, x in enumerate(self.load.force)),
            *((f"amplitude[{i}]", x) for i, x in enumerate(self.load.amplitude)),
        ):
            if not math.isfinite(value):
                raise CommandError(f"command {name} = {value!r} is not finite")
        if self.load.omega < 0:
            raise CommandError(f"command omega = {self.load.omega:g} rad/s must be ≥ 0")
        if self.mode not in (VELOCITY, POSITION, TRAJECTORY, TORQUE, STREAM):
            raise CommandError(
                f"command mode = {self.mode!r} is not one of {VELOCITY}, "
                f"{POSITION}, {TRAJECTORY}, {TORQUE}, {STREAM}"
            )


#: the command before the initial one is set (so the first set_command sees a change)
VELOCITY_HOLD = AxisCommand()


class OffTheScrewError(ConvergenceError):
    """Servo mode: the nut left the screw (its end past the screw's end); the model has no
    state there, so the run stops as on a Newton failure (the node: model stopped, ~/reset)."""


def default_limits(
    params: ModelParams,
    max_speed: float | None = None,
    max_acceleration: float | None = None,
    command_timeout: float = 0.0,
    profile: ProfileLimits | None = None,
    node: Mapping[str, Any] | None = None,
) -> ServoLimits:
    """Soft travel limits from the screw and nut lengths: the nut's ends stay TRAVEL_MARGIN
    inside the screw. The speed, acceleration and planned-motion limits not given are the
    node's (limits.*, servo.* of the parameter values ``node``, default the shipped
    config/feed_axis.yaml's; servo.* capped at limits.* as the node caps them); the command
    timeout is off unless given, as an offline run holds its command (the node's
    command_timeout is for a stream of commands)."""
    if node is None:
        node = node_defaults()
    g = params.geometry
    nut_end = nut_half_length(g)
    return ServoLimits(
        max_speed=node["limits.max_speed"] if max_speed is None else max_speed,
        max_acceleration=(
            node["limits.max_acceleration"] if max_acceleration is None else max_acceleration
        ),
        travel_min=nut_end + TRAVEL_MARGIN,
        travel_max=g.screw_length - nut_end - TRAVEL_MARGIN,
        command_timeout=command_timeout,
        profile=profile or node_profile(node),
    )


class Session:
    """One run of the virtual axis, from the static equilibrium at the start position.

    ``command`` is held from t = 0; its feed velocity is already reached at t = 0 (the axis
    starts moving at speed, as in the paper's runs). ``fixed_position`` holds ξ constant however
    far the nut travels (the paper's assumption); by default ξ follows the travel.
    ``axial_weight`` [N] is a constant force along z on the worktable on top of the command's
    F_0: the table weight m·g_z of a vertical axis (the node's ``axis.gravity_axial``).
    Parameters that describe no screw the model can run (a ball count the loaded turns do not
    hold, a preload beyond the contact's static rating) are a ParameterError (check_physical);
    ``physical_check=False`` skips it for a fit that brackets a value and only takes the
    linearised state (analysis/calibrate.py), never for a run.

    With ``drive.model = servo`` the motor drives: the commands make a set-point stream (the
    same velocity ramp, ruckig profile and trajectories, run on the set-point's own state) that
    the cascade servo (axis/cascade.py, ``cascade``: default the node's servo.*) follows at its
    cycle, and the nut travel is the screw's rotation at the nut.
    """

    def __init__(
        self,
        params: ModelParams,
        *,
        position: float = DEFAULT_POSITION,
        output_period: float = 1e-3,
        limits: ServoLimits | None = None,
        backend: str = DEFAULT_BACKEND,
        command: AxisCommand = AxisCommand(),
        fixed_position: bool = False,
        axial_weight: float = 0.0,
        physical_check: bool = True,
        cascade: CascadeSettings | None = None,
    ) -> None:
        if not 0.0 < position < 1.0:
            raise ParameterError(f"position (ξ) = {position:g} is out of range (0, 1)")
        dt = params.integrator.dt
        steps = output_period / dt
        if output_period <= 0 or abs(steps - round(steps)) > 1e-6 * steps or round(steps) < 1:
            raise ParameterError(
                f"output_period = {output_period:g} s must be a whole multiple of "
                f"integrator.dt = {dt:g} s"
            )
        self.params = params
        self.model = build_model(params)
        if physical_check:
            check_physical(self.model)
        self.backend: StepBackend = make_backend(self.model, backend)
        self.steps_per_output = int(round(steps))
        self.output_period = self.steps_per_output * dt
        self.start_position = position
        self.limits = limits or default_limits(params)
        self.damping: DampingCoefficients = damping_coefficients(self.model, position)
        command.check()
        self._initial_command = command
        self.fixed_position = fixed_position
        # the table's weight along the screw (m g_z, a vertical axis): always on, added to F_0
        self.weight = np.array([0.0, 0.0, float(axial_weight)])
        self.profile = PositionProfile(self.output_period)
        self.lookahead = max(1, round(LOOKAHEAD / self.output_period)) * self.output_period
        self.cascade: CascadeServo | None = None
        if self.model.drive is not None:
            self.cascade = self._make_cascade(cascade or default_cascade())
        elif cascade is not None:
            raise ParameterError(
                "servo settings given, but drive.model is kinematic (set drive.model=servo)"
            )
        self.reset()

    def _make_cascade(self, settings: CascadeSettings) -> CascadeServo:
        """The drive's cascade; its cycle a whole number of Newmark steps dividing the period."""
        dt = self.params.integrator.dt
        steps = settings.cycle / dt
        per_period = self.output_period / settings.cycle
        if (
            round(steps) < 1
            or abs(steps - round(steps)) > 1e-6 * steps
            or abs(per_period - round(per_period)) > 1e-6 * per_period
        ):
            raise ParameterError(
                f"servo.cycle = {settings.cycle:g} s must be a whole multiple of "
                f"integrator.dt = {dt:g} s and divide the output period "
                f"{self.output_period:g} s"
            )
        self.steps_per_cycle = int(round(steps))
        self.cycles_per_output = int(round(per_period))
        drive = self.model.drive
        assert drive is not None
        return CascadeServo(
            settings,
            drive.lead_per_rad,
            drive.total_inertia(self.params.geometry.table_mass),
            drive.torque_limit,
        )

    # -- state ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the static equilibrium at the start position, t = 0, with the initial command."""
        self.command = VELOCITY_HOLD
        self.command_time = 0.0
        self.held_acceleration = 0.0  # the feed acceleration of the last period
        self._trajectory: Trajectory | None = None
        self.matrices = axis_matrices(self.model, self.start_position, self.damping)
        self.limit_stop = False  # servo torque mode: the travel guard took over
        self.standstill_hold = False  # servo velocity mode at rest: position loop
        if self.cascade is not None:
            self._reset_drive()
        else:
            f_e = external_force(
                np.array(self._initial_command.load.force) + self.weight,
                np.zeros(3),
                0.0,
                0.0,
                self.params.geometry.table_mass,
            )
            q0 = static_equilibrium(self.model, self.matrices, f_e, nut_position=self.origin).q
            v0 = np.zeros(N_DOF)
            a0 = initial_acceleration(self.model, self.matrices, q0, v0, 0.0, f_e, self.origin)
            start_velocity = (
                self._initial_command.feed_velocity
                if self._initial_command.mode == VELOCITY
                else 0.0
            )
            self.state = IntegratorState(
                t=0.0,
                q=q0,
                v=v0,
                a=a0,
                ball_phase=0.0,
                excitation_phase=0.0,
                travel=0.0,
                feed_velocity=start_velocity,
                origin=self.origin,
            )
        # the set-point stream's own state (servo mode; kinematic mode: the nominal motion)
        self.reference_position = self.origin
        self.reference_velocity = 0.0
        self.set_command(self._initial_command, velocity_fresh=False)

    def _reset_drive(self) -> None:
        """Servo mode's start: at rest in the static equilibrium under the initial load with the
        motor held at θ_m = 0 by its holding torque (the screw twisted by p F_z), the cascade
        preset to that torque."""
        drive, cascade = self.model.drive, self.cascade
        assert drive is not None and cascade is not None
        table = np.array(self._initial_command.load.force) + self.weight
        f_e = drive_external_force(table, drive.lead_per_rad, 0.0, (0.0, 0.0))
        q0 = static_equilibrium(self.model, self.matrices, f_e, nut_position=self.origin).q
        holding = float((self.matrices.full_stiffness() @ q0)[MOTOR])
        f_e[MOTOR] = holding
        v0 = np.zeros(self.model.n_dof)
        a0 = initial_acceleration(self.model, self.matrices, q0, v0, 0.0, f_e, self.origin)
        contact = self.backend.contact(q0, 0.0, 0.0, self.origin)
        self.state = IntegratorState(
            t=0.0,
            q=q0,
            v=v0,
            a=a0,
            ball_phase=0.0,
            excitation_phase=0.0,
            travel=drive.lead_per_rad * q0[NUT],
            feed_velocity=0.0,
            axial_force=float(contact.force[2]),
            origin=self.origin,
        )
        cascade.preset(holding)

    @property
    def t(self) -> float:
        return self.state.t

    @property
    def origin(self) -> float:
        """The nut centre at travel 0, from the fixed end [m]: the start position (the lead
        error is read at origin + travel, also with ``fixed_position``: the nut still rides
        the thread)."""
        return self.start_position * self.params.geometry.screw_length

    @property
    def nut_position(self) -> float:
        """Nut centre from the fixed end [m] (the start position when ``fixed_position``)."""
        travel = 0.0 if self.fixed_position else self.state.travel
        return self.origin + travel

    @property
    def feed_position(self) -> float:
        """The servo's position: nut centre from the fixed end from the travel [m] (also with
        ``fixed_position``, where only the matrices stay at the start)."""
        return self.origin + self.state.travel

    @property
    def xi(self) -> float:
        """ξ = z_nut / L."""
        return self.nut_position / self.params.geometry.screw_length

    @property
    def holding_force(self) -> float:
        """Servo mode: the largest axial load on the worktable the motor holds at its torque
        limit, T_max / p with p = P_h/2π (the lead coupling T = F·P_h/2π) [N]; inf in kinematic
        mode, whose nut motion is imposed."""
        drive = self.model.drive
        return math.inf if drive is None else drive.torque_limit / drive.lead_per_rad

    def check_load(self, force: tuple[float, float, float]) -> None:
        """CommandError when the axial load (``force`` z plus the table's weight) exceeds
        holding_force: the motor would be back-driven at its torque limit and run the table
        past its travel off the screw (the model has no end stop: a real axis' following-error
        alarm and brake, or its hard stop, would end that)."""
        axial = float(force[2]) + float(self.weight[2])
        if abs(axial) > self.holding_force:
            drive = self.model.drive
            assert drive is not None
            raise CommandError(
                f"axial load {axial:.6g} N exceeds what the drive holds at its torque limit: "
                f"drive.torque_limit {drive.torque_limit:g} N·m / (P_h/2π = "
                f"{drive.lead_per_rad * 1e3:.6g} mm/rad) = {self.holding_force:.6g} N (raise "
                "drive.torque_limit or lower the load)"
            )

    # -- commands ---------------------------------------------------------------------------
    def set_command(self, command: AxisCommand, velocity_fresh: bool = True) -> None:
        """Hold a new command from now on; ``velocity_fresh`` restarts the command timeout.
        A trajectory other than the one followed starts now (its trajectory_start must be
        now) from the axis' state. CommandError names what is wrong (then nothing changes)."""
        command.check()
        lim = self.limits
        self.check_load(command.load.force)
        if command.mode == POSITION and not lim.travel_min <= command.position <= lim.travel_max:
            raise CommandError(
                f"target position {command.position:.9g} m is outside the soft "
                f"travel limits [{lim.travel_min:.6f}, {lim.travel_max:.6f}] m"
            )
        if command.mode == TRAJECTORY and (
            self.command.mode != TRAJECTORY
            or command.trajectory != self.command.trajectory
            or command.trajectory_start != self.command.trajectory_start
        ):
            check_points(command.trajectory, lim)
            if abs(command.trajectory_start - self.state.t) > 1e-12:
                raise CommandError(
                    f"trajectory_start = {command.trajectory_start:.9f} s: a new "
                    f"trajectory starts now ({self.state.t:.9f} s)"
                )
            self._trajectory = Trajectory(
                command.trajectory,
                self.state.t,
                (*self.set_point_start(TRAJECTORY), self.held_acceleration),
            )
        if command.mode in (TORQUE, STREAM) and self.cascade is None:
            raise CommandError(
                f"{command.mode} commands need drive.model = servo (the kinematic "
                "axis has no motor)"
            )
        if command.mode == STREAM and not lim.travel_min <= command.position <= lim.travel_max:
            raise CommandError(
                f"stream set-point {command.position:.9g} m is outside the soft "
                f"travel limits [{lim.travel_min:.6f}, {lim.travel_max:.6f}] m"
            )
        if command.mode != VELOCITY and self.command.mode == VELOCITY:
            self.profile.acceleration = self.held_acceleration
        if self.cascade is not None and command.mode != self.command.mode:
            self.reference_position, self.reference_velocity = self.set_point_start(command.mode)
        if not (command.mode == TORQUE and self.limit_stop and self._toward_limit(command)):
            self.limit_stop = False
        self.command = command
        if velocity_fresh:
            self.command_time = self.state.t

    def set_point_start(self, mode: str) -> tuple[float, float]:
        """Where the set-point of a new command in ``mode`` starts: position [m], velocity [m/s].
        Kinematic mode: the nut's motion. Servo mode: so that the drive changes loops without a
        jump (bumpless transfer). A position-loop command after a position-loop one (or after
        the standstill hold) goes on from that set-point, its following error kept; one after
        the velocity or torque loop starts ahead of the feedback by the following error its
        loop needs at the axis' speed v, e = (1 − k_v) v / K_v, so that its first speed demand
        K_v e + k_v v is the speed the axis has (from the feedback itself, the demand would
        drop to k_v v and the drive brake at its torque limit, then surge to catch up). The
        velocity and torque loops start from the feedback at the axis' speed."""
        v = self.state.feed_velocity
        if self.cascade is None:
            return self.feed_position, v
        if mode in (VELOCITY, TORQUE):
            return self._position_feedback(), v
        if self.command.mode in POSITION_LOOP_MODES or self.standstill_hold:
            return self.reference_position, self.reference_velocity
        s = self.cascade.settings
        return self._position_feedback() + (1.0 - s.velocity_feedforward) * v / s.kv, v

    @property
    def joint_position(self) -> float:
        """The worktable's position as joint_states reports it: nut position + z_w [m]."""
        return self.nut_position + float(self.state.q[2])

    def _motion(self) -> tuple[float, float, int]:
        """The feed acceleration over the next period, the set-point at its end (NaN in velocity
        mode: the nominal nut position) and the limit bits (Samples.limited). Kinematic mode:
        of the nut's imposed motion; servo mode: of the set-point stream's own state."""
        state, period, lim = self.state, self.output_period, self.limits
        c = self.command
        if self.cascade is None:
            p, v = self.feed_position, state.feed_velocity
        else:
            p, v = self.reference_position, self.reference_velocity
        if c.mode == TORQUE:
            return 0.0, math.nan, 0
        if c.mode == STREAM or (c.mode == TRAJECTORY and self.cascade is not None):
            # linear over the period to the stream's set-point, or in servo mode to the spline's
            # next sample (a drive takes the JTC's interpolation as it is: no profile aiming at
            # a velocity step ahead, which backs up and overshoots): v = Δx/T, no acceleration
            target = (
                c.position
                if c.mode == STREAM
                else self._loaded_trajectory.sample(state.t + period)[0]
            )
            self.reference_velocity = (target - p) / period
            return 0.0, target, 0
        if c.mode == VELOCITY:
            d = feed_acceleration(
                lim, c.feed_velocity, state.t - self.command_time, v, self.nut_position, period
            )
            return (
                d.feed_acceleration,
                math.nan,
                (d.speed_limited | d.travel_limited << 1 | d.timed_out << 2),
            )
        if c.mode == POSITION:
            step = self.profile.step(lim.profile, p, v, c.position, c.target_velocity)
            setpoint = step.setpoint
        else:
            traj = self._loaded_trajectory
            ahead = traj.sample(state.t + self.lookahead)
            step = self.profile.step(
                lim.profile, p, v, ahead[0], ahead[1], ahead[2], self.lookahead
            )
            setpoint = traj.sample(state.t + period)[0]
        a, travel_limited = travel_guard(lim, step.acceleration, v, p, period)
        if travel_limited:
            self.profile.acceleration = a
        return a, setpoint, travel_limited << 1

    # -- running ----------------------------------------------------------------------------
    def advance(self, n_outputs: int = 1, out: Samples | None = None) -> Samples:
        """Run n_outputs output periods; one row each, at the end of the period. ``out``: the
        n_outputs rows to fill instead of new ones (a caller that is done with each before the
        next, as the node is with its one row a period: 17 arrays less to allocate)."""
        if out is None:
            out = Samples.empty(n_outputs)
        elif len(out) != n_outputs:
            raise ValueError(f"out has {len(out)} rows, not n_outputs = {n_outputs}")
        if self.cascade is not None:
            return self._advance_drive(n_outputs, out)
        dt = self.params.integrator.dt
        force = np.array(self.command.load.force, dtype=float) + self.weight
        amplitude = np.array(self.command.load.amplitude, dtype=float)
        for row in range(n_outputs):
            state = self.state
            accel, setpoint, limited = self._motion()
            self.held_acceleration = accel
            if abs(self.xi - self.matrices.xi) > XI_REBUILD:
                self.matrices = axis_matrices(self.model, self.xi, self.damping)
            load = BlockLoad(
                force=force,
                amplitude=amplitude,
                omega=self.command.load.omega,
                feed_acceleration=accel,
            )
            state, iters = self.backend.advance(
                self.matrices, state, load, self.steps_per_output, dt
            )
            self.state = state
            self._write_row(
                out,
                row,
                accel,
                iters,
                force,
                amplitude,
                limited,
                self.nut_position if math.isnan(setpoint) else setpoint,
            )
            lead = self.params.geometry.lead / (2.0 * math.pi)
            out.motor_angle[row] = state.travel / lead
            out.motor_velocity[row] = state.feed_velocity / lead
        return out

    def _write_row(
        self,
        out: Samples,
        row: int,
        feed_acceleration: float,
        iters: int,
        force: np.ndarray,
        amplitude: np.ndarray,
        limited: int,
        setpoint: float,
    ) -> None:
        """One output row of the state now (both drive models; q, v, a: the 8 contact DOFs)."""
        state = self.state
        contact = self.backend.contact(
            state.q, state.ball_phase, state.distance, state.origin + state.travel
        )
        out.t[row] = state.t
        out.nut_position[row] = self.nut_position
        out.feed_velocity[row] = state.feed_velocity
        out.feed_acceleration[row] = feed_acceleration
        out.q[row], out.v[row], out.a[row] = state.q[:N_DOF], state.v[:N_DOF], state.a[:N_DOF]
        out.contact_force[row] = contact.force
        out.loaded_balls[row] = contact.loaded_balls
        out.axial_load[row] = contact.axial_load
        out.mean_contact_angle[row] = contact.mean_contact_angle
        out.iterations[row] = iters
        out.external_force[row] = force + amplitude * math.sin(state.excitation_phase)
        out.limited[row] = limited
        out.setpoint[row] = setpoint

    # -- servo mode -------------------------------------------------------------------------
    def _toward_limit(self, command: AxisCommand) -> bool:
        """Whether a torque command pushes toward the soft limit nearer the axis."""
        lim = self.limits
        nearer_max = lim.travel_max - self.joint_position < self.joint_position - lim.travel_min
        return (command.torque > 0.0) == nearer_max

    @functools.cached_property
    def _feedback(self) -> tuple[float, float, float, float]:
        """The position loop's feedback as DriveCycles.feedback's coefficients: the motor
        encoder (p θ_m, semi-closed loop) or the linear scale on the worktable (the joint
        position, full-closed loop), from the start position (fixed for the run: once)."""
        assert self.cascade is not None and self.model.drive is not None
        if self.cascade.settings.feedback == "linear_scale":
            return (self.origin, 0.0 if self.fixed_position else 1.0, 1.0, 0.0)
        return (self.origin, 0.0, 0.0, self.model.drive.lead_per_rad)

    def _position_feedback(self) -> float:
        """The position loop's feedback now [m] (_feedback at the state)."""
        f0, f1, f2, f3 = self._feedback
        s = self.state
        return f0 + f1 * s.travel + f2 * float(s.q[2]) + f3 * self.motor_angle

    @property
    def motor_angle(self) -> float:
        """θ_m from the start [rad] (servo mode)."""
        return self.state.angle_offset + float(self.state.q[MOTOR])

    def _loop_mode(self) -> int:
        """The cascade loop the command runs: torque mode bypasses the loops (unless the travel
        guard took over), velocity commands drive the velocity loop, the rest the position
        loop."""
        if self.command.mode == TORQUE and not self.limit_stop:
            return TORQUE_LOOP
        if self.command.mode in (VELOCITY, TORQUE):
            return VELOCITY_LOOP
        return POSITION_LOOP

    def _standstill(self, loop_mode: int, accel: float) -> int:
        """The loop a velocity command at rest runs: a CNC drive holds a stopped axis with its
        position loop at the position where it came to rest (bumpless: the set-point is the
        feedback then), so a load at standstill meets the servo's stiffness; the velocity loop
        alone would let it creep by T·T_i/K_p of motor angle."""
        # at rest: the set-point stopped and stays (a command of 0, or one that timed out)
        at_rest = (
            loop_mode == VELOCITY_LOOP
            and self.command.mode == VELOCITY
            and accel == 0.0
            and abs(self.reference_velocity) < STANDSTILL_SPEED
        )
        if at_rest and not self.standstill_hold:
            self.reference_position = self._position_feedback()
            self.reference_velocity = 0.0
        self.standstill_hold = at_rest
        return POSITION_LOOP if at_rest else loop_mode

    def _torque_guard(self) -> None:
        """Torque mode's travel guard: the limit switch of a real axis. When the acceleration
        the torque would give (p T / J_total) could not stop inside the soft limits, the drive
        takes over with its velocity loop and brakes (the set-point ramps from the axis' speed
        to 0 at limits.max_acceleration); it stays so while the torque pushes that way."""
        drive, cascade = self.model.drive, self.cascade
        assert drive is not None and cascade is not None
        if self.command.mode != TORQUE or self.limit_stop:
            return
        accel = drive.lead_per_rad * self.command.torque / cascade.total_inertia
        _, limited = travel_guard(
            self.limits, accel, self.state.feed_velocity, self.joint_position, self.output_period
        )
        if limited:
            self.limit_stop = True
            self.reference_position = self._position_feedback()
            self.reference_velocity = self.state.feed_velocity

    @functools.cached_property
    def _nut_reach(self) -> float:
        """How far the nut's ends reach from its centre [m] (the geometry's: once)."""
        return nut_half_length(self.params.geometry)

    def _check_on_screw(self) -> None:
        """Servo mode: OffTheScrewError once an end of the nut is past an end of the screw
        (a load the drive could not hold or stop; the kinematic nut stays in its travel)."""
        g = self.params.geometry
        reach = self._nut_reach
        z = self.nut_position
        if not reach < z < g.screw_length - reach:
            raise OffTheScrewError(
                f"t = {self.state.t:.6f} s: the nut ran off the screw (centre at {z:.6f} m, "
                f"its ends reach ±{reach:.4f} m, the screw is {g.screw_length:g} m) at "
                f"{self.state.feed_velocity:.4g} m/s; reset the axis"
            )

    @property
    def _loaded_trajectory(self) -> Trajectory:
        """The trajectory of a ``trajectory`` command (set_command loads it with the command)."""
        assert self._trajectory is not None, "a trajectory command without its trajectory"
        return self._trajectory

    def _advance_drive(self, n_outputs: int, out: Samples) -> Samples:
        """Servo mode's output periods: the set-point stream's acceleration for the period, then
        each drive cycle: the cascade's torque from the set-point and feedback of that instant,
        held over the cycle's Newmark steps (the backend runs the cycles of a period in one
        call: DriveCycles)."""
        dt = self.params.integrator.dt
        cascade, drive_constants = self.cascade, self.model.drive
        assert cascade is not None and drive_constants is not None  # servo mode has both
        force = np.array(self.command.load.force, dtype=float) + self.weight
        amplitude = np.array(self.command.load.amplitude, dtype=float)
        for row in range(n_outputs):
            self._torque_guard()
            accel, setpoint, limited = self._motion()
            if self.command.mode == TORQUE and self.limit_stop:
                accel = feed_acceleration(
                    self.limits,
                    0.0,
                    0.0,
                    self.reference_velocity,
                    self.joint_position,
                    self.output_period,
                ).feed_acceleration
                limited |= 2
            self.held_acceleration = accel
            self._check_on_screw()
            if abs(self.xi - self.matrices.xi) > XI_REBUILD:
                self.matrices = axis_matrices(self.model, self.xi, self.damping)
            loop_mode = self._standstill(self._loop_mode(), accel)
            x0, v0 = self.reference_position, self.reference_velocity
            load = BlockLoad(
                force=force,
                amplitude=amplitude,
                omega=self.command.load.omega,
                feed_acceleration=0.0,
            )
            self.state, drive = self.backend.advance_drive(
                self.matrices,
                self.state,
                load,
                DriveCycles(
                    self.cycles_per_output,
                    self.steps_per_cycle,
                    x0,
                    v0,
                    accel,
                    loop_mode,
                    self.command.torque,
                    self._feedback,
                    cascade.coefficients,
                    cascade.loop,
                ),
                dt,
            )
            period = self.output_period
            self.reference_position = x0 + v0 * period + 0.5 * accel * period * period
            self.reference_velocity = v0 + accel * period
            state = self.state
            self._write_row(
                out,
                row,
                drive_acceleration(state, drive_constants.lead_per_rad),
                drive.iterations,
                force,
                amplitude,
                limited,
                self.joint_position
                if self.command.mode in (VELOCITY, TORQUE) and not self.standstill_hold
                else self.reference_position,
            )
            out.motor_angle[row] = self.motor_angle
            out.motor_velocity[row] = state.v[MOTOR]
            out.motor_torque[row] = drive.torque
            out.velocity_error[row] = drive.velocity_error
            out.torque_saturated[row] = float(drive.saturated)
            out.drive_q[row] = (out.motor_angle[row], state.angle_offset + float(state.q[NUT]))
            out.drive_v[row] = state.v[MOTOR : NUT + 1]
            out.drive_a[row] = state.a[MOTOR : NUT + 1]
        return out


def drive_acceleration(state: IntegratorState, lead_per_rad: float) -> float:
    """The nut's feed acceleration in servo mode, p θ̈_n [m/s²] (the worktable's is that plus
    z̈_w, as in kinematic mode with the imposed feed acceleration)."""
    return lead_per_rad * float(state.a[NUT])
