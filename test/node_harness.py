# SPDX-License-Identifier: Apache-2.0
"""Test harness for the feed_axis node, on the stress rig (ballscrew_ros/stress/rig.py): the node
in its own process (the venv's python), and a probe node in the test process on its own context,
both on the test's ROS_DOMAIN_ID with localhost discovery. What is the tests' own: their model
settings, and waits that fail the test with the node's log. Waits have generous timeouts only so
that a broken node fails the test instead of hanging it; nothing asserts on speed."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.stress import rig

WAIT = 180.0  # s: only a bound against hanging
#: test settings: a coarse Newmark step so the reference backend runs at a useful speed, and a
#: drive cycle that is a whole number of those steps (the node runs the servo drive by default)
FAST_MODEL = ("-p", "model.integrator.dt:=0.0001", "-p", "servo.cycle:=0.0005")


# the rig's, under the names the tests import from here
ros_env = local_ros_env
stamp_s = rig.stamp_s
diag_values = rig.diag_values


class AxisProcess(rig.AxisNode):
    """The rig's node process with the tests' model (FAST_MODEL) and their way of writing
    parameters."""

    def __init__(
        self,
        domain_id: int,
        log: Path,
        *params: str,
        extra: tuple[str, ...] = (),
        ros: tuple[str, ...] = (),
        preexec: Callable[[], None] | None = None,
        code: str = "",
    ) -> None:
        """``params``: name:=value; ``extra``: options of ballscrew-axis; ``ros``: further ROS
        arguments (``-r __ns:=/x_axis``); ``preexec`` and ``code``: as the rig's."""
        super().__init__(
            domain_id,
            log,
            ros_args=(*FAST_MODEL, *(x for p in params for x in ("-p", p)), *ros),
            options=extra,
            preexec=preexec,
            code=code,
        )


class Probe(rig.Probe):
    """The stress rig's probe (a node on its own context, spun on a thread, closed in the order
    rclpy needs) with what the tests ask of it: the messages of a topic, waits that fail the
    test (naming what was awaited and the node's log) and answered service calls."""

    def subscribe(
        self,
        msg_type: type,
        topic: str,
        keep: bool | Callable[[Any], Any] = True,
        depth: int = 10000,
        raw: bool = False,
    ) -> None:
        super().subscribe(msg_type, topic, keep, depth, raw)  # deep: every message is kept

    def got(self, topic: str) -> list[Any]:  # type: ignore[override]
        return [m for _, m in super().got(topic)]

    def wait_for(
        self,
        predicate: Callable[[], bool],
        what: str,
        timeout: float = WAIT,
        axis: AxisProcess | None = None,
    ) -> None:
        end = time.monotonic() + timeout
        while not predicate():
            if axis is not None and axis.proc.poll() is not None:
                raise AssertionError(f"the node exited while waiting for {what}:\n{axis.log()}")
            if time.monotonic() > end:
                detail = f"\nnode log:\n{axis.log()}" if axis is not None else ""
                raise AssertionError(f"timed out waiting for {what}{detail}")
            time.sleep(0.02)

    def answer(self, srv_type: type, name: str, request: Any) -> Any:
        """The response of one call of ``name``; fails the test when there is none."""
        response, seconds = self.call(srv_type, name, request, timeout=WAIT)
        if response is None:
            raise AssertionError(f"no answer of {name} within {seconds:.0f} s")
        return response


def move_and_settle(probe: Any, axis: AxisProcess, dz: float, seconds: float) -> None:
    """A positions-only joint_trajectory of ``dz`` [m] in ``seconds`` from where the axis is,
    and its end: the table past 99 % of the move, then 0.3 s of model time of settling (the
    probe subscribes /joint_states before)."""
    probe.wait_for(lambda: len(probe.got("/joint_states")) > 10, "joint_states", axis=axis)
    z0 = probe.got("/joint_states")[-1].position[0]
    m = JointTrajectory(joint_names=["feed_axis_joint"])
    whole = int(seconds)
    m.points.append(
        JointTrajectoryPoint(
            positions=[z0 + dz],
            time_from_start=Duration(sec=whole, nanosec=round((seconds - whole) * 1e9)),
        )
    )
    probe.publisher(JointTrajectory, "joint_trajectory").publish(m)
    probe.wait_for(
        lambda: probe.got("/joint_states")[-1].position[0] > z0 + 0.99 * dz,
        "the move's end",
        axis=axis,
    )
    t_end = stamp_s(probe.got("/joint_states")[-1])
    probe.wait_for(
        lambda: stamp_s(probe.got("/joint_states")[-1]) > t_end + 0.3, "settling", axis=axis
    )


def run_node_script(
    script: str, domain_id: int, *args: str, timeout: float = 180.0
) -> tuple[dict[str, Any], str]:
    """Run ``script`` (a Python program that makes the node in its own process, drives it in
    process and prints a JSON object last) with ``args`` on ``domain_id``, localhost discovery;
    (that object, the script's stderr: the node's log). A failed script fails the test."""
    run = subprocess.run(
        [sys.executable, "-c", script, *args],
        env=local_ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1]), run.stderr
