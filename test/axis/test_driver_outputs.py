# SPDX-License-Identifier: Apache-2.0
"""Each output period's messages as the node packs them (ros/cdr.py, pure) from the driver's
rows in-process, read back with rosbags: with publish_clock, one /clock per output period whose
time is that period's stamp, exactly k × the output period, and the IMU stamped alike, also
across a reset (test/ros/test_node_axis.py's /clock test saw this over DDS, as far as its probe
kept up with a node running as fast as it can; it keeps what only a process shows)."""

from __future__ import annotations

from axis_run import AxisRun, twist

from ballscrew_ros.axis.driver import CMD_VEL
from ballscrew_ros.bag.types import decode_cdr
from ballscrew_ros.ros import cdr

PERIOD_NS = 1_000_000


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_one_clock_per_output_period_on_the_output_grid():
    run = AxisRun(publish_clock=True, pose_rate=100, command_timeout=0.0)
    assert not run.send((CMD_VEL, twist(0.01)))
    every = run.structure.pose_every
    assert every == 10
    seen = []
    for k in range(1, 301):
        if k == 151:
            run.send(reset=True)
        row = run.period()
        out = dict(
            cdr.output_cdr(
                row,
                0,
                run.stamps_ns[-1],
                run.frames,
                run.driver.settings.gravity,
                (k - 1) % every == 0,
                run.structure.publish_clock,
            )
        )
        clock = _ns(decode_cdr(out["clock"], "rosgraph_msgs/msg/Clock").clock)
        imu = _ns(decode_cdr(out["imu"], "sensor_msgs/msg/Imu").header.stamp)
        seen.append((clock, imu, "joint_states" in out))
    # integers: k output periods of 1 ms, no float sum, continuous over the reset
    assert [c for c, _, _ in seen] == [k * PERIOD_NS for k in range(1, 301)]
    assert all(imu == clock for clock, imu, _ in seen)
    assert [k for k, (_, _, pose) in enumerate(seen) if pose] == list(range(0, 300, every))
