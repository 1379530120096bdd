# SPDX-License-Identifier: Apache-2.0
"""Part programs on the axis: a parsed G-code program (motion/gcode.py) planned into timed
trajectories, run offline through :class:`~ballscrew_ros.session.Session`, and the per-block
table and summary of a run, the same for an offline run and a live node's recording.

Each motion block is an exact-stop move: ruckig's time-optimal rest-to-rest profile at the
block's feed (rapids at servo.max_velocity) with PLAN_MARGIN of the servo's acceleration and
jerk limits, as a CNC interpolator plans it (the margin leaves the servo, which follows the
trajectory within the full limits, room to stay on it), sampled every SAMPLE s into a joint
trajectory with positions, velocities and accelerations (the node interpolates it
quintically). A dwell is a one-point trajectory holding the position. A block whose load
(LOAD comment) differs from the one in force sets it with the block's trajectory, which then
holds the position LOAD_LEAD before the move (the block's own time starts after the lead): the
load's onset transient has decayed alike offline and live, however many output periods apart a
live node takes the two messages.
Offline and live send the same trajectories, so they agree; the live node idles a little
between blocks (the time to see a block end and send the next).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

from ballscrew_ros.axis.cascade import CascadeSettings
from ballscrew_ros.errors import BallscrewError, CommandError
from ballscrew_ros.model.build import Model
from ballscrew_ros.motion.gcode import DWELL, Block, Program, ProgramError, check_loads
from ballscrew_ros.motion.trajectory import TrajectoryPoint
from ballscrew_ros.operating_point import DEFAULT_POSITION, Load
from ballscrew_ros.params import TRAVEL_MARGIN, ModelParams
from ballscrew_ros.servo import ProfileLimits, ServoLimits
from ballscrew_ros.session import (
    MAX_SAMPLE_BYTES,
    TRAJECTORY,
    AxisCommand,
    Samples,
    Session,
    default_limits,
    max_run_duration,
    periods_ns,
)
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND

SAMPLE = 0.01  # s between the trajectory points of a planned block
SETTLE = 0.1  # s of rest after the last block before the final position is taken
LOAD_LEAD = 0.2  # s at rest with a new load before the block's move: the step response of
#                    the drive (≈380 Hz, ×1/30 per 50 ms) is below 10 pm by then, so a live
#                    node taking the load a period or two before the trajectory changes nothing
PLAN_MARGIN = 0.8  # share of the servo's acceleration and jerk limits a planned move uses
#: the physical envelope of a run: the speed [× limits.max_speed] and the travel beyond the soft
#: limits [m] (TRAVEL_MARGIN: the nut's end at the screw's end) past which the model has left
#: what a feed axis does (it diverged: the servo never commands beyond the limits)
ENVELOPE_SPEED = 2.0
ENVELOPE_TRAVEL = TRAVEL_MARGIN


class EnvelopeError(BallscrewError, RuntimeError):
    """A run whose model left the physical envelope (travel, speed, contact): the text says
    where and when; what was computed after that point is no axis' motion."""


@dataclass(frozen=True)
class RunBound:
    """The longest a planned program may run [s], and what holds it (the refusal says both)."""

    duration: float
    held_by: str


@dataclass(frozen=True)
class PlannedBlock:
    """A block as the axis runs it: trajectory points (times from when it is sent, absolute
    nut positions [m from the fixed end]), the block's duration [s] after a ``lead`` [s] at
    rest under a new load; no points = nothing to do."""

    block: Block
    points: tuple[TrajectoryPoint, ...]
    duration: float
    lead: float = 0.0

    @property
    def total(self) -> float:
        return self.lead + self.duration


