# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the running feed_axis node: achieved publish rates, tick interval p50/p99/max,
model RTF, CPU per process. Prints a table and, last, one JSON line.

    ballscrew-bench node [--quick] [--seconds S] [--record] [--set name:=value ...]
    ballscrew-bench node --kinematic-baseline [--seconds S]
    ballscrew-bench node --axes 3 [--modes processes,one-process] [--seconds S]

(or ``python -m ballscrew_ros.bench.node``).

The nodes run in their own processes on their own ROS_DOMAIN_ID (unless one is set) with
localhost discovery; a subscriber in this process (the rig's probe, ballscrew_ros/stress/rig.py)
counts what arrives. Tick intervals and RTF are the nodes' own figures from /diagnostics (the
simulation thread's output periods, wall clock).

With ``--axes N`` the first N axes of the machine (ballscrew_ros.ros.machine: /x_axis, ...) run
as ``ballscrew-machine`` does, in each mode of ``--modes``, after a baseline of the X axis alone
measured in the same run (the machine is shared, so compare with that, not with other runs);
the subscriber takes only each axis' imu (raw CDR, not deserialized: it must not steal the CPU
it measures) and /diagnostics. CPU is the node processes' user + system time over the window.

With ``--kinematic-baseline`` the same node runs first as the kinematic axis
(``model.drive.model:=kinematic``), then as configured (the servo drive by default), and the
last line gives the node CPU of the servo drive over the kinematic axis', each per second of
model time: what the drive costs, on any machine's speed (the absolute figures of one shared
machine move 1.5× between sittings).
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.stress.rig import AxisNode, Probe

BENCH_DOMAIN = 101
TOPICS = (
    "worktable/imu",
    "worktable/accel",
    "worktable/deflection",
    "worktable/pose",
    "joint_states",
    "worktable/contact",
)
MODES = ("processes", "one-process")
START_TIMEOUT = 300.0  # s: only a bound against a node that never publishes
WARMUP = 2.0  # s past the first message (start-up, numba cache load)
DIAG = "/diagnostics"
#: the parameter that makes the node the kinematic axis (--kinematic-baseline)
KINEMATIC = "model.drive.model:=kinematic"


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-bench node", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 3 s window (CI)")
    ap.add_argument("--seconds", type=float, default=10.0, help="measurement window [s]")
    ap.add_argument("--record", action="store_true", help="record to a bag meanwhile")
    ap.add_argument(
        "--axes",
        type=int,
        default=0,
        metavar="N",
        help="run the first N machine axes (x, y, z) instead of one plain node",
    )
    ap.add_argument(
        "--modes",
        default=",".join(MODES),
        help=f"with --axes: comma-separated, of {', '.join(MODES)} (default: "
        "both; the last line's top-level figures are the last mode's)",
    )
    ap.add_argument(
        "--best-effort",
        action="store_true",
        help="subscribe the outputs best effort, as REP 2003's sensor-data subscriber (a "
        "plot, a controller) does, instead of reliably as a recorder does",
    )
    ap.add_argument(
        "--kinematic-baseline",
        action="store_true",
        help="measure the kinematic axis first, in the same run, and report the node's CPU "
        "over it (one node, not with --axes)",
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="node parameter (repeatable), e.g. speed_factor:=0.0",
    )
    return ap


@dataclass
class Window:
    """What the subscriber saw during the measurement window."""

    wall: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    arrivals: list[float] = field(default_factory=list)  # imu of the first topic
    #: arrival − header stamp of each message of the first topic [s] (deserialized only)
    ages: list[float] = field(default_factory=list)
    diags: dict[str, list[dict[str, str]]] = field(default_factory=dict)  # by node name
    cpu: dict[int, float] = field(default_factory=dict)  # pid → CPU s in the window
    own_cpu: float = 0.0


