# SPDX-License-Identifier: Apache-2.0
"""Position and trajectory modes of the servo through Session (model time, no ROS): limits
respected in what the session outputs, targets reached, trajectory points passed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.motion.profile import PositionProfile, profile_duration, reachable_target
from ballscrew_ros.motion.trajectory import Trajectory, TrajectoryPoint, check_points
from ballscrew_ros.params import load_params
from ballscrew_ros.servo import ProfileLimits, ServoLimits
from ballscrew_ros.session import (
    POSITION,
    TRAJECTORY,
    AxisCommand,
    Samples,
    Session,
    default_limits,
)

FAST = load_params(overrides={"integrator.dt": 1e-4})
PROFILE = ProfileLimits(velocity=0.1, acceleration=1.0, jerk=20.0)


def session(**kw) -> Session:
    s = Session(FAST, position=0.5, output_period=1e-3, **kw)
    s.limits = ServoLimits(**{**s.limits.__dict__, "profile": PROFILE})
    return s


def run(s: Session, seconds: float) -> Samples:
    return s.advance(round(seconds / s.output_period))


def test_position_step_ends_on_target_within_the_limits():
    s = session()
    start = s.feed_position
    s.set_command(AxisCommand(mode=POSITION, position=start + 0.010))
    out = run(s, 0.6)
    T = s.output_period
    jerk = np.diff(np.concatenate([[0.0], out.feed_acceleration])) / T
    assert abs(out.nut_position[-1] - (start + 0.010)) < 1e-6
    assert np.max(np.abs(out.feed_velocity)) <= PROFILE.velocity * (1 + 1e-9)
    assert np.max(np.abs(out.feed_acceleration)) <= PROFILE.acceleration * (1 + 1e-9)
    assert np.max(np.abs(jerk)) <= PROFILE.jerk * (1 + 1e-9)
    # it took at least the time-optimal duration of the move
    moving = np.flatnonzero(np.abs(out.feed_velocity) > 1e-9)
    assert (moving[-1] + 1) * T >= profile_duration(PROFILE, 0.010) - T
    # the following error is what the drive's compliance and the profile leave: finite, small
    fe = out.following_error()
    assert np.all(np.isfinite(fe)) and np.max(np.abs(fe)) < 1e-4


def test_target_beyond_the_soft_limits_is_refused_and_nothing_moves():
    s = session()
    before = s.command
    with pytest.raises(ValueError, match="soft travel limits"):
        s.set_command(AxisCommand(mode=POSITION, position=s.limits.travel_max + 0.01))
    assert s.command is before
    out = run(s, 0.01)
    assert np.all(out.feed_velocity == 0.0)


@pytest.mark.parametrize("with_acc", [False, True])
def test_three_point_trajectory_passes_its_points(with_acc):
    s = Session(FAST, position=0.5, output_period=1e-3)  # the default limits
    p0 = s.feed_position
    acc = 0.0 if with_acc else None
    pts = (
        TrajectoryPoint(0.3, p0 + 0.004, 0.02, acc),
        TrajectoryPoint(0.6, p0 + 0.010, 0.0, acc),
        TrajectoryPoint(0.9, p0 + 0.002, 0.0, acc),
    )
    s.set_command(AxisCommand(mode=TRAJECTORY, trajectory=pts, trajectory_start=s.t))
    out = run(s, 1.2)
    for p in pts:  # at its time (within one output period), within 5 µm of its position
        row = round(p.time / s.output_period) - 1
        assert out.t[row] == pytest.approx(p.time, abs=1e-12)
        assert min(abs(out.nut_position[r] - p.position) for r in (row - 1, row, row + 1)) < 5e-6
    assert abs(out.nut_position[-1] - pts[-1].position) < 1e-6


def test_trajectory_checks_name_the_point():
    lim = default_limits(FAST)
    with pytest.raises(ValueError, match=r"points\[1\].time_from_start"):
        check_points((TrajectoryPoint(0.5, 0.5), TrajectoryPoint(0.4, 0.5)), lim)
    with pytest.raises(ValueError, match=r"points\[0\].positions.*soft travel"):
        check_points((TrajectoryPoint(0.5, 0.95),), lim)
    with pytest.raises(ValueError, match=r"points\[0\].velocity = nan"):
        check_points((TrajectoryPoint(0.5, 0.5, math.nan),), lim)
    with pytest.raises(ValueError, match="velocity given on some points only"):
        check_points((TrajectoryPoint(0.5, 0.5, 0.0), TrajectoryPoint(0.6, 0.5)), lim)


@pytest.mark.parametrize(
    "order,fields", [(1, {}), (3, {"velocity": 0.0}), (5, {"velocity": 0.0, "acceleration": 0.0})]
)
def test_spline_meets_the_points(order, fields):
    pts = (TrajectoryPoint(1.0, 0.6, **fields), TrajectoryPoint(2.0, 0.4, **fields))
    tr = Trajectory(pts, 10.0, (0.5, 0.0, 0.0))
    assert tr.order == order
    assert tr.sample(11.0)[0] == pytest.approx(0.6)
    assert tr.sample(12.0)[0] == pytest.approx(0.4) and tr.sample(99.0) == (0.4, 0.0, 0.0)
    assert tr.sample(10.0)[0] == pytest.approx(0.5)


def test_a_linear_spline_is_sampled_on_the_segment_that_ends_at_t():
    """sample(t) takes the first segment ending at or after t (bisected among many): at a
    point's time the velocity of the segment into it, between points the segment's own, before
    the start the first one's, after the end the hold; a wrong pick shows in the velocity,
    which a linear spline steps at every point."""
    n = 1000
    pts = tuple(TrajectoryPoint(0.01 * (k + 1), 0.5 + 1e-4 * (k % 2)) for k in range(n))
    tr = Trajectory(pts, 10.0, (0.5, 0.0, 0.0))

    def velocity_into(k: int) -> float:  # of the segment that ends at points[k]
        before = pts[k - 1].position if k else 0.5
        return (pts[k].position - before) / 0.01

    for k in (0, 1, 2, 499, 500, 998, n - 2):
        p, v, a = tr.sample(10.0 + pts[k].time)
        assert (p, a) == (pytest.approx(pts[k].position, abs=1e-12), 0.0)
        assert v == pytest.approx(velocity_into(k))
        assert tr.sample(10.0 + pts[k].time + 0.005)[1] == pytest.approx(velocity_into(k + 1))
    assert tr.sample(9.0)[1] == pytest.approx(velocity_into(0))  # before: the first segment
    assert tr.sample(10.0 + pts[-1].time) == (pts[-1].position, 0.0, 0.0)  # held at the end


def test_profile_respects_its_limits_per_period():
    prof, T = PositionProfile(1e-3), 1e-3
    p = v = a = 0.0
    for _ in range(1000):
        step = prof.step(PROFILE, p, v, 0.02)
        assert abs(step.acceleration - a) <= PROFILE.jerk * T * (1 + 1e-9)
        a = step.acceleration
        p, v = p + v * T + 0.5 * a * T * T, v + a * T
    assert step.finished and p == pytest.approx(0.02, abs=1e-9)


@pytest.mark.parametrize(
    "points",
    [
        ((1.0, 0.7, 0.25), (2.0, 0.8, 0.0)),  # issue 23: a point at servo.max_velocity
        ((1.0, 0.7, 0.2), (2.0, 0.9, 0.2)),  # a cubic that asks for more than the limits between
    ],
)
def test_a_spline_at_or_beyond_the_limits_is_clipped_not_fatal(points):
    """Spline states ruckig cannot reach (at the velocity limit with an acceleration against
    the motion) are clipped to reachable ones: the axis follows within the limits to the end."""
    s = Session(FAST, position=0.5, output_period=1e-3)  # the default limits
    pts = tuple(TrajectoryPoint(*p) for p in points)
    s.set_command(AxisCommand(mode=TRAJECTORY, trajectory=pts, trajectory_start=s.t))
    out = run(s, 3.0)
    profile = s.limits.profile
    assert np.max(np.abs(out.feed_velocity)) <= profile.velocity * (1 + 1e-9)
    assert np.max(np.abs(out.feed_acceleration)) <= profile.acceleration * (1 + 1e-9)
    assert abs(out.nut_position[-1] - pts[-1].position) < 1e-6


def test_trajectory_points_beyond_the_axis_envelope_are_refused():
    lim = default_limits(FAST)
    with pytest.raises(
        ValueError,
        match=r"points\[0\].velocities = 1e\+300 m/s exceeds "
        "limits.max_speed",
    ):
        check_points((TrajectoryPoint(1.0, 0.7, 1e300), TrajectoryPoint(2.0, 0.8, 0.0)), lim)
    with pytest.raises(
        ValueError,
        match=r"points\[0\].accelerations = 1e\+308 m/s\^2 exceeds "
        "limits.max_acceleration",
    ):
        check_points(
            (TrajectoryPoint(1.0, 0.7, 0.0, 1e308), TrajectoryPoint(2.0, 0.8, 0.0, 0.0)), lim
        )


def test_reachable_target_obeys_ruckigs_target_check():
    lim = ProfileLimits(velocity=0.25, acceleration=2.5, jerk=100.0)
    for v, a in ((0.25, -2.5), (-0.25, 2.5), (0.2, -2.5), (1.0, 9.0), (0.0, -2.5)):
        vf, af = reachable_target(lim, v, a)
        assert abs(vf) <= lim.velocity and abs(af) <= lim.acceleration
        # ruckig's v_at_a_zero of the target state stays inside ±v_max (to rounding)
        assert abs(vf - af * abs(af) / (2 * lim.jerk)) <= lim.velocity * (1 + 1e-12)
    assert reachable_target(lim, 0.1, 0.5) == (0.1, 0.5)  # within: untouched