def _move(start: float, target: float, velocity: float, limits: ProfileLimits) -> Trajectory:
    i = InputParameter(1)
    i.current_position, i.current_velocity, i.current_acceleration = [start], [0.0], [0.0]
    i.target_position, i.target_velocity, i.target_acceleration = [target], [0.0], [0.0]
    i.max_velocity = [velocity]
    i.max_acceleration = [PLAN_MARGIN * limits.acceleration]
    i.max_jerk = [PLAN_MARGIN * limits.jerk]
    trajectory = Trajectory(1)
    result = Ruckig(1).calculate(i, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise ProgramError(
            f"ruckig found no move from {start:.6f} m to {target:.6f} m: {result.name}"
        )
    return trajectory


def plan(
    program: Program,
    zero: float,
    limits: ServoLimits,
    lead: float = LOAD_LEAD,
    bound: RunBound | None = None,
) -> list[PlannedBlock]:
    """The program's blocks as trajectories from program zero ``zero`` [m from the fixed end],
    with ``lead`` at rest before a block with a new load; ProgramError for a target outside the
    soft travel limits, or for the block that takes the program past ``bound`` (the longest
    run an offline run or a live one holds; checked before the block's points are sampled)."""
    bound = bound or RunBound(math.inf, "")
    prof = limits.profile
    out, position, load, elapsed = [], zero, Load(), 0.0
    for b in program.blocks:
        new_load = b.load != load and lead > 0  # a lead at rest before it, if it moves
        start = elapsed + (lead if new_load else 0.0)
        planned = _plan_block(b, position, zero, limits, prof, start, bound)
        if planned.points and new_load:
            load = b.load
            hold = TrajectoryPoint(lead, position, 0.0, 0.0)
            planned = replace(
                planned,
                lead=lead,
                points=(hold, *(replace(p, time=p.time + lead) for p in planned.points)),
            )
        out.append(planned)
        elapsed += planned.total
        if planned.points:
            position = planned.points[-1].position
    return out


def _plan_block(
    b: Block,
    position: float,
    zero: float,
    limits: ServoLimits,
    prof: ProfileLimits,
    start: float,
    bound: RunBound,
) -> PlannedBlock:
    """One block from rest at ``position``, without a lead; ProgramError for one that, begun
    at the program's time ``start`` [s], ends past ``bound``."""
    if b.kind == DWELL:
        _check_end(b, start + b.dwell, bound)
        points = (TrajectoryPoint(b.dwell, position, 0.0, 0.0),) if b.dwell > 0 else ()
        return PlannedBlock(b, points, b.dwell)
    target = zero + b.target
    if not limits.travel_min <= target <= limits.travel_max:
        raise ProgramError(
            f"line {b.line}: travel {b.target * 1e3:.3f} mm puts the nut at {target:.6f} m, "
            f"outside the soft travel limits [{limits.travel_min:.6f}, "
            f"{limits.travel_max:.6f}] m"
        )
    if target == position:
        return PlannedBlock(b, (), 0.0)
    velocity = prof.velocity if b.feed is None else min(b.feed, prof.velocity)  # None: a rapid
    move = _move(position, target, velocity, prof)
    _check_end(b, start + move.duration, bound)
    times = [k * SAMPLE for k in range(1, int(move.duration / SAMPLE) + 1)]
    if not times or times[-1] < move.duration - 1e-9:
        times.append(move.duration)
    samples = []
    for t in times:
        p, v, a = (x[0] for x in move.at_time(t))
        samples.append(TrajectoryPoint(t, p, v, a))
    samples[-1] = TrajectoryPoint(move.duration, target, 0.0, 0.0)
    return PlannedBlock(b, tuple(samples), move.duration)


def _check_end(b: Block, end: float, bound: RunBound) -> None:
    if end > bound.duration:
        raise ProgramError(
            f"line {b.line} ({b.text}): by this block's end the program runs {end:.6g} s, "
            f"beyond the {bound.duration:.6g} s {bound.held_by}: check the block's feed (F) "
            "or dwell (P), or split the program"
        )


@dataclass
class Series:
    """What a run published, by rate: output-period rows (t, z_w deflection [m], worktable
    z acceleration [m/s²]) and joint rows (t, position [m], velocity [m/s], following
    error [m], loaded balls left + right)."""

    t: np.ndarray
    deflection_z: np.ndarray
    acceleration_z: np.ndarray
    t_joint: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    following_error: np.ndarray
    loaded_balls: np.ndarray
    #: motor torque per joint row [N m] (servo mode; None where the run has none)
    motor_torque: np.ndarray | None = None
    #: 1 where the joint row's torque was at drive.torque_limit, else 0 (servo mode; or None)
    torque_saturated: np.ndarray | None = None

    @staticmethod
    def of(s: Samples, servo: bool = False) -> Series:
        """From session samples (every row is also a joint row); ``servo``: they carry the
        motor torque and its saturation (drive.model = servo)."""
        return Series(
            t=s.t,
            deflection_z=s.q[:, 2],
            acceleration_z=s.feed_acceleration + s.a[:, 2],
            t_joint=s.t,
            position=s.nut_position + s.q[:, 2],
            velocity=s.feed_velocity + s.v[:, 2],
            following_error=s.following_error(),
            loaded_balls=s.loaded_balls.sum(axis=1),
            motor_torque=s.motor_torque if servo else None,
            torque_saturated=s.torque_saturated if servo else None,
        )


#: a Series' columns at the output period (t, deflection_z, acceleration_z); the others are
#: at the joint rate
_OUTPUT_COLUMNS = ("t", "deflection_z", "acceleration_z")


def max_series_duration(publish_rate: float, pose_rate: float) -> float:
    """The longest run [s] whose Series, at the output rate ``publish_rate`` and the joint rate
    ``pose_rate`` [Hz] (float64 columns; servo mode's two with them), fits MAX_SAMPLE_BYTES:
    what a live run reads back from the node's recording, as an offline run's samples."""
    per_output = len(_OUTPUT_COLUMNS)
    per_joint = len(fields(Series)) - per_output
    return MAX_SAMPLE_BYTES / (8.0 * (per_output * publish_rate + per_joint * pose_rate))


@dataclass(frozen=True)
class LivePlan:
    """A program planned for a live node: its limits, program zero and blocks."""

    limits: ServoLimits
    zero: float  # program zero [m from the fixed end]
    planned: list[PlannedBlock]


def plan_live(
    program: Program, params: ModelParams, node: Mapping[str, Any], lead: float = LOAD_LEAD
) -> LivePlan:
    """``program`` planned for a live node whose parameter values are ``node`` (start_position,
    joint rates, servo.* and limits.*), before anything is sent to it: ProgramError for a LOAD
    beyond its limits.max_force, a target outside the soft travel limits, or a program longer
    than its recording's Series read back holds (max_series_duration)."""
    check_loads(program, node["limits.max_force"])
    limits = default_limits(params, node=node)  # the node's limits.*, servo.* as it caps them
    zero = node["start_position"] * params.geometry.screw_length
    rates = node["publish_rate"], node["pose_rate"]
    bound = RunBound(
        max_series_duration(*rates) - SETTLE,
        f"a live run reads back from the node's recording at publish_rate {rates[0]} Hz and "
        f"pose_rate {rates[1]} Hz (its series within {MAX_SAMPLE_BYTES / 2**30:g} GiB)",
    )
    return LivePlan(limits, zero, plan(program, zero, limits, lead, bound))


def envelope_breach(series: Series, limits: ServoLimits) -> str:
    """Why the run ``series`` left the physical envelope (first time it did: a state that is
    not finite, the nut past the screw's end, a speed beyond ENVELOPE_SPEED × max_speed), or
    '' when it stayed inside."""
    position, velocity = series.position, series.velocity
    bad = ~(np.isfinite(position) & np.isfinite(velocity))
    lo, hi = limits.travel_min - ENVELOPE_TRAVEL, limits.travel_max + ENVELOPE_TRAVEL
    outside = (position < lo) | (position > hi)
    fast = np.abs(velocity) > ENVELOPE_SPEED * limits.max_speed
    for rows, what in (
        (bad, "the model's state is not finite"),
        (
            outside,
            f"the nut is at {{p:.6g}} m, off the screw (its travel ends at [{lo:.6g}, {hi:.6g}] m)",
        ),
        (
            fast,
            f"the axis moves at {{v:.4g}} m/s, beyond {ENVELOPE_SPEED:g} × "
            f"limits.max_speed = {limits.max_speed:g} m/s",
        ),
    ):
        if rows.any():
            k = int(np.flatnonzero(rows)[0])
            return f"at t = {series.t_joint[k]:.3f} s " + what.format(p=position[k], v=velocity[k])
    return ""


def contact_breach(samples: Samples, model: Model) -> str:
    """Why the run left the contact model's envelope: a section whose mean ball load exceeds
    the static load rating's Q (Model.max_ball_load; axial load = n Q sin α0 cos λ), or ''."""
    g = model.params.geometry
    per_ball = math.sin(g.alpha0) * math.cos(model.lead_angle)
    with np.errstate(divide="ignore", invalid="ignore"):
        load = np.abs(samples.axial_load) / (np.maximum(samples.loaded_balls, 1.0) * per_ball)
    over = ~(load <= model.max_ball_load)  # NaN counts as over
    if not over.any():
        return ""
    k, side = (int(x[0]) for x in np.nonzero(over))
    return (
        f"at t = {samples.t[k]:.3f} s the {'left' if side == 0 else 'right'} nut section's "
        f"balls carry {load[k, side]:.4g} N each, beyond the {model.max_ball_load:.4g} N of "
        "the contact model's static load rating"
    )


@dataclass(frozen=True)
class ProgramRun:
    """A run's per-block table and summary (SI; the CLI converts to mm, µm)."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]


def _window(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """Rows of the period that ends in (start, start + duration] (a row's stamp is the end of
    its output period)."""
    return (t > start + 1e-12) & (t <= start + duration + 1e-9)


def tabulate(
    planned: list[PlannedBlock],
    starts: list[float],
    series: Series,
    zero: float,
    program_end: float,
) -> ProgramRun:
    """Per-block rows and the summary of a run whose blocks started at model times ``starts``
    (NaN for blocks with nothing to do); the final position is the last joint row's. In servo
    mode (the series has the torque's saturation) each row also has ``torque_saturated_s``: the
    time the block spent at the torque limit, each saturated joint row counting the time since
    the row before it."""
    rows = []
    saturated = series.torque_saturated
    if saturated is not None:
        # a row's stamp ends the time it stands for (the first: the rows' usual spacing)
        span = np.diff(
            series.t_joint,
            prepend=series.t_joint[0]
            - (np.median(np.diff(series.t_joint)) if series.t_joint.size > 1 else 0.0),
        )
    for k, (pb, start) in enumerate(zip(planned, starts), start=1):
        row = {
            "block": k,
            "line": pb.block.line,
            "kind": pb.block.kind,
            "target_m": pb.block.target,
            "duration_s": pb.duration,
            "peak_following_error_m": math.nan,
            "vibration_rms_m": math.nan,
            "vibration_p2p_m": math.nan,
            "loaded_balls": math.nan,
            "peak_torque_nm": math.nan,
            "rms_torque_nm": math.nan,
        }
        if saturated is not None:
            row["torque_saturated_s"] = math.nan
        if pb.points and math.isfinite(start):
            out = _window(series.t, start + pb.lead, pb.duration)
            joint = _window(series.t_joint, start + pb.lead, pb.duration)
            z = series.deflection_z[out]
            if z.size:
                row["vibration_rms_m"] = float(np.sqrt(np.mean((z - z.mean()) ** 2)))
                row["vibration_p2p_m"] = float(np.ptp(z))
            if joint.any():
                row["peak_following_error_m"] = float(np.abs(series.following_error[joint]).max())
                row["loaded_balls"] = float(series.loaded_balls[joint].mean())
                if series.motor_torque is not None:
                    torque = series.motor_torque[joint]
                    row["peak_torque_nm"] = float(np.abs(torque).max())
                    row["rms_torque_nm"] = float(np.sqrt(np.mean(torque**2)))
                if saturated is not None:
                    row["torque_saturated_s"] = float(np.sum(span[joint] * saturated[joint]))
        rows.append(row)
    summary = {
        "blocks": len(planned),
        "duration_s": program_end,
        "final_position_m": float(series.position[-1] - zero),
        "max_following_error_m": float(np.abs(series.following_error).max()),
        "max_velocity_m_s": float(np.abs(series.velocity).max()),
        "max_acceleration_m_s2": float(np.abs(series.acceleration_z).max()),
    }
    return ProgramRun(rows, summary)


@dataclass(frozen=True)
class OfflineRun:
    run: ProgramRun
    samples: Samples
    planned: list[PlannedBlock]
    starts: list[float]
    zero: float  # program zero [m from the fixed end]


def run_offline(
    program: Program,
    params: ModelParams,
    position: float = DEFAULT_POSITION,
    output_period: float = 1e-3,
    backend: str = DEFAULT_BACKEND,
    limits: ServoLimits | None = None,
    lead: float = LOAD_LEAD,
    cascade: CascadeSettings | None = None,
    axial_weight: float = 0.0,
) -> OfflineRun:
    """Run ``program`` through a session from rest at ξ = ``position`` (program zero), as fast
    as possible; ProgramError for a program that cannot run on this axis or that runs longer
    than a run's samples and steps hold (session.max_run_duration), EnvelopeError (at
    the end of the block in which it happened) for a run whose model leaves the physical
    envelope. ``limits`` and ``cascade``: the servo limits and, in drive.model = servo, the
    drive's servo settings (default: the node's limits.*, servo.*); ``axial_weight`` [N]: the
    table's weight along the screw (Session)."""
    session = Session(
        params,
        position=position,
        output_period=output_period,
        backend=backend,
        limits=limits,
        cascade=cascade,
        axial_weight=axial_weight,
    )
    zero, travel = session.feed_position, session.limits
    if not travel.travel_min <= zero <= travel.travel_max:
        raise ProgramError(
            f"position ξ = {position:g} puts program zero at {zero:.6f} m, outside the soft "
            f"travel limits [{travel.travel_min:.6f}, {travel.travel_max:.6f}] m"
        )
    longest = max_run_duration(session.output_period, params.integrator.dt) - SETTLE
    held_by = "a run holds at this output period and integrator.dt"
    planned = plan(program, zero, session.limits, lead, RunBound(longest, held_by))
    for pb in planned:  # before the run: servo mode refuses a LOAD its motor cannot hold
        try:
            session.check_load(pb.block.load.force)
        except CommandError as exc:
            raise ProgramError(f"line {pb.block.line}: {exc}") from None
    parts, starts = [], []
    period = session.output_period
    periods = 0  # output periods run
    for pb in planned:
        if not pb.points:
            starts.append(math.nan)
            continue
        starts.append(session.t)
        session.set_command(
            AxisCommand(
                load=pb.block.load,
                mode=TRAJECTORY,
                trajectory=pb.points,
                trajectory_start=session.t,
            )
        )
        n = max(1, math.ceil(pb.total / period - 1e-9))
        parts.append(session.advance(n))
        periods += n
        _check_envelope(parts[-1], session, pb.block)
    # in whole ns, as the node's stamps count model time; not session.t, the integrator's sum
    # of its steps (the summary said "duration_s": 5.5090000000004995)
    end = periods_ns(periods, period) / 1e9
    parts.append(session.advance(max(1, round(SETTLE / period))))
    _check_envelope(parts[-1], session, None)
    samples = Samples.concat(parts)
    series = Series.of(samples, servo=session.cascade is not None)
    return OfflineRun(tabulate(planned, starts, series, zero, end), samples, planned, starts, zero)


def _check_envelope(part: Samples, session: Session, block: Block | None) -> None:
    why = envelope_breach(Series.of(part), session.limits) or contact_breach(part, session.model)
    if why:
        where = f"line {block.line} ({block.text})" if block else "the settling after the end"
        raise EnvelopeError(
            f"{where}: the model left the physical envelope: {why}; the run is stopped"
        )