def observe(
    procs: list[subprocess.Popen[bytes]],
    domain_id: int,
    topics: dict[str, type],
    seconds: float,
    raw: bool,
    best_effort: bool = False,
) -> Window:
    """Subscribe ``topics`` (name → type), wait for every one to flow, warm up, then count for
    ``seconds``; the processes are stopped (SIGINT) at the end. The rig's probe spins only
    /diagnostics: the counted topics are polled from this thread (this process must not spend
    the CPU it measures on an executor's per-message overhead). ``best_effort``: the counted
    subscriptions are best effort (the node's reliable writers then send them no heartbeats and
    wait for no acknowledgements), else reliable."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ballscrew_ros.ros import rclpy_private

    probe = Probe(domain_id, "node_bench")
    w = Window(counts=dict.fromkeys(topics, 0))
    seen: set[str] = set()
    first_topic = next(iter(topics))
    group = rclpy_private.PolledGroup()
    reliability = ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE
    qos = QoSProfile(depth=1000, reliability=reliability)  # deep: 10 ms between takes
    subs = {
        topic: probe.node.create_subscription(
            msg_type, topic, lambda _m: None, qos, raw=raw, callback_group=group
        )
        for topic, msg_type in topics.items()
    }
    probe.subscribe(DiagnosticArray, DIAG, depth=100)

    def take(counting: bool, pause: float) -> None:
        """Take what arrived on every counted topic, then sleep ``pause``."""
        for topic, sub in subs.items():
            got = rclpy_private.take(sub, 100_000)
            if got:
                seen.add(topic)
            if counting:
                w.counts[topic] += len(got)
                if topic == first_topic:
                    w.arrivals += [info["received_timestamp"] * 1e-9 for _, info in got]
                    if not raw:
                        w.ages += [
                            (
                                info["received_timestamp"]
                                - m.header.stamp.sec * 10**9
                                - m.header.stamp.nanosec
                            )
                            * 1e-9
                            for m, info in got
                        ]
        time.sleep(pause)

    try:
        end = time.monotonic() + START_TIMEOUT
        while len(seen) < len(topics):
            take(False, 0.1)
            if any(p.poll() is not None for p in procs) or time.monotonic() > end:
                raise RuntimeError(
                    f"the node(s) did not start publishing {sorted(set(topics) - seen)}"
                )
        warm = time.monotonic() + WARMUP
        while time.monotonic() < warm:
            take(False, 0.05)
        t0, s0 = time.monotonic(), time.process_time()
        c0 = {p.pid: cpu_seconds(p.pid) for p in procs}
        while time.monotonic() < t0 + seconds:
            take(True, 0.01)
        w.wall = time.monotonic() - t0
        w.cpu = {pid: cpu_seconds(pid) - c for pid, c in c0.items()}
        w.own_cpu = time.process_time() - s0
        for _, m in probe.got(DIAG, t0):
            for st in m.status:
                w.diags.setdefault(st.name.split(":")[0], []).append(
                    {kv.key: kv.value for kv in st.values}
                )
    finally:
        probe.close()
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(60)
            except subprocess.TimeoutExpired:
                p.kill()
    return w


def _percentiles_ms(seconds: list[float]) -> dict[str, float]:
    x = np.array(seconds, dtype=float) * 1e3
    if not x.size:
        return dict.fromkeys(("p50", "p99", "max"), float("nan"))
    return {
        "p50": round(float(np.percentile(x, 50)), 4),
        "p99": round(float(np.percentile(x, 99)), 4),
        "max": round(float(x.max()), 4),
    }


def _median(values: list[str]) -> float:
    x = [float(v) for v in values]
    return round(float(np.median(x)), 4) if x else float("nan")


def measure(
    seconds: float, node_args: list[str], domain_id: int, best_effort: bool = False
) -> dict[str, Any]:
    """One plain feed_axis node (the rig's AxisNode), every output topic counted."""
    from geometry_msgs.msg import AccelStamped, PoseStamped, Vector3Stamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    types = (Imu, AccelStamped, Vector3Stamped, PoseStamped, JointState, Float64MultiArray)
    with tempfile.TemporaryDirectory(prefix="ballscrew-bench-") as tmp:
        axis = AxisNode(domain_id, Path(tmp) / "node.log", ros_args=node_args)
        try:
            w = observe(
                [axis.proc], domain_id, dict(zip(TOPICS, types)), seconds, False, best_effort
            )
        except RuntimeError as exc:
            raise RuntimeError(f"{exc}; the node's log ends:\n{axis.log()[-2000:]}") from exc
        finally:
            axis.stop()
    gaps = np.diff(w.arrivals) * 1e3 if len(w.arrivals) > 2 else np.array([np.nan])
    diags = next(iter(w.diags.values()), [])
    last = diags[-1] if diags else {}
    rtf = [float(d["rtf"]) for d in diags]
    cores = w.cpu[axis.proc.pid] / w.wall
    return {
        "window_s": round(w.wall, 3),
        "rates_hz": {t: round(n / w.wall, 1) for t, n in w.counts.items()},
        "imu_arrival_ms": {
            "p50": round(float(np.percentile(gaps, 50)), 4),
            "p99": round(float(np.percentile(gaps, 99)), 4),
            "max": round(float(gaps.max()), 4),
        },
        "node_tick_ms": {
            k: float(last.get(f"tick_interval_{k}_ms", "nan")) for k in ("p50", "p99", "max")
        },
        "rtf": rtf,
        # the node's ROS now − latest stamp at each /diagnostics (stamps on the node clock)
        "stamp_lag_ms": _percentiles_ms(
            [
                float(d["stamp_lag_s"])
                for d in diags
                if not d.get("stamp_lag_s", "n/a").startswith("n")
            ]
        ),
        # this subscriber's arrival time − each imu's stamp (DDS transport included)
        "imu_age_ms": _percentiles_ms(w.ages),
        "step_overruns": int(last.get("step_overruns", -1)),
        "backend": last.get("backend", "?"),
        "cpu_percent": {
            "node": round(100 * cores, 1),
            "subscriber": round(100 * w.own_cpu / w.wall, 1),
        },
        # what the node costs per second of model time: comparable at any RTF
        "cores_at_rtf_1": _per_model_second(cores, sum(rtf) / len(rtf) if rtf else 0.0),
    }


def _per_model_second(cores: float, model_rate: float) -> float | None:
    """``cores`` per second of model time, at ``model_rate`` seconds of model time per second
    (an RTF, or the sum of several axes' for a per-axis figure; None at 0: nothing ran)."""
    return round(cores / model_rate, 3) if model_rate > 0 else None


def measure_machine(
    n_axes: int,
    mode: str,
    seconds: float,
    node_args: list[str],
    domain_id: int,
    best_effort: bool = False,
) -> dict[str, Any]:
    """The first ``n_axes`` machine axes in ``mode``: per axis imu rate, RTF, ticks; total CPU."""
    from sensor_msgs.msg import Imu

    from ballscrew_ros.ros.machine import AXES, machine_axes, start_processes

    axes = machine_axes(list(AXES[:n_axes]))
    # not the rig's AxisNode: what is measured is the machine as ballscrew-machine starts it
    # (its processes from ros/machine.py, or its one process)
    quiet: dict[str, Any] = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    if mode == "processes":
        procs = start_processes(axes, node_args, domain_id, **quiet)
    else:
        procs = [
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "ballscrew_ros.cli.machine",
                    "--one-process",
                    "--axes",
                    ",".join(a.name for a in axes),
                    "--ros-args",
                    *node_args,
                ],
                env=local_ros_env(domain_id),
                **quiet,
            )
        ]
    topics = {f"{a.namespace}/worktable/imu": Imu for a in axes}
    w = observe(procs, domain_id, topics, seconds, True, best_effort)
    rows: list[dict[str, Any]] = []
    for a in axes:
        d = w.diags.get(f"{a.namespace}/feed_axis", [])
        rows.append(
            {
                "name": a.namespace.strip("/"),
                "imu_hz": round(w.counts[f"{a.namespace}/worktable/imu"] / w.wall, 1),
                "rtf": _median([x["rtf"] for x in d]),
                "tick_p50_ms": _median([x["tick_interval_p50_ms"] for x in d]),
                "tick_p99_ms": _median([x["tick_interval_p99_ms"] for x in d]),
                "step_overruns": int(d[-1]["step_overruns"]) if d else -1,
            }
        )
    cores = sum(w.cpu.values()) / w.wall
    return {
        "mode": mode,
        "window_s": round(w.wall, 3),
        "axes": rows,
        "cpu_cores_total": round(cores, 3),
        # what one axis costs per second of model time: comparable under any load
        "cores_per_axis_at_rtf_1": _per_model_second(cores, sum(r["rtf"] for r in rows)),
        "subscriber_cores": round(w.own_cpu / w.wall, 3),
    }


