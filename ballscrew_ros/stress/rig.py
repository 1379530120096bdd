# SPDX-License-Identifier: Apache-2.0
"""The rig of every node process the project starts to probe it (the stress experiments, the
node benchmarks, the tests): the feed_axis node in its own process (this interpreter, the shipped
parameters, localhost discovery, the caller's ROS_DOMAIN_ID) and a probe node in this process on
its own rclpy context that publishes commands, calls services and keeps what arrives. Every wait
is bounded, so a hung node fails a run instead of hanging it."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ballscrew_ros.ros.environment import keep_discovery_local, local_ros_env

if TYPE_CHECKING:  # rclpy is imported where a probe starts (the runner imports this module)
    from rclpy.client import Client
    from rclpy.publisher import Publisher
from ballscrew_ros.stress.children import (
    die_with_parent,
    kill_group,
    module_argv,
    register,
    rss_mb,
)

START_TIMEOUT = 120.0  # s for the node to publish its first imu message (numba compile, load)
CLIENT_DEPTH = 1000  # responses a service client keeps (the storms' bursts are 50)
SETTLE = 1.0  # s after a publisher matched, for discovery to finish both ways
AXIS_MODULE = "ballscrew_ros.cli.axis"  # ballscrew-axis


class AxisNode:
    """``ballscrew-axis`` in a subprocess of its own session (so a stop takes what it started
    with it) that the kernel kills when its starter ends however it ends; its output goes to
    ``log_path``. Every user of a node process starts it here: the
    stress experiments, the node benchmarks and the tests (test/node_harness.py adds the tests'
    model settings)."""

    def __init__(
        self,
        domain_id: int,
        log_path: Path,
        params: Mapping[str, Any] | None = None,
        namespace: str = "",
        ros_args: Sequence[str] = (),
        options: Sequence[str] = (),
        preexec: Callable[[], None] | None = None,
        code: str = "",
    ) -> None:
        """``params``: node parameters (name → value); ``ros_args``: further ROS arguments
        (``-p name:=value``, ``-r joint_states:=/x``); ``options``: those of ballscrew-axis
        before ``--ros-args``; ``preexec`` runs in the child before the node (a resource
        limit); ``code``: a Python program run instead of the node's module (one that alters
        the node, then calls its main with these arguments)."""
        self.log_path = log_path
        self.namespace = namespace
        args = [*options, "--ros-args"]
        if namespace:
            args += ["-r", f"__ns:={namespace}"]
        for name, value in (params or {}).items():
            args += ["-p", f"{name}:={_ros_value(value)}"]
        args += ros_args
        argv = [sys.executable, "-c", code, *args] if code else module_argv(AXIS_MODULE, *args)
        self._log = open(log_path, "w")  # noqa: SIM115 - open for the child's life
        self.proc = subprocess.Popen(
            argv,
            env=local_ros_env(domain_id),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=die_with_parent(preexec),  # no node outlives its starter
        )
        register(self.proc.pid)

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def rss_mb(self) -> float:
        return rss_mb(self.proc.pid)

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def kill9(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(30)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 60.0) -> int:
        """``sig`` (SIGINT: the node finalizes a recording), SIGKILL to its process group past
        ``timeout``; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                kill_group(self.proc)
                self.proc.wait(30)
        kill_group(self.proc)  # what it left behind in its group
        if not self._log.closed:
            self._log.close()
        return self.proc.returncode


def _ros_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_value(v) for v in value) + "]"
    return str(value)


