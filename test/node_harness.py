# SPDX-License-Identifier: Apache-2.0
"""Test harness for the feed_axis node: the node in its own process (the venv's python), and a
probe node in the test process on its own context, both on the test's ROS_DOMAIN_ID with
localhost discovery. Waits have generous timeouts only so that a broken node fails the test
instead of hanging it; nothing asserts on speed."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ballscrew_ros.ros.environment import keep_discovery_local, local_ros_env

WAIT = 180.0   # s: only a bound against hanging
SETTLE = 1.0   # s after a publisher matched before the first message
#: test settings: a coarse Newmark step so the reference backend runs at a useful speed
FAST_MODEL = ("-p", "model.integrator.dt:=0.0001")


ros_env = local_ros_env


class AxisProcess:
    """``ballscrew-axis`` in a subprocess; its output goes to ``log``."""

    def __init__(self, domain_id: int, log: Path, *params: str,
                 extra: tuple[str, ...] = (), ros: tuple[str, ...] = (),
                 preexec: Callable[[], None] | None = None) -> None:
        """``params``: name:=value; ``extra``: options of ballscrew-axis; ``ros``: further ROS
        arguments (``-r __ns:=/x_axis``); ``preexec`` runs in the child before the node."""
        self.log_path = log
        self._log = open(log, "w")
        args = [sys.executable, "-m", "ballscrew_ros.cli.axis", *extra, "--ros-args",
                *FAST_MODEL, *(x for p in params for x in ("-p", p)), *ros]
        self.proc = subprocess.Popen(args, env=ros_env(domain_id), stdout=self._log,
                                     stderr=subprocess.STDOUT, preexec_fn=preexec)

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 60.0) -> int:
        """Send ``sig`` and wait; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


class Probe:
    """A node in the test process that records what it receives, on its own context."""

    def __init__(self, domain_id: int, name: str = "probe") -> None:
        keep_discovery_local()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.msgs: dict[str, list[Any]] = defaultdict(list)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:   # context shut down by close()
            pass

    def subscribe(self, msg_type: type, topic: str, depth: int = 10000) -> None:
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)

        def keep(m: Any) -> None:
            with self.lock:
                self.msgs[topic].append(m)
        self.node.create_subscription(msg_type, topic, keep, qos)

    def got(self, topic: str) -> list[Any]:
        with self.lock:
            return list(self.msgs[topic])

    def publisher(self, msg_type: type, topic: str) -> Any:
        pub = self.node.create_publisher(msg_type, topic, 10)
        self.wait_for(lambda: pub.get_subscription_count() > 0, f"a subscriber on {topic}")
        # matched here does not mean matched there yet: a message published before the node's
        # reader knows this writer is dropped, so give discovery a moment to finish both ways
        time.sleep(SETTLE)
        return pub

    def wait_for(self, predicate: Callable[[], bool], what: str, timeout: float = WAIT,
                 axis: AxisProcess | None = None) -> None:
        end = time.monotonic() + timeout
        while not predicate():
            if axis is not None and axis.proc.poll() is not None:
                raise AssertionError(f"the node exited while waiting for {what}:\n{axis.log()}")
            if time.monotonic() > end:
                detail = f"\nnode log:\n{axis.log()}" if axis is not None else ""
                raise AssertionError(f"timed out waiting for {what}{detail}")
            time.sleep(0.02)

    def call(self, srv_type: type, name: str, request: Any) -> Any:
        client = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=WAIT):
            raise AssertionError(f"service {name} did not appear")
        future = client.call_async(request)
        self.wait_for(future.done, f"the answer of {name}")
        return future.result()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def stamp_s(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def diag_values(msg: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}