def publish_cost(periods: int, domain_id: int) -> dict[str, float]:
    """CPU time [µs] per output period of building and publishing the 1 kHz outputs (accel,
    imu, deflection), as rclpy messages (convert.py, publish(msg)) and packed to CDR (cdr.py,
    publish(bytes)), on real publishers with a subscriber in this process matched (so DDS
    writes). CPU time of this thread, so other load on the machine changes it little."""
    import rclpy
    from geometry_msgs.msg import AccelStamped, Vector3Stamped
    from rclpy.context import Context
    from sensor_msgs.msg import Imu

    from ballscrew_ros.axis import outputs
    from ballscrew_ros.params import load_params
    from ballscrew_ros.ros import cdr, convert
    from ballscrew_ros.session import Session

    s = Session(load_params(overrides={"integrator.dt": 1e-4})).advance(1)
    frames = outputs.Frames(base="feed_axis_base", imu="accelerometer", joint="feed_axis_joint")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("publish_cost", context=ctx)
    try:
        types = {"accel": AccelStamped, "imu": Imu, "deflection": Vector3Stamped}
        pubs = {r: node.create_publisher(t, f"cost/{r}", 10) for r, t in types.items()}
        for r, t in types.items():
            node.create_subscription(t, f"cost/{r}", lambda _m: None, 10)

        def messages(t_ns: int) -> None:
            for role, msg in convert.output_messages(
                s, 0, t_ns, frames, (0.0, 0.0, 0.0), False, False
            ):
                pubs[role].publish(msg)

        def packed(t_ns: int) -> None:
            for role, data in cdr.output_cdr(s, 0, t_ns, frames, (0.0, 0.0, 0.0), False, False):
                pubs[role].publish(data)

        out = {}
        for name, fn in (("messages_us", messages), ("cdr_us", packed)):
            fn(0)
            t0 = time.thread_time()
            for k in range(periods):
                fn(k * 1_000_000)
            out[name] = round((time.thread_time() - t0) / periods * 1e6, 2)
        return out
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def print_table(r: dict[str, Any]) -> None:
    print(f"feed_axis node ({r['backend']} backend), {r['window_s']:.1f} s window")
    print(f"{'topic':<24}{'rate [Hz]':>10}")
    for topic, rate in r["rates_hz"].items():
        print(f"{topic:<24}{rate:>10.1f}")
    t, a = r["node_tick_ms"], r["imu_arrival_ms"]
    print(f"node tick interval [ms]   p50 {t['p50']:.3f}  p99 {t['p99']:.3f}  max {t['max']:.3f}")
    print(f"imu arrival gap [ms]      p50 {a['p50']:.3f}  p99 {a['p99']:.3f}  max {a['max']:.3f}")
    print(f"model RTF per diagnostics period: {', '.join(f'{x:.3f}' for x in r['rtf']) or '-'}")
    for key, text in (
        ("stamp_lag_ms", "ROS now - stamp (node)"),
        ("imu_age_ms", "imu age at arrival"),
    ):
        x = r[key]
        print(f"{text + ' [ms]':<26}p50 {x['p50']:.3f}  p99 {x['p99']:.3f}  max {x['max']:.3f}")
    print(f"step overruns (total): {r['step_overruns']}")
    print(
        f"CPU: node {r['cpu_percent']['node']:.1f} %, subscriber "
        f"{r['cpu_percent']['subscriber']:.1f} % (of one core); node per second of model "
        f"time {r['cores_at_rtf_1']} cores"
    )


