# SPDX-License-Identifier: Apache-2.0
"""The machine's robot description (ballscrew_ros/description.py, what launch/machine.launch.py
gives robot_state_publisher; issue 22 item 6, domain offset 63): one tree with the root
``machine``, each axis mounted in its REP 103 direction, and every joint and frame the three
axis nodes really publish (started as ballscrew-machine starts them) is in it."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from domains import domain
from geometry_msgs.msg import AccelStamped
from node_harness import AxisProcess, Probe
from sensor_msgs.msg import Imu, JointState

from ballscrew_ros.description import MACHINE_MOUNTS, axis_description, machine_description
from ballscrew_ros.ros.machine import AXES, machine_axes

ROOT = Path(__file__).resolve().parents[2]
URDF = (ROOT / "urdf" / "ballscrew_axis.urdf").read_text()
#: the machine direction each axis travels in (REP 103: x forward, y left, z up)
DIRECTION = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def _tree(urdf: str) -> tuple[set[str], dict[str, ET.Element]]:
    """The link names and, by child link, the joint that holds it (one parent per link)."""
    robot = ET.fromstring(urdf)
    links = {e.get("name") for e in robot.findall("link")}
    assert len(links) == len(robot.findall("link")), "a link name twice"
    parent_joint: dict[str, ET.Element] = {}
    for joint in robot.findall("joint"):
        child = joint.find("child").get("link")
        assert child not in parent_joint, f"link {child} has two parent joints"
        assert {child, joint.find("parent").get("link")} <= links, joint.get("name")
        parent_joint[child] = joint
    return links, parent_joint


def _roots(urdf: str) -> set[str]:
    links, parent_joint = _tree(urdf)
    for link in links:  # every link reaches a root (no cycles)
        seen = set()
        while link in parent_joint:
            assert link not in seen, f"a cycle through {link}"
            seen.add(link)
            link = parent_joint[link].find("parent").get("link")
    return links - set(parent_joint)


def _rotation(rpy: str) -> np.ndarray:
    """URDF rpy (fixed axes x, y, z) → rotation matrix Rz(y)·Ry(p)·Rx(r)."""
    r, p, y = (float(v) for v in rpy.split())
    cx, sx, cy, sy, cz, sz = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def test_the_machine_is_one_tree_with_each_screw_in_its_rep103_direction():
    machine = machine_description(URDF)
    assert _roots(machine) == {"machine"}
    assert set(MACHINE_MOUNTS) == set(AXES)
    _, parent_joint = _tree(machine)
    for axis in AXES:
        mount = parent_joint[f"{axis}_axis/feed_axis_base"]
        assert mount.get("type") == "fixed" and mount.find("parent").get("link") == "machine"
        screw = _rotation(mount.find("origin").get("rpy")) @ np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(screw, DIRECTION[axis], atol=1e-9)
        joint = parent_joint[f"{axis}_axis/worktable"]
        assert (
            joint.get("type") == "prismatic" and joint.get("name") == f"{axis}_axis/feed_axis_joint"
        )


def test_an_axis_under_a_namespace_names_what_its_node_names():
    links, parent_joint = _tree(axis_description(URDF, "/x_axis/"))
    assert {"x_axis/feed_axis_base", "x_axis/accelerometer"} <= links
    assert parent_joint["x_axis/worktable"].get("name") == "x_axis/feed_axis_joint"
    assert _roots(axis_description(URDF)) == {"feed_axis_base"}


def test_every_joint_and_frame_the_machine_publishes_is_in_its_description(tmp_path):
    """The three axes, each with its machine parameter file and namespace: the joint names of
    their joint_states and the frames of imu and accel are links/joints of the description."""
    axes = machine_axes(list(AXES))
    procs = [
        AxisProcess(
            domain(63), tmp_path / f"{a.name}.log", "speed_factor:=0.0", ros=tuple(a.ros_args([]))
        )
        for a in axes
    ]
    probe = Probe(domain(63))
    try:
        for a in axes:
            for msg_type, topic in (
                (JointState, "joint_states"),
                (Imu, "worktable/imu"),
                (AccelStamped, "worktable/accel"),
            ):
                probe.subscribe(msg_type, f"{a.namespace}/{topic}")
        for a, proc in zip(axes, procs):
            for topic in ("joint_states", "worktable/imu", "worktable/accel"):
                name = f"{a.namespace}/{topic}"
                probe.wait_for(lambda name=name: probe.got(name), name, axis=proc)
        joints = {n for a in axes for m in probe.got(f"{a.namespace}/joint_states") for n in m.name}
        frames = {
            m.header.frame_id
            for a in axes
            for topic in ("worktable/imu", "worktable/accel")
            for m in probe.got(f"{a.namespace}/{topic}")
        }
    finally:
        probe.close()
        codes = [p.stop() for p in procs]
    assert codes == [0, 0, 0], [p.log() for p in procs]
    robot = ET.fromstring(machine_description(URDF))
    # per axis the prismatic joint and, the nodes running the servo drive, the motor's
    assert len(joints) == 6 and len(frames) == 6, (joints, frames)
    assert joints <= {j.get("name") for j in robot.findall("joint")}, joints
    assert frames <= {link.get("name") for link in robot.findall("link")}, frames