class Probe:
    """A node in this process on its own context; callbacks run on a spinning thread."""

    def __init__(self, domain_id: int, name: str = "stress_probe") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        keep_discovery_local()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.msgs: dict[str, list[tuple[float, Any]]] = defaultdict(list)
        self._clients: dict[str, Any] = {}
        self.spin_error = ""
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception as exc:  # noqa: BLE001 - the context shut down under it (close), or a bug
            if self.context.ok():
                self.spin_error = repr(exc)

    def subscribe(
        self,
        msg_type: type,
        topic: str,
        keep: bool | Callable[[Any], Any] = True,
        depth: int = 1000,
        raw: bool = False,
    ) -> None:
        """Count every message with its monotonic arrival time, and store the message (``keep``
        True), nothing (False) or what ``keep`` makes of it (a callable); ``raw``: the message
        as its CDR bytes."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        counts = self.msgs[topic]

        def on_msg(m: Any) -> None:
            kept = keep(m) if callable(keep) else (m if keep else None)
            with self.lock:
                counts.append((time.monotonic(), kept))

        self.node.create_subscription(msg_type, topic, on_msg, qos, raw=raw)

    def got(self, topic: str, since: float = 0.0) -> list[tuple[float, Any]]:
        with self.lock:
            return [x for x in self.msgs[topic] if x[0] >= since]

    def latest(self, topic: str) -> Any:
        """The newest message kept of ``topic`` (None before the first), without copying the
        rest: for waits that poll while a fast node's messages pile up (a copy of them all per
        poll, under load, starved the probe's own spinning thread of the GIL)."""
        with self.lock:
            got = self.msgs[topic]
            return got[-1][1] if got else None

    def count(self, topic: str, since: float = 0.0, until: float = math.inf) -> int:
        with self.lock:
            return sum(1 for t, _ in self.msgs[topic] if since <= t < until)

    def publisher(self, msg_type: type, topic: str, depth: int = 10) -> Any:
        pub: Publisher[Any] = self.node.create_publisher(msg_type, topic, depth)
        wait_for(lambda: pub.get_subscription_count() > 0, f"a subscriber on {topic}", 60.0)
        time.sleep(SETTLE)
        return pub

    def client(self, srv_type: type, name: str) -> Any:
        if name not in self._clients:
            # a burst of calls needs a response history as deep as the burst: with the default
            # depth 10 the client itself drops answers the node sent (KEEP_LAST)
            from rclpy.qos import QoSProfile

            client: Client[Any, Any] = self.node.create_client(
                srv_type, name, qos_profile=QoSProfile(depth=CLIENT_DEPTH)
            )
            if not client.wait_for_service(timeout_sec=60.0):
                raise RuntimeError(f"service {name} did not appear")
            self._clients[name] = client
        return self._clients[name]

    def call(
        self, srv_type: type, name: str, request: Any, timeout: float = 30.0
    ) -> tuple[Any, float]:
        """(response or None when unanswered within ``timeout``, seconds to the answer)."""
        future = self.client(srv_type, name).call_async(request)
        t0 = time.monotonic()
        done = wait_until(future.done, timeout)
        return (future.result() if done else None), time.monotonic() - t0

    def wait_started(self, axis: AxisNode, imu_topic: str) -> None:
        """Until the node published on ``imu_topic`` (subscribed before)."""

        def started() -> bool:
            if not axis.alive:
                raise RuntimeError(f"the node exited at start:\n{axis.log()[-2000:]}")
            if self.spin_error:
                raise RuntimeError(f"the probe stopped: {self.spin_error}")
            return self.count(imu_topic) > 0

        wait_for(started, f"the first message on {imu_topic}", START_TIMEOUT)

    def healthy(self) -> None:
        """Raise when the probe's own spinning stopped (its figures would be meaningless)."""
        if self.spin_error:
            raise RuntimeError(f"the probe stopped: {self.spin_error}")

    def close(self) -> None:
        """Stop spinning and wait for the spinning thread before the node and the context go
        (destroying them under a callback in flight can crash the process)."""
        self.executor.shutdown(timeout_sec=5.0)
        self._thread.join(10.0)
        if self._thread.is_alive():  # a wait set still holds them: leave them to the process
            print("probe: the spinning thread did not stop; node left undestroyed", file=sys.stderr)
            return
        self.node.destroy_node()
        self.context.try_shutdown()


def wait_until(predicate: Callable[[], bool], timeout: float) -> bool:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


def wait_for(predicate: Callable[[], bool], what: str, timeout: float) -> None:
    if not wait_until(predicate, timeout):
        raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")


def non_finite(msg: Any) -> int:
    """How many float fields of a message (nested, arrays included) are NaN or infinite."""
    if isinstance(msg, float):
        return 0 if math.isfinite(msg) else 1
    if isinstance(msg, (int, str, bytes, bool)):
        return 0
    if hasattr(msg, "__slots__"):
        return sum(non_finite(getattr(msg, f)) for f in msg.__slots__ if f != "_check_fields")
    try:
        items = iter(msg)
    except TypeError:
        return 0
    return sum(non_finite(float(x) if isinstance(x, (int, float)) else x) for x in items)


def diag_values(msg: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


def stamp_s(msg: Any) -> float:
    t: float = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return t
