# SPDX-License-Identifier: Apache-2.0
"""A three-axis machine: X, Y and Z feed axes, each a feed_axis node in its own namespace
(``/x_axis``, ...) with its own parameter file (config/machine/<axis>_axis.yaml, loaded on top
of config/feed_axis.yaml). Two ways to run them, the same nodes either way:

- ``processes`` (default): one ``ballscrew-axis`` process per axis, as launch/machine.launch.py
  starts them; each axis has a core's worth of GIL to itself.
- ``one process``: every axis node in this process on one executor, and one simulation thread
  that runs the output periods of all axes (ros/pacer.py); less overhead per axis (one
  rclpy/DDS participant, one executor, one wake-up per period for the machine), but the axes
  share one GIL and one core for their periods.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.node_settings import NODE_CONFIG
from ballscrew_ros.params import ParameterError
from ballscrew_ros.ros.environment import local_ros_env

CONFIG = Path(__file__).resolve().parent.parent / "config"
MACHINE_CONFIG = CONFIG / "machine"
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisSpec:
    """One axis of the machine."""

    name: str  # "x"
    params_file: Path  # on top of config/feed_axis.yaml

    @property
    def namespace(self) -> str:
        return f"/{self.name}_axis"

    def ros_args(self, extra: list[str]) -> list[str]:
        """The node's ROS arguments (after ``--ros-args``): its file, namespace, then ``extra``."""
        return ["--params-file", str(self.params_file), "-r", f"__ns:={self.namespace}", *extra]


def machine_axes(names: list[str], config_dir: Path = MACHINE_CONFIG) -> list[AxisSpec]:
    """The axes ``names`` with their parameter files; ParameterError names a missing one."""
    axes = []
    for name in names:
        path = config_dir / f"{name}_axis.yaml"
        if not path.is_file():
            raise ParameterError(f"axis {name!r}: no parameter file {path}")
        axes.append(AxisSpec(name, path))
    if len({a.name for a in axes}) != len(axes):
        raise ParameterError(f"axes {names}: each axis once")
    return axes


def start_processes(
    axes: list[AxisSpec], extra: list[str], domain_id: int | None = None, **popen: Any
) -> list[subprocess.Popen[bytes]]:
    """One ``ballscrew-axis`` process per axis (localhost discovery), each in a session of its
    own: a Ctrl-C at the terminal reaches only this process, which passes one SIGINT on
    (:func:`wait_processes`), so no axis is interrupted a second time while it closes its bag."""
    env = local_ros_env(domain_id)
    return [
        subprocess.Popen(
            [sys.executable, "-m", "ballscrew_ros.cli.axis", "--ros-args", *a.ros_args(extra)],
            env=env,
            start_new_session=True,
            **popen,
        )
        for a in axes
    ]


def wait_processes(procs: list[subprocess.Popen[bytes]]) -> int:
    """Until one exits, or SIGINT/SIGTERM here; then SIGINT to the rest and wait. Worst code."""
    stop = [False]

    def on_signal(_sig: int, _frame: FrameType | None) -> None:
        stop[0] = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not stop[0] and all(p.poll() is None for p in procs):
            time.sleep(0.1)
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = []
        for p in procs:
            try:
                codes.append(p.wait(60))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(p.wait())
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    return max(codes, key=abs, default=0)


def run_one_process(axes: list[AxisSpec], extra: list[str]) -> int:
    """Every axis node in this process on one SingleThreadedExecutor, until SIGINT/SIGTERM (0)
    or until an axis' simulation thread died and was reported (EXIT_SIMULATION_FAILED)."""
    import rclpy
    from rclpy.exceptions import (
        InvalidParameterTypeException,
        InvalidParameterValueException,
    )
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from ballscrew_ros.ros.environment import keep_discovery_local
    from ballscrew_ros.ros.node import EXIT_SIMULATION_FAILED, FeedAxisNode
    from ballscrew_ros.ros.signals import Stopping, spin_until_shutdown

    keep_discovery_local()
    nodes: list[FeedAxisNode] = []
    stopping = Stopping("ballscrew-machine")
    try:
        with rclpy.init(args=["ballscrew-machine"], signal_handler_options=SignalHandlerOptions.NO):
            for a in axes:
                try:
                    nodes.append(
                        FeedAxisNode(
                            cli_args=[
                                "--ros-args",
                                "--params-file",
                                str(NODE_CONFIG),
                                *a.ros_args(extra),
                            ]
                        )
                    )
                except (
                    BallscrewError,
                    InvalidParameterValueException,
                    InvalidParameterTypeException,
                ) as exc:
                    print(f"ballscrew-machine: {a.namespace}: {exc}", file=sys.stderr)
                    return 2
            rclpy.get_default_context().on_shutdown(stopping.event.set)
            executor = SingleThreadedExecutor()
            for node in nodes:  # compiled (or loaded from numba's cache) before the pacing
                node.prepare(threading.Event())  # starts: no lag warning at the start
                executor.add_node(node)
                node.get_logger().info("axis running (one process for the machine)")
                # the simulation thread died: the machine ends (non-zero), as one axis would
                node.on_fatal(stopping.event.set)
            spinner = threading.Thread(
                target=spin_until_shutdown, args=(executor,), name="executor", daemon=True
            )
            spinner.start()
            FeedAxisNode.start_together(nodes)
            try:
                stopping.event.wait()
            finally:
                for node in nodes:  # finalize the recordings while ROS still runs
                    node.stop()
                executor.shutdown(timeout_sec=1.0)
                spinner.join(timeout=5.0)
    finally:
        for node in nodes:
            node.stop()
        Stopping.ignore_late_signals()
    return EXIT_SIMULATION_FAILED if any(node.failure for node in nodes) else 0
