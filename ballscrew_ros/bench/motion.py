# SPDX-License-Identifier: Apache-2.0
"""Motion benchmark (`ballscrew-bench motion`, `python -m ballscrew_ros.bench.motion`): the
following error of feed moves at 200–800 mm/min with the node's default limits on the kinematic
axis, and what ruckig costs per output period against the whole period (model step included),
both offline through Session as the node runs it, with the node's default model (its Newmark
step) but ``drive.model: kinematic``: ruckig plans the nut's motion only there (the servo drive
follows a program's trajectory linearly, session.py), so in servo mode (``--set
drive.model=servo``) the ruckig figures are null. Prints one JSON line; figures, no pass/fail
(CPU time of this process, so other load matters less; the share of the period is the figure
to compare). Also the cost of sampling a joint_trajectory near its end, which the node does
every output period, at 100 and 10 000 points (a part program's 100 s block), and their ratio;
and what taking a 10 000-point one costs the simulation thread, from its bytes as the node takes
it, against rclpy's message objects (the node's way before), and their ratio.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Duration
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis.commands import trajectory_command
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.motion.gcode import parse
from ballscrew_ros.motion.profile import PositionProfile, ProfileStep
from ballscrew_ros.motion.program import SAMPLE, run_offline
from ballscrew_ros.motion.trajectory import Trajectory, TrajectoryPoint
from ballscrew_ros.node_settings import node_model_overrides
from ballscrew_ros.params import load_params, parse_overrides
from ballscrew_ros.servo import ProfileLimits
from ballscrew_ros.session import default_limits
from ballscrew_ros.units import feed_from_mm_min

FEEDS_MM_MIN = (200, 400, 600, 800)
#: the joint_trajectory lengths whose sampling is timed [points]
TRAJECTORY_POINTS = (100, 10_000)
#: the joint of the timed joint_trajectory
JOINT = "feed_axis_joint"


def trajectory_sample_us(n_points: int, calls: int = 2000) -> float:
    """CPU time of one Trajectory.sample near the end of a linear spline of ``n_points`` [µs]."""
    points = tuple(TrajectoryPoint(SAMPLE * (k + 1), 0.5 + 1e-6 * k) for k in range(n_points))
    trajectory = Trajectory(points, 0.0, (0.5, 0.0, 0.0))
    t = points[-2].time
    t0 = time.process_time()
    for _ in range(calls):
        trajectory.sample(t)
    return (time.process_time() - t0) / calls * 1e6


def trajectory_take_ms(n_points: int, repeats: int = 3) -> dict[str, float]:
    """CPU time of taking an ``n_points`` quintic joint_trajectory as the node does, from its CDR
    bytes to the checked points and the spline [ms], and the same through rclpy's message
    objects (what the node took before: rclpy's deserialization, then the fields read point by
    point), each the best of ``repeats``."""
    msg = JointTrajectory(joint_names=[JOINT])
    for k in range(n_points):
        t = SAMPLE * (k + 1)
        msg.points.append(
            JointTrajectoryPoint(
                positions=[0.5 + 1e-6 * k],
                velocities=[1e-4],
                accelerations=[0.0],
                time_from_start=Duration(sec=int(t), nanosec=round(t % 1 * 1e9) % 10**9),
            )
        )
    data = serialize_message(msg)
    limits = default_limits(load_params())

    def take(m: object) -> None:
        Trajectory(trajectory_command(m, JOINT, 0.0, 0.0, limits, 0), 0.0, (0.5, 0.0, 0.0))

    def best(run: Callable[[], None]) -> float:
        times = []
        for _ in range(repeats):
            t0 = time.process_time()
            run()
            times.append(time.process_time() - t0)
        return min(times) * 1e3

    return {
        "from_bytes": best(lambda: take(data)),
        "through_rclpy_objects": best(lambda: take(deserialize_message(data, JointTrajectory))),
    }


class _TimedProfile(PositionProfile):
    """The profile with the wall time of each step summed (process CPU time around ruckig)."""

    def __init__(self, period: float) -> None:
        super().__init__(period)
        self.seconds, self.calls = 0.0, 0

    def step(
        self,
        limits: ProfileLimits,
        position: float,
        velocity: float,
        target: float,
        target_velocity: float = 0.0,
        target_acceleration: float = 0.0,
        duration: float | None = None,
    ) -> ProfileStep:
        t0 = time.process_time()
        out = super().step(
            limits, position, velocity, target, target_velocity, target_acceleration, duration
        )
        self.seconds += time.process_time() - t0
        self.calls += 1
        return out


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(prog="ballscrew-bench motion")
    ap.add_argument("--travel-mm", type=float, default=5.0, help="length of each feed move")
    ap.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE")
    args = ap.parse_args(argv)
    # the model the node runs by default (its Newmark step), then --set
    params = load_params(
        None, {**node_model_overrides(), "drive.model": "kinematic", **parse_overrides(args.set)}
    )
    out = {
        "dt_s": params.integrator.dt,
        "drive_model": params.drive.model,
        "travel_mm": args.travel_mm,
        "feeds": {},
    }
    import ballscrew_ros.session as session_module

    timed: list[_TimedProfile] = []

    def make(period: float) -> _TimedProfile:
        timed.append(_TimedProfile(period))
        return timed[-1]

    # the sessions below time their profile: a factory in the class's place, which mypy cannot
    # follow (session.py imports the name, and a factory is not the class)
    session_module.PositionProfile = make  # type: ignore[attr-defined,assignment]
    for feed in FEEDS_MM_MIN:
        t0 = time.process_time()
        r = run_offline(parse(f"G21 G90 G1 Z{args.travel_mm} F{feed}"), params, lead=0.0)
        wall = time.process_time() - t0
        s = r.samples
        fe = s.following_error()
        v = feed_from_mm_min(feed)
        steady = np.abs(s.feed_velocity - v) < 1e-6 * v
        prof = timed[-1]
        out["feeds"][str(feed)] = {
            "peak_following_error_um": float(np.abs(fe).max() * 1e6),
            "steady_following_error_um": (
                float(np.mean(fe[steady]) * 1e6) if steady.any() else None
            ),
            "duration_s": r.run.summary["duration_s"],
            "ruckig_us_per_period": prof.seconds / prof.calls * 1e6 if prof.calls else None,
            "period_compute_us": wall / len(s) * 1e6,
            "ruckig_share_of_period_compute": prof.seconds / wall if prof.calls else None,
        }
    sample_us = {n: trajectory_sample_us(n) for n in TRAJECTORY_POINTS}
    out["trajectory_sample_us"] = {str(n): us for n, us in sample_us.items()}
    out["trajectory_sample_long_over_short"] = (
        sample_us[TRAJECTORY_POINTS[-1]] / sample_us[TRAJECTORY_POINTS[0]]
    )
    take = trajectory_take_ms(TRAJECTORY_POINTS[-1])
    out["trajectory_take_ms"] = take
    out["trajectory_take_bytes_over_objects"] = take["from_bytes"] / take["through_rclpy_objects"]
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
