# SPDX-License-Identifier: Apache-2.0
"""The three-axis machine: ballscrew-machine with X, Y, Z in their namespaces, as processes and
in one process (domain offsets 32–33), observed over ROS; the vertical Z axis' table weight as
an axial load (Session, no ROS); the launch file's nodes (when launch_ros is installed)."""

from __future__ import annotations

import importlib.util
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from domains import domain
from node_harness import FAST_MODEL, AxisProcess, Probe, ros_env
from sensor_msgs.msg import Imu, JointState
from test_node_recorder import decoded

from ballscrew_ros.cli.machine import main as machine_main
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.replay import replay
from ballscrew_ros.session import AxisCommand, Session

ROOT = Path(__file__).resolve().parents[2]
G = 9.80665


def test_table_weight_is_an_axial_force_on_the_worktable():
    params = load_params(overrides={"integrator.dt": 1e-4})
    weight = -params.geometry.table_mass * G
    with_weight = Session(params, axial_weight=weight)
    as_command = Session(params, command=AxisCommand(load=Load.axial(weight)))
    horizontal = Session(params)
    a, b, h = (s.advance(20) for s in (with_weight, as_command, horizontal))
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=0, atol=1e-9)
    # at rest the screw carries the weight: the axial contact force changes by m·g
    assert abs(abs(a.contact_force[-1, 2] - h.contact_force[-1, 2]) - abs(weight)) < 0.02 * abs(
        weight
    )
    with_weight.reset()  # back to the equilibrium under the weight
    np.testing.assert_allclose(with_weight.advance(20).q, a.q, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("domain", "mode"), [(domain(32), []), (domain(33), ["--one-process"])])
def test_three_axes_in_their_namespaces(tmp_path, domain, mode):
    with open(tmp_path / "machine.log", "w") as log:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ballscrew_ros.cli.machine",
                *mode,
                "--ros-args",
                *FAST_MODEL,
                "-p",
                "speed_factor:=0.0",
            ],
            env=ros_env(domain),
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        probe = Probe(domain)
        try:
            for a in "xyz":
                probe.subscribe(Imu, f"/{a}_axis/worktable/imu")
                probe.subscribe(JointState, f"/{a}_axis/joint_states")
            for a in "xyz":
                probe.wait_for(
                    lambda a=a: len(probe.got(f"/{a}_axis/joint_states")) > 20,
                    f"/{a}_axis/joint_states",
                )
            imu = {a: probe.got(f"/{a}_axis/worktable/imu")[-1] for a in "xyz"}
            effort = {a: probe.got(f"/{a}_axis/joint_states")[-1].effort[0] for a in "xyz"}
        finally:
            probe.close()
            proc.send_signal(signal.SIGINT)
            code = proc.wait(120)
    assert code == 0, (tmp_path / "machine.log").read_text()
    assert {a: m.header.frame_id for a, m in imu.items()} == {
        a: f"{a}_axis/accelerometer" for a in "xyz"
    }
    weight = load_params().geometry.table_mass * G
    assert abs(effort["x"] - effort["y"]) < 0.02 * weight  # horizontal axes alike
    assert abs(abs(effort["z"] - effort["x"]) - weight) < 0.05 * weight, effort


def test_a_vertical_axis_replays_exactly(tmp_path):
    """The weight comes back from the recorded parameters: replay equals the live run."""
    bag = tmp_path / "z"
    axis = AxisProcess(
        domain(34),
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        "command_timeout:=0.0",
        "axis.gravity_axial:=-9.80665",
        f"record.path:={bag}",
    )
    probe = Probe(domain(34))
    try:
        probe.subscribe(JointState, "joint_states")
        probe.wait_for(lambda: len(probe.got("joint_states")) > 20, "joint_states", axis=axis)
    finally:
        probe.close()
        assert axis.stop() == 0, axis.log_path.read_text()
    replay(bag, tmp_path / "r")
    live, again = decoded(bag), decoded(tmp_path / "r")
    assert live.keys() == again.keys() and len(live) > 100
    assert [k for k in live if live[k] != again[k]] == []


def test_an_unknown_axis_is_refused(capsys):
    assert machine_main(["--axes", "x,w"]) == 2
    assert "axis 'w'" in capsys.readouterr().err


@pytest.mark.skipif(
    importlib.util.find_spec("launch_ros") is None,
    reason="launch_ros is not installed (a ROS install has it; pip-only has not)",
)
def test_the_launch_file_starts_three_axes_with_tf():
    spec = importlib.util.spec_from_file_location(
        "machine_launch", ROOT / "launch" / "machine.launch.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from launch_ros.actions import Node

    nodes = [e for e in module.generate_launch_description().entities if isinstance(e, Node)]
    assert len(nodes) == 6  # feed_axis and robot_state_publisher per axis