def print_machine(label: str, r: dict[str, Any]) -> None:
    print(
        f"{label}: {len(r['axes'])} axis(es), {r['mode']}, {r['window_s']:.1f} s window; "
        f"node CPU {r['cpu_cores_total']:.3f} cores (subscriber {r['subscriber_cores']:.3f}); "
        f"{r['cores_per_axis_at_rtf_1']} cores per axis at RTF 1"
    )
    print(
        f"  {'axis':<8}{'imu [Hz]':>10}{'RTF':>8}{'tick p50':>10}{'tick p99 [ms]':>15}"
        f"{'overruns':>10}"
    )
    for a in r["axes"]:
        print(
            f"  {a['name']:<8}{a['imu_hz']:>10.1f}{a['rtf']:>8.3f}{a['tick_p50_ms']:>10.3f}"
            f"{a['tick_p99_ms']:>15.3f}{a['step_overruns']:>10}"
        )


def run_machine(
    args: argparse.Namespace, seconds: float, node_args: list[str], domain: int
) -> dict[str, Any]:
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = [m for m in modes if m not in MODES]
    if bad or not modes:
        raise ValueError(f"--modes {args.modes!r}: expected some of {', '.join(MODES)}")
    if not 1 <= args.axes <= 3:
        raise ValueError(f"--axes {args.axes}: 1 to 3 (x, y, z)")
    cost = publish_cost(5000, domain)
    print(
        f"per output period, accel + imu + deflection built and published: "
        f"{cost['messages_us']:.1f} µs as rclpy messages, {cost['cdr_us']:.1f} µs packed to "
        "CDR (CPU time)"
    )
    baseline = measure_machine(1, "processes", seconds, node_args, domain, args.best_effort)
    print_machine("baseline", baseline)
    runs = []
    for mode in modes:
        r = measure_machine(args.axes, mode, seconds, node_args, domain, args.best_effort)
        print_machine("machine", r)
        runs.append(r)
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0]
    print(
        f"load average {load:.2f} on {cores} cores (other work on the machine slows every "
        "figure; compare with the baseline above)"
    )
    last = runs[-1]
    return {
        "axes": [
            {k: a[k] for k in ("name", "imu_hz", "rtf", "tick_p50_ms", "tick_p99_ms")}
            for a in last["axes"]
        ],
        "cpu_cores_total": last["cpu_cores_total"],
        "mode": last["mode"],
        "runs": runs,
        "baseline_1_axis": baseline,
        "publish_cost": cost,
        "load_average": round(load, 2),
    }


