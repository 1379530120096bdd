# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-bench flood`: what a stream of invalid commands costs the node.

Starts `ballscrew-axis` (speed_factor 1) in a subprocess, measures the imu rate and the RTF and
tick p99 from /diagnostics for ``--seconds`` quietly, then for as long again while a second
thread publishes NaN cmd_vel at ``--rate`` Hz, and prints both and their ratio; the last line is
one JSON object. Figures on a loaded machine are pessimistic: compare the ratio. Also
``python -m ballscrew_ros.bench.flood``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Imu

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.ros.environment import keep_discovery_local, local_ros_env


def _window(counts: dict, diags: list, lock: threading.Lock, seconds: float) -> dict:
    with lock:
        n0, d0 = counts["imu"], len(diags)
    time.sleep(seconds)
    with lock:
        n1, window = counts["imu"], diags[d0:]
    values = [{kv.key: kv.value for kv in m.status[0].values} for m in window]
    return {"imu_hz": (n1 - n0) / seconds,
            "rtf": min((float(v["rtf"]) for v in values), default=math.nan),
            "tick_p99_ms": max((float(v["tick_interval_p99_ms"]) for v in values),
                               default=math.nan),
            "rejected": int(values[-1]["rejected_messages"]) if values else 0,
            "lost": int(values[-1].get("lost_commands", 0)) if values else 0}


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(prog="ballscrew-bench flood", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0, help="each phase [s, wall]")
    ap.add_argument("--rate", type=float, default=2000.0, help="NaN cmd_vel per second [Hz]")
    ap.add_argument("--domain", type=int, default=29, help="ROS_DOMAIN_ID")
    ap.add_argument("--dt", type=float, default=1e-4, help="model.integrator.dt [s]")
    args = ap.parse_args(argv)
    env = local_ros_env(args.domain)
    node = subprocess.Popen(
        [sys.executable, "-m", "ballscrew_ros.cli.axis", "--ros-args", "-p",
         f"model.integrator.dt:={args.dt}", "-p", "diagnostics_period:=1.0"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    keep_discovery_local()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain)
    probe = rclpy.create_node("flood_bench", context=ctx)
    lock = threading.Lock()
    counts, diags = {"imu": 0}, []

    def on_imu(_m: Imu) -> None:
        with lock:
            counts["imu"] += 1

    def on_diag(m: DiagnosticArray) -> None:
        if m.status and m.status[0].name.endswith("feed axis"):
            with lock:
                diags.append(m)
    probe.create_subscription(Imu, "/worktable/imu", on_imu, 1000)
    probe.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
    pub = probe.create_publisher(TwistStamped, "/cmd_vel", 1000)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe)
    spinner = threading.Thread(target=ex.spin, daemon=True)
    spinner.start()
    try:
        end = time.monotonic() + 180
        while len(diags) < 3 and time.monotonic() < end:   # running and warmed up
            time.sleep(0.2)
        quiet = _window(counts, diags, lock, args.seconds)
        stop = threading.Event()
        bad = TwistStamped()
        bad.twist.linear.z = math.nan

        def flood() -> None:
            t = time.monotonic()
            while not stop.is_set():
                for _ in range(int(args.rate / 100)):
                    pub.publish(bad)
                t += 0.01
                time.sleep(max(0.0, t - time.monotonic()))
        threading.Thread(target=flood, daemon=True).start()
        flooded = _window(counts, diags, lock, args.seconds)
        stop.set()
    finally:
        node.send_signal(2)
        node.wait(60)
        ex.shutdown(timeout_sec=1.0)
        spinner.join(timeout=5.0)
        probe.destroy_node()
        ctx.try_shutdown()
    for name, w in (("quiet", quiet), (f"{args.rate:g} Hz NaN cmd_vel", flooded)):
        print(f"{name:>22}: imu {w['imu_hz']:7.1f} Hz  rtf {w['rtf']:.3f}  tick p99 "
              f"{w['tick_p99_ms']:8.2f} ms  rejected {w['rejected']}  lost {w['lost']}")
    ratio = flooded["rtf"] / quiet["rtf"] if quiet["rtf"] > 0 else math.nan
    print(f"rtf under flood / quiet: {ratio:.3f}")
    print(json.dumps({"quiet": quiet, "flood": flooded, "rtf_ratio": ratio}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
