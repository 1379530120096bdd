"""`ballscrew-demo`: the virtual axis driven like a CNC part program, recorded to a bag.

Starts the feed_axis node in a subprocess (localhost discovery; its own ROS_DOMAIN_ID unless one
is set) with /clock and recording on, then runs the program in model time: a rapid, feeds at
200/400/600/800 mm/min under a 5000 N axial load, and a dwell with a 30 N and a 60 N shaker sine
at 170, 200 and 230 Hz (the paper's harmonic test, ω = 2πf). Prints a summary per segment and
where the bag is. Edges: mm/min and µm in the table, all else SI.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.ros.environment import local_ros_env

MM_PER_MIN = 1e-3 / 60.0   # m/s
DEFAULT_DOMAINS = range(90, 102)   # the demo's own domain when ROS_DOMAIN_ID is not set
COMMAND_EVERY = 0.02   # s of model time between cmd_vel messages (the controller's stream)
SETTLE = 0.2           # fraction of a segment skipped in its statistics (transients)


@dataclass(frozen=True)
class Segment:
    """One block of the part program (SI): feed velocity, axial load, shaker sine."""

    name: str
    duration: float          # s of model time
    velocity: float = 0.0    # m/s
    force_z: float = 0.0     # N
    amplitude_z: float = 0.0  # N
    frequency: float = 0.0   # Hz


def part_program(scale: float) -> list[Segment]:
    """The program; ``scale`` multiplies every duration (--quick uses 0.1)."""
    prog = [Segment("rapid 15 m/min", 0.3 * scale, velocity=0.25)]
    prog += [Segment(f"feed {f} mm/min, 5000 N", 0.5 * scale, velocity=f * MM_PER_MIN,
                     force_z=5000.0) for f in (200, 400, 600, 800)]
    prog += [Segment(f"dwell, {a:g} N sine {f:g} Hz", 0.3 * scale, amplitude_z=a, frequency=f)
             for a in (30.0, 60.0) for f in (170.0, 200.0, 230.0)]
    return prog


@dataclass
class SegmentLog:
    start_model: float = math.nan
    start_wall: float = math.nan
    end_model: float = math.nan
    end_wall: float = math.nan
    z: list[tuple[float, float]] = field(default_factory=list)        # (t, z_w)
    balls: list[tuple[float, float, float]] = field(default_factory=list)  # (t, left, right)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-demo", description=__doc__.splitlines()[0])
    ap.add_argument("--out", metavar="DIR",
                    help="run folder (default runs/demo-<timestamp>; never overwritten)")
    ap.add_argument("--quick", action="store_true", help="a tenth of every segment (CI)")
    ap.add_argument("--speed-factor", type=float, default=1.0,
                    help="model time per wall time; 0 = as fast as possible (default 1)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME:=VALUE",
                    help="extra node parameter, e.g. model.integrator.dt:=1e-5 (repeatable)")
    return ap


def _domain_env() -> dict[str, str]:
    """The user's ROS_DOMAIN_ID, or one of the demo's own; discovery on this machine."""
    domain = os.environ.get("ROS_DOMAIN_ID") or DEFAULT_DOMAINS[os.getpid() % len(DEFAULT_DOMAINS)]
    return local_ros_env(int(domain))


def run_program(program: list[Segment], domain_id: int, node_proc: subprocess.Popen,
                wait: float = 300.0) -> list[SegmentLog]:
    """Drive the axis through ``program`` in model time (its /clock); the per-segment log."""
    import rclpy
    from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("demo_part_program", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    pub_vel = node.create_publisher(TwistStamped, "cmd_vel", 10)
    pub_force = node.create_publisher(WrenchStamped, "cmd_force", 10)
    set_params = node.create_client(SetParameters, "/feed_axis/set_parameters")
    logs = [SegmentLog() for _ in program]
    state = {"i": -1, "t": -1.0, "next_cmd": 0.0, "end": 0.0}

    def stamp(msg, t):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)

    def velocity(t: float) -> None:
        m = TwistStamped()
        stamp(m, t)
        m.twist.linear.z = program[state["i"]].velocity
        pub_vel.publish(m)

    def begin(i: int, t: float) -> None:
        seg, prev = program[i], program[i - 1] if i else None
        logs[i].start_model, logs[i].start_wall = t, time.monotonic()
        if prev is None or prev.force_z != seg.force_z:
            m = WrenchStamped()
            stamp(m, t)
            m.wrench.force.z = seg.force_z
            pub_force.publish(m)
        if prev is None or (prev.amplitude_z, prev.frequency) != (seg.amplitude_z, seg.frequency):
            req = SetParameters.Request(parameters=[
                Parameter(name="excitation.amplitude", value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                    double_array_value=[0.0, 0.0, seg.amplitude_z])),
                Parameter(name="excitation.frequency", value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE, double_value=seg.frequency))])
            set_params.call_async(req)
        state["i"], state["end"] = i, t + seg.duration
        velocity(t)

    def on_clock(m: Clock) -> None:
        t = m.clock.sec + m.clock.nanosec * 1e-9
        state["t"] = t
        i = state["i"]
        if i < 0 or t >= state["end"]:
            if i >= 0:
                logs[i].end_model, logs[i].end_wall = t, time.monotonic()
            if i + 1 < len(program):
                begin(i + 1, t)
                state["next_cmd"] = t + COMMAND_EVERY
            else:
                state["i"] = len(program)
        elif t >= state["next_cmd"]:
            velocity(t)
            state["next_cmd"] = t + COMMAND_EVERY

    def segment_of(t: float) -> SegmentLog | None:
        for log in logs:
            end = log.end_model if not math.isnan(log.end_model) else math.inf
            if log.start_model <= t < end:
                return log
        return None

    def on_deflection(m: Vector3Stamped) -> None:
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if (log := segment_of(t)) is not None:
            log.z.append((t, m.vector.z))

    def on_contact(m: Float64MultiArray) -> None:
        # rows loaded_balls, axial_load_N, mean_contact_angle_rad × columns left, right; no stamp
        if (log := segment_of(state["t"])) is not None:
            log.balls.append((state["t"], m.data[0], m.data[1]))

    node.create_subscription(Vector3Stamped, "worktable/deflection", on_deflection, 1000)
    node.create_subscription(Float64MultiArray, "worktable/contact", on_contact, 1000)
    deadline = time.monotonic() + wait
    # the program starts once the axis hears us (services and subscriptions matched)
    while not (set_params.service_is_ready() and pub_vel.get_subscription_count()
               and pub_force.get_subscription_count()):
        ex.spin_once(timeout_sec=0.1)
        if node_proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError("the feed_axis node did not come up")
    node.create_subscription(Clock, "/clock", on_clock, 100)
    try:
        while state["i"] < len(program):
            ex.spin_once(timeout_sec=0.1)
            if node_proc.poll() is not None:
                raise RuntimeError("the feed_axis node exited during the program")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the program did not finish within {wait:g} s")
        return logs
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        ctx.try_shutdown()


def recorded_per_segment(bag: Path, logs: list[SegmentLog]) -> list[int]:
    """Messages in the bag whose log time (model time) falls in each segment."""
    from ballscrew_ros.bag.reader import read_messages
    edges = np.array([log.start_model for log in logs] + [logs[-1].end_model]) * 1e9
    times = np.array([m.log_time_ns for m in read_messages(bag)])
    counts, _ = np.histogram(times, bins=edges)
    return [int(c) for c in counts]


def summary_rows(program: list[Segment], logs: list[SegmentLog],
                 recorded: list[int]) -> list[dict[str, str]]:
    rows = []
    for seg, log, n_rec in zip(program, logs, recorded):
        z = np.array([v for t, v in log.z
                      if t >= log.start_model + SETTLE * (log.end_model - log.start_model)])
        balls = np.array([(lft, rgt) for _, lft, rgt in log.balls]).reshape(-1, 2)
        wall = log.end_wall - log.start_wall
        rows.append({
            "segment": seg.name,
            "model s": f"{log.end_model - log.start_model:.3f}",
            "RTF": f"{(log.end_model - log.start_model) / wall:.2f}" if wall > 0 else "-",
            "mean z µm": f"{z.mean() * 1e6:.3f}" if z.size else "-",
            "p2p z µm": f"{np.ptp(z) * 1e6:.3f}" if z.size else "-",
            "loaded balls L/R": (f"{balls[:, 0].mean():.1f}/{balls[:, 1].mean():.1f}"
                                 if balls.size else "-"),
            "recorded": str(n_rec)})
    return rows


def print_table(rows: list[dict[str, str]]) -> None:
    cols = list(rows[0])
    width = {c: max(len(c), *(len(r[c]) for r in rows)) for c in cols}
    print("  ".join(c.ljust(width[c]) for c in cols))
    for r in rows:
        print("  ".join(r[c].ljust(width[c]) for c in cols))


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.bag.reader import bag_info
    if args.speed_factor < 0 or not math.isfinite(args.speed_factor):
        print(f"ballscrew-demo: --speed-factor {args.speed_factor:g} must be ≥ 0",
              file=sys.stderr)
        return 2
    out = Path(args.out or f"runs/demo-{datetime.now():%Y%m%d-%H%M%S}")
    if out.exists():
        print(f"ballscrew-demo: {out} exists; refusing to overwrite it", file=sys.stderr)
        return 2
    try:
        out.mkdir(parents=True)
    except OSError as exc:
        print(f"ballscrew-demo: cannot create {out}: {exc.strerror}", file=sys.stderr)
        return 2
    bag = out / "bag"
    env = _domain_env()
    program = part_program(0.1 if args.quick else 1.0)
    cmd = [sys.executable, "-m", "ballscrew_ros.cli.axis", "--ros-args",
           "-p", "publish_clock:=true", "-p", f"speed_factor:={args.speed_factor}",
           "-p", "start_position:=0.3", "-p", f"record.path:={bag}"]
    for item in args.set:
        cmd += ["-p", item]
    print(f"feed_axis on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; node log: {out / 'axis.log'}")
    with open(out / "axis.log", "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            logs = run_program(program, int(env["ROS_DOMAIN_ID"]), proc)
        except RuntimeError as exc:
            print(f"ballscrew-demo: {exc} (see {out / 'axis.log'})", file=sys.stderr)
            return 1
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)   # the node finalizes the bag
            try:
                proc.wait(60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    try:
        info = bag_info(bag)
        print_table(summary_rows(program, logs, recorded_per_segment(bag, logs)))
    except BagError as exc:
        print(f"ballscrew-demo: the recording is not readable: {exc}", file=sys.stderr)
        return 1
    meta = info.metadata
    print(f"\nrecorded {meta.message_count} messages on {len(meta.topics)} topics, "
          f"{meta.duration_ns * 1e-9:.3f} s of model time: {bag}")
    print(f"open {info.mcap_path} in Foxglove or Lichtblick (Open local file), or: "
          f"ballscrew-bag info {bag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
