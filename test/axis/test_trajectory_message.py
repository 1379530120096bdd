# SPDX-License-Identifier: Apache-2.0
"""A joint_trajectory read from its CDR bytes (what the node takes and a bag holds,
axis/trajectory_message.py) against the message objects of two independent decoders: rclpy's
(the bytes serialized by rclpy) and rosbags' (its own serializer, also big endian). Every layout
whose padding differs (1–3 joints, positions with or without velocities and accelerations, an
effort on some points only, frame ids of every length mod 8, point counts odd and even), every
malformed message named, never a traceback; and what it costs at 10 000 points."""

from __future__ import annotations

import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis import trajectory_message
from ballscrew_ros.axis.commands import CommandRejected, trajectory_command
from ballscrew_ros.axis.trajectory_message import (
    LayoutError,
    TrajectoryArrays,
    from_cdr,
    from_message,
)
from ballscrew_ros.bag.types import typestore
from ballscrew_ros.servo import ProfileLimits, ServoLimits

TYPE = "trajectory_msgs/msg/JointTrajectory"
LIMITS = ServoLimits(0.5, 5.0, 0.0, 1.0, 0.5, ProfileLimits(0.5, 5.0, 100.0))


def message(
    n: int,
    joints: int = 1,
    fields: tuple[str, ...] = ("positions",),
    effort_every: int = 0,
    frame: str = "",
) -> JointTrajectory:
    """``n`` points 10 ms apart for joints j0, j1, ...; ``effort_every`` k: an effort on every
    k-th point only (0: none), which shifts the later points' padding."""
    m = JointTrajectory(joint_names=[f"j{i}" for i in range(joints)])
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = 12, 345
    for k in range(n):
        p = JointTrajectoryPoint(time_from_start=Duration(sec=k // 100, nanosec=(k % 100) * 10**7))
        for f in fields:
            setattr(p, f, [0.1 + 1e-3 * k + 1e-4 * i + 0.01 * len(f) for i in range(joints)])
        if effort_every and k % effort_every == 0:
            p.effort = [1.5] * joints
        m.points.append(p)
    return m


def assert_same(a: TrajectoryArrays, b: TrajectoryArrays) -> None:
    assert (a.header, a.joint_names) == (b.header, b.joint_names)
    np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-12)  # sec + nsec * 1e-9
    for x, y in zip(a.values, b.values):
        assert (x is None) == (y is None)
        if x is not None:  # decoded, not computed: the same doubles
            np.testing.assert_array_equal(x, y)


LAYOUTS = [
    (n, joints, fields, effort_every, frame)
    for n in (1, 2, 3, 4, 7)
    for joints in (1, 2, 3)
    for fields in (
        ("positions",),
        ("positions", "velocities"),
        ("positions", "velocities", "accelerations"),
    )
    for effort_every in (0, 2, 3)
    for frame in ("", "a", "abcd", "abcdefg")
]


def _rosbags(msg: JointTrajectory):
    """``msg`` as rosbags' dataclass, built field by field (not decoded from rclpy's bytes)."""
    t = typestore().types
    point = t["trajectory_msgs/msg/JointTrajectoryPoint"]
    return t[TYPE](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](
                sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec
            ),
            frame_id=msg.header.frame_id,
        ),
        joint_names=list(msg.joint_names),
        points=[
            point(
                positions=np.array(p.positions, dtype=float),
                velocities=np.array(p.velocities, dtype=float),
                accelerations=np.array(p.accelerations, dtype=float),
                effort=np.array(p.effort, dtype=float),
                time_from_start=t["builtin_interfaces/msg/Duration"](
                    sec=p.time_from_start.sec, nanosec=p.time_from_start.nanosec
                ),
            )
            for p in msg.points
        ],
    )


def test_the_bytes_give_what_both_decoders_give_in_every_layout(monkeypatch) -> None:
    """And a message whose points all have the same counts is read without a walk through
    its points: its first point's counts are the only ones read one by one."""
    store = typestore()
    walked = []
    counts = trajectory_message._Reader.counts
    monkeypatch.setattr(
        trajectory_message._Reader, "counts", lambda r: walked.append(1) or counts(r)
    )
    for n, joints, fields, effort_every, frame in LAYOUTS:
        msg = message(n, joints, fields, effort_every, frame)
        expected = from_message(msg)  # rclpy's object
        walked.clear()
        assert_same(from_cdr(serialize_message(msg)), expected)  # rclpy's bytes
        regular = not effort_every or n == 1  # an effort on point 0 only is irregular
        assert len(walked) == (1 if regular else 1 + n), (n, joints, fields, effort_every)
        theirs = _rosbags(msg)
        assert_same(from_message(theirs), expected)  # rosbags' object
        for little in (True, False):  # rosbags' bytes, in both byte orders
            data = bytes(store.serialize_cdr(theirs, TYPE, little_endian=little))
            assert_same(from_cdr(data), expected)


