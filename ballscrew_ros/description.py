# SPDX-License-Identifier: Apache-2.0
"""Robot descriptions (URDF) for robot_state_publisher, made from the one axis in
urdf/ballscrew_axis.urdf: an axis under a namespace, and the three-axis machine. Pure; no ROS.

The axis' own frame is MODEL.md's: z along the screw. In the machine every axis is mounted on
one root link, ``machine`` (REP 103: x forward, y left, z up), by a fixed joint that turns the
screw's +z into the machine direction the axis moves in (x and y horizontal, z up; the Z axis
is vertical, as config/machine/z_axis.yaml's gravity_axial says). Links and joints carry the
axis namespace (``x_axis/feed_axis_joint``, ``x_axis/accelerometer``): the names the nodes
publish in joint_states and the frames of their messages, so robot_state_publisher runs with no
frame_prefix.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

MACHINE_ROOT = "machine"
AXIS_ROOT = "feed_axis_base"  # the root link of urdf/ballscrew_axis.urdf


@dataclass(frozen=True)
class Mount:
    """Where an axis sits in the machine frame: its base origin [m] and the rotation (URDF rpy,
    rad) that takes the screw's +z to the machine direction of travel."""

    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


#: the machine of launch/machine.launch.py and ballscrew-machine (ros/machine.py AXES). The
#: rotations are the point (REP 103 directions); the positions only keep the screws apart
#: (each 1 m long, from its base along its direction).
MACHINE_MOUNTS = {
    "x": Mount((-0.5, 0.0, 0.0), (0.0, math.pi / 2, 0.0)),  # screw z → machine +x
    "y": Mount((0.0, -0.5, 0.15), (-math.pi / 2, 0.0, 0.0)),  # screw z → machine +y
    "z": Mount((0.0, 0.6, 0.0), (0.0, 0.0, 0.0)),  # screw z = machine +z (up)
}


def _prefix(robot: ET.Element, prefix: str) -> None:
    """``prefix`` + "/" before every link and joint name and every reference to a link."""
    if not prefix:
        return
    for element in robot:
        if element.tag in ("link", "joint"):
            element.set("name", f"{prefix}/{element.get('name')}")
    for tag in ("parent", "child"):
        for element in robot.iter(tag):
            element.set("link", f"{prefix}/{element.get('link')}")


def axis_description(urdf: str, namespace: str = "") -> str:
    """The axis of ``urdf`` with its links and joints under ``namespace`` (leading/trailing
    slashes ignored; '' leaves them as they are), as a node in that namespace names them."""
    robot = ET.fromstring(urdf)
    _prefix(robot, namespace.strip("/"))
    return ET.tostring(robot, encoding="unicode")


def machine_description(urdf: str, mounts: dict[str, Mount] = MACHINE_MOUNTS) -> str:
    """One robot: the ``machine`` root link and, for each axis name in ``mounts`` ("x"), the
    axis of ``urdf`` under ``<name>_axis/`` fixed to the root by ``<name>_axis/mount``."""
    machine = ET.Element("robot", name="ballscrew_machine")
    ET.SubElement(machine, "link", name=MACHINE_ROOT)
    for name, mount in mounts.items():
        ns = f"{name}_axis"
        axis = ET.fromstring(urdf)
        _prefix(axis, ns)
        machine.extend(list(axis))
        joint = ET.SubElement(machine, "joint", name=f"{ns}/mount", type="fixed")
        ET.SubElement(joint, "parent", link=MACHINE_ROOT)
        ET.SubElement(joint, "child", link=f"{ns}/{AXIS_ROOT}")
        ET.SubElement(
            joint,
            "origin",
            xyz=" ".join(f"{v:g}" for v in mount.xyz),
            rpy=" ".join(f"{v:.17g}" for v in mount.rpy),
        )
    ET.indent(machine)
    return ET.tostring(machine, encoding="unicode")