def run_node(
    args: argparse.Namespace, seconds: float, node_args: list[str], domain: int, tmp: Path
) -> dict[str, Any]:
    """The plain node (after the kinematic axis with --kinematic-baseline): its figures."""
    if args.kinematic_baseline and any(a.startswith("model.drive.model:=") for a in node_args):
        raise ValueError(
            "--kinematic-baseline compares the node as configured with the kinematic axis: "
            "leave model.drive.model to the config"
        )

    def run(extra: list[str], bag: str) -> dict[str, Any]:
        record = ["-p", f"record.path:={tmp / bag}"] if args.record else []
        r = measure(seconds, [*node_args, *extra, *record], domain, args.best_effort)
        r["recording"] = args.record
        return r

    baseline = run(["-p", KINEMATIC], "kinematic") if args.kinematic_baseline else None
    result = run([], "bench")
    print_table(result)
    if baseline is not None:
        cores, kinematic = result["cores_at_rtf_1"], baseline["cores_at_rtf_1"]
        result["kinematic_baseline"] = baseline
        result["cpu_over_kinematic"] = round(cores / kinematic, 3) if cores and kinematic else None
        print(
            f"node CPU per second of model time: {result['cores_at_rtf_1']} cores, the kinematic "
            f"axis in this run {baseline['cores_at_rtf_1']} (CPU {baseline['cpu_percent']['node']}"
            f" %): {result['cpu_over_kinematic']}× the kinematic axis"
        )
    return result


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    seconds = 3.0 if args.quick else args.seconds
    node_args = [x for item in args.set for x in ("-p", item)]
    domain = int(os.environ.get("ROS_DOMAIN_ID", BENCH_DOMAIN))
    with tempfile.TemporaryDirectory() as tmp:
        try:
            if args.axes:
                if args.record:
                    raise ValueError("--record is for one node (the axes would share a bag path)")
                if args.kinematic_baseline:
                    raise ValueError("--kinematic-baseline is for one node, not with --axes")
                result = run_machine(args, seconds, node_args, domain)
            else:
                result = run_node(args, seconds, node_args, domain, Path(tmp))
        except ValueError as exc:
            print(f"ballscrew-bench node: {exc}", file=sys.stderr)
            return 2
        except RuntimeError as exc:
            print(f"ballscrew-bench node: {exc}", file=sys.stderr)
            return 1
    result["subscribers"] = "best_effort" if args.best_effort else "reliable"
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
