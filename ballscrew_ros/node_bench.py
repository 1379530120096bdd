"""Benchmark of the running feed_axis node: achieved publish rates, tick interval p50/p99/max,
model RTF, CPU per process. Prints a table and one JSON line.

    python -m ballscrew_ros.node_bench [--quick] [--seconds S] [--set name:=value ...]

The node runs in its own process on its own ROS_DOMAIN_ID (unless one is set) with localhost
discovery; a subscriber in this process counts what arrives. Tick intervals and RTF are the
node's own figures from /diagnostics (the simulation thread's output periods, wall clock).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.ros.environment import local_ros_env

BENCH_DOMAIN = 101
TOPICS = ("worktable/imu", "worktable/accel", "worktable/deflection", "worktable/pose",
          "joint_states", "worktable/contact")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="node_bench", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 3 s window (CI)")
    ap.add_argument("--seconds", type=float, default=10.0, help="measurement window [s]")
    ap.add_argument("--record", action="store_true", help="record to a bag meanwhile")
    ap.add_argument("--set", action="append", default=[], metavar="NAME:=VALUE",
                    help="node parameter (repeatable), e.g. speed_factor:=0.0")
    return ap


def measure(seconds: float, node_args: list[str], domain_id: int) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import AccelStamped, PoseStamped, Vector3Stamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    env = local_ros_env(domain_id)
    proc = subprocess.Popen([sys.executable, "-m", "ballscrew_ros.cli.axis", "--ros-args",
                             *node_args], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("node_bench", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    counts = dict.fromkeys(TOPICS, 0)
    arrivals: list[float] = []
    diags: list[dict[str, str]] = []
    counting = [False]

    def counter(topic: str):
        def cb(_msg) -> None:
            if counting[0]:
                counts[topic] += 1
                if topic == "worktable/imu":
                    arrivals.append(time.monotonic())
        return cb

    types = (Imu, AccelStamped, Vector3Stamped, PoseStamped, JointState, Float64MultiArray)
    for topic, msg_type in zip(TOPICS, types):
        node.create_subscription(msg_type, topic, counter(topic), 1000)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append(
        {kv.key: kv.value for kv in m.status[0].values}) if counting[0] else None, 10)
    try:
        end = time.monotonic() + 300.0
        first = [False]
        node.create_subscription(Imu, "worktable/imu", lambda _m: first.__setitem__(0, True), 10)
        while not first[0]:
            ex.spin_once(timeout_sec=0.1)
            if proc.poll() is not None or time.monotonic() > end:
                raise RuntimeError("the feed_axis node did not start publishing")
        warm = time.monotonic() + 2.0      # past start-up and the first compile load
        while time.monotonic() < warm:
            ex.spin_once(timeout_sec=0.05)
        counting[0] = True
        t0, c0, s0 = time.monotonic(), cpu_seconds(proc.pid), time.process_time()
        while time.monotonic() < t0 + seconds:
            ex.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - t0
        node_cpu, own_cpu = cpu_seconds(proc.pid) - c0, time.process_time() - s0
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        ctx.try_shutdown()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            proc.kill()
    gaps = np.diff(arrivals) * 1e3 if len(arrivals) > 2 else np.array([np.nan])
    last = diags[-1] if diags else {}
    return {
        "window_s": round(wall, 3),
        "rates_hz": {t: round(n / wall, 1) for t, n in counts.items()},
        "imu_arrival_ms": {"p50": round(float(np.percentile(gaps, 50)), 4),
                           "p99": round(float(np.percentile(gaps, 99)), 4),
                           "max": round(float(gaps.max()), 4)},
        "node_tick_ms": {k: float(last.get(f"tick_interval_{k}_ms", "nan"))
                         for k in ("p50", "p99", "max")},
        "rtf": [float(d["rtf"]) for d in diags],
        "step_overruns": int(last.get("step_overruns", -1)),
        "backend": last.get("backend", "?"),
        "cpu_percent": {"node": round(100 * node_cpu / wall, 1),
                        "subscriber": round(100 * own_cpu / wall, 1)},
    }


def print_table(r: dict) -> None:
    print(f"feed_axis node ({r['backend']} backend), {r['window_s']:.1f} s window")
    print(f"{'topic':<24}{'rate [Hz]':>10}")
    for topic, rate in r["rates_hz"].items():
        print(f"{topic:<24}{rate:>10.1f}")
    t, a = r["node_tick_ms"], r["imu_arrival_ms"]
    print(f"node tick interval [ms]   p50 {t['p50']:.3f}  p99 {t['p99']:.3f}  max {t['max']:.3f}")
    print(f"imu arrival gap [ms]      p50 {a['p50']:.3f}  p99 {a['p99']:.3f}  max {a['max']:.3f}")
    print(f"model RTF per diagnostics period: {', '.join(f'{x:.3f}' for x in r['rtf']) or '-'}")
    print(f"step overruns (total): {r['step_overruns']}")
    print(f"CPU: node {r['cpu_percent']['node']:.1f} %, subscriber "
          f"{r['cpu_percent']['subscriber']:.1f} % (of one core)")


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    seconds = 3.0 if args.quick else args.seconds
    node_args = [x for item in args.set for x in ("-p", item)]
    domain = int(os.environ.get("ROS_DOMAIN_ID", BENCH_DOMAIN))
    with tempfile.TemporaryDirectory() as tmp:
        if args.record:
            node_args += ["-p", f"record.path:={Path(tmp) / 'bench'}"]
        try:
            result = measure(seconds, node_args, domain)
        except RuntimeError as exc:
            print(f"node_bench: {exc}", file=sys.stderr)
            return 1
    result["recording"] = args.record
    print_table(result)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
