# SPDX-License-Identifier: Apache-2.0
"""Issue 16 D3 on the feed_axis node in a real process (domain offset 14): its parameter service
asks the driver whether a limit change lets the axis stop inside the travel; a trajectory
stamped ahead starts at its stamp on the node's clock of the stamps (offset 19). The motion inputs'
behaviour (cmd_position, joint_commands, joint_trajectory, refused motion input, the D3 decision
itself) is tested in-process on the model's clock: test/axis/test_driver_motion.py.

The node runs the kinematic axis (drive.model = kinematic) with the coarse test step; waits are
in model time (stamps).
"""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from domains import domain
from geometry_msgs.msg import TwistStamped
from node_harness import AxisProcess, Probe, stamp_s
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

SLOW = 0.002  # m/s


@pytest.fixture
def axis(tmp_path):
    started = []

    def start(domain_id: int, *params: str):
        # keep 1000 messages for a probe that falls behind the node
        proc = AxisProcess(
            domain_id,
            tmp_path / f"axis-{domain_id}.log",
            "pose_rate:=1000",
            "command_timeout:=0.0",
            "model.drive.model:=kinematic",
            "qos_overrides./joint_states.publisher.depth:=1000",
            *params,
        )
        probe = Probe(domain_id)
        probe.subscribe(JointState, "/joint_states")
        started.append((proc, probe))
        until(probe, proc, 0.001)
        return proc, probe

    yield start
    for proc, probe in started:
        probe.close()
        assert proc.stop() == 0, proc.log()


def now(probe: Probe) -> float:
    got = probe.got("/joint_states")
    return stamp_s(got[-1]) if got else -1.0


def until(probe: Probe, proc: AxisProcess, t: float) -> None:
    probe.wait_for(lambda: now(probe) >= t, f"model time {t:.3f} s", axis=proc)


def joints(probe: Probe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    got = probe.got("/joint_states")
    return (
        np.array([stamp_s(m) for m in got]),
        np.array([m.position[0] for m in got]),
        np.array([m.velocity[0] for m in got]),
    )


def test_d3_the_node_refuses_a_limit_change_it_could_not_stop_under(axis):
    """The node's parameter service asks the driver (AxisDriver.cannot_stop): at 2 mm/s in
    real time the axis needs 2 m to stop at 1e-6 m/s² and is over 200 s of model time (>= wall
    time at speed_factor 1) from the soft limit, so the refusal does not depend on when the call is
    answered; a change it can stop under is accepted."""
    proc, probe = axis(domain(14), "speed_factor:=1.0", "command_timeout:=0.0")
    z0 = joints(probe)[1][-1]
    msg = TwistStamped()
    msg.twist.linear.z = SLOW
    probe.publisher(TwistStamped, "cmd_vel").publish(msg)
    # positions, not the joint velocity: that carries the table's vibration (~1 mm/s)
    probe.wait_for(lambda: joints(probe)[1][-1] > z0 + 0.2 * SLOW, "motion", axis=proc)

    def set_acceleration(value: float):
        req = SetParametersAtomically.Request(
            parameters=[
                Parameter(
                    name=name,
                    value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value),
                )
                for name in ("limits.max_acceleration", "servo.max_acceleration")
            ]
        )
        return probe.answer(
            SetParametersAtomically, "/feed_axis/set_parameters_atomically", req
        ).result

    result = set_acceleration(1e-6)
    assert not result.successful and "to stop" in result.reason, result.reason
    assert set_acceleration(1.0).successful
    t_set = now(probe)
    until(probe, proc, t_set + 0.5)
    t, z, _ = joints(probe)
    after = t >= t_set
    speed = (z[after][-1] - z[after][0]) / (t[after][-1] - t[after][0])
    assert speed == pytest.approx(SLOW, rel=0.1)  # still moving at the commanded speed


def test_a_trajectory_stamped_ahead_starts_at_its_stamp(axis):
    """A joint_trajectory stamped 0.8 s after the node's latest joint_states stamp holds the
    axis until the node's stamps reach it, then runs (as the JointTrajectoryController starts
    one at its header.stamp; before, the node started it when it took it): the node's clock
    of the stamps, origin + model time, in a real process (domain offset 19)."""
    proc, probe = axis(domain(19), "speed_factor:=1.0")
    pub = probe.publisher(JointTrajectory, "joint_trajectory")  # (it waits for the match)
    latest = probe.got("/joint_states")[-1]
    t0, z0 = stamp_s(latest), latest.position[0]
    start = t0 + 0.8
    m = JointTrajectory(joint_names=["feed_axis_joint"])
    m.header.stamp.sec, m.header.stamp.nanosec = int(start), round((start % 1.0) * 1e9)
    for tfs, dz in ((0.0, 0.0), (0.2, 0.002), (0.4, 0.002)):
        m.points.append(
            JointTrajectoryPoint(
                positions=[z0 + dz], time_from_start=Duration(nanosec=round(tfs * 1e9))
            )
        )
    pub.publish(m)
    until(probe, proc, start + 0.8)
    t, z, _ = joints(probe)
    held = (t >= t0) & (t <= start - 0.02)  # the kinematic axis' ruckig looks 10 ms ahead
    assert held.sum() > 500 and np.abs(z[held] - z0).max() < 1e-6, np.abs(z[held] - z0).max()
    # halfway through the ramp 0.1 s after the stamp (within the profile's following), at the
    # end after it
    half = np.argmin(np.abs(t - (start + 0.1)))
    assert z[half] - z0 == pytest.approx(0.001, abs=2e-5), (t[half] - start, z[half] - z0)
    assert z[-1] - z0 == pytest.approx(0.002, abs=2e-6)