def test_a_trajectory_from_its_bytes_is_the_one_from_its_message() -> None:
    msg = message(50, 2, ("positions", "velocities"))
    msg.joint_names = ["other", "j"]
    a = trajectory_command(msg, "j", 0.0, 0.0, LIMITS, 0)
    b = trajectory_command(serialize_message(msg), "j", 0.0, 0.0, LIMITS, 0)
    assert a == b and len(b) == 50 and b.acceleration is None
    assert b[-1].position == msg.points[-1].positions[1]
    assert b[-1].velocity == msg.points[-1].velocities[1]


def _refused(msg: JointTrajectory, match: str) -> None:
    """Refused alike from the bytes and from the message object."""
    for form in (msg, serialize_message(msg)):
        with pytest.raises(CommandRejected, match=match):
            trajectory_command(form, "j0", 0.0, 0.0, LIMITS, 0)


def test_a_trajectory_that_does_not_fit_its_joint_names_is_named() -> None:
    msg = message(5, 2)
    msg.points[3].positions = [0.2]
    _refused(msg, r"^points\[3\]\.positions has 1 entries for 2 names$")
    msg = message(5, 1, ("positions", "velocities"))
    msg.points[2].velocities = [0.1, 0.2]
    _refused(msg, r"^points\[2\]\.velocities has 2 entries for 1 names$")
    msg = message(5, 1)
    msg.points[4].positions = []
    _refused(msg, r"^points\[4\]\.positions is empty$")
    msg = message(5, 1, ("positions", "velocities"))
    msg.points[1].velocities = []
    _refused(msg, r"^velocity given on some points only \(points\[1\] has none\)")
    msg = message(5, 1, ("positions", "accelerations", "velocities"))
    msg.points[1].positions = [float("nan")]
    _refused(msg, r"^points\[1\]\.position = nan is not finite$")
    _refused(message(0), "has no points")


def test_cut_or_foreign_bytes_are_refused_naming_the_fault() -> None:
    """Every cut of a message is refused (LayoutError) or, where rclpy's bytes run past the
    message's end, read whole; nothing else is raised."""
    data = serialize_message(message(3, 2, ("positions", "velocities"), 2, "ab"))
    whole = from_cdr(data)
    for cut in range(len(data)):
        try:
            assert_same(from_cdr(data[:cut]), whole)
        except LayoutError as exc:
            assert str(exc)
    with pytest.raises(LayoutError, match="not CDR: encapsulation 00070000"):
        from_cdr(b"\x00\x07\x00\x00" + data[4:])
    with pytest.raises(LayoutError, match="points: 1000000 points do not fit"):
        head = bytearray(serialize_message(message(0)))
        head[-4:] = (10**6).to_bytes(4, "little")
        from_cdr(bytes(head))


@settings(
    max_examples=300,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.data())
def test_mutated_bytes_are_read_or_refused_never_a_traceback(data) -> None:
    raw = bytearray(serialize_message(message(4, 2, ("positions", "velocities"), 3, "f")))
    for _ in range(data.draw(st.integers(1, 6))):
        k = data.draw(st.integers(0, len(raw) - 1))
        raw[k] = data.draw(st.integers(0, 255))
    try:
        trajectory_command(bytes(raw), "j1", 0.0, 0.0, LIMITS, 0)
    except CommandRejected as exc:
        assert str(exc)


def test_a_long_trajectory_is_read_from_its_bytes_without_an_object_per_point() -> None:
    """10 000 points (a part program's 100 s block): read from the bytes in a fraction of what
    the message object path costs, measured in the same run (the node used to take rclpy's
    objects: ~200 ms to deserialize, ~100 ms to read on the simulation thread). A ratio, not a
    time: a loaded machine slows both."""
    msg = message(10_000, 1, ("positions", "velocities", "accelerations"))
    data = serialize_message(msg)
    t0 = time.process_time()
    from_message(msg)
    objects = time.process_time() - t0
    t0 = time.process_time()
    for _ in range(5):
        from_cdr(data)
    from_bytes = (time.process_time() - t0) / 5
    assert from_bytes < objects / 4, (from_bytes, objects)
