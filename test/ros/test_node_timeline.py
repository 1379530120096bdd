# SPDX-License-Identifier: Apache-2.0
"""The twin on a ROS timeline (domain offsets 23–28): stamps are the node clock at the start plus
integer model time; a bag of the node and a bag `ballscrew-record` made of another sensor at
the same time overlap; /clock is one per graph; two namespaced axes get their own frames;
shutdown finalizes the bag whatever the signals; bad start-up arguments exit 2."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from mcap.reader import make_reader
from node_harness import AxisProcess, Probe, diag_values, ros_env
from sensor_msgs.msg import Imu

from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.replay import replay

MS = 1_000_000


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_stamps_are_ros_time_on_the_output_grid_and_replay_keeps_them(tmp_path):
    """Issue 11 item 1, D12: without /clock an imu stamp is stamp_origin_ns (the node clock
    when it started, between launch and the first message) + k × 1 ms exactly; the bag's log
    times are the same stamps, its custom data says the origin, and replay's output bag starts
    at the recorded start time with the same stamps."""
    bag = tmp_path / "live"
    launched = time.time_ns()
    proc = AxisProcess(
        domain(23), tmp_path / "axis.log", "speed_factor:=0.0", f"record.path:={bag}"
    )
    probe = Probe(domain(23))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.wait_for(
            lambda: len(probe.got("/worktable/imu")) > 200 and probe.got("/diagnostics"),
            "imu and diagnostics",
            axis=proc,
        )
        first_seen = time.time_ns()
        origin = int(diag_values(probe.got("/diagnostics")[-1])["stamp_origin_ns"])
    finally:
        imu = [_ns(m.header.stamp) for m in probe.got("/worktable/imu")]
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    assert launched < origin < first_seen
    assert all((t - origin) % MS == 0 and t > origin for t in imu)
    info = bag_info(bag)
    assert int(info.metadata.custom_data["stamp_origin_ns"]) == origin
    assert info.metadata.start_ns >= origin
    recorded = [m.log_time_ns for m in read_messages(bag, topics=["/worktable/imu"])]
    assert set(imu) <= set(recorded)
    replay(bag, tmp_path / "replayed")
    again = bag_info(tmp_path / "replayed").metadata
    assert again.start_ns == info.metadata.start_ns
    assert [
        m.log_time_ns for m in read_messages(tmp_path / "replayed", topics=["/worktable/imu"])
    ] == recorded


def test_node_bag_and_ballscrew_record_share_one_timeline(tmp_path):
    """Issue 11 item 2: `ballscrew-record` records a (fake) accelerometer stamped by its own
    node clock while the node starts and records itself: the two bags overlap in log time
    (the sensor runs from before the node started until after its first messages, so this
    holds even when an overloaded machine keeps the model below real time)."""
    node_bag, sensor_bag = tmp_path / "twin", tmp_path / "sensor"
    probe = Probe(domain(24))
    pub = probe.node.create_publisher(Imu, "/sensor/accel", 10)
    done = threading.Event()

    def sensor() -> None:
        while not done.wait(0.01):
            m = Imu()
            m.header.stamp = probe.node.get_clock().now().to_msg()
            m.header.frame_id = "sensor"
            pub.publish(m)

    recorder = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.cli.record",
            "-o",
            str(sensor_bag),
            "/sensor/accel",
            "--type",
            "/sensor/accel:=sensor_msgs/msg/Imu",
        ],
        env=ros_env(domain(24)),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    publisher = threading.Thread(target=sensor, daemon=True)
    proc = None
    try:
        probe.wait_for(lambda: pub.get_subscription_count() > 0, "ballscrew-record")
        publisher.start()
        time.sleep(1.0)
        proc = AxisProcess(domain(24), tmp_path / "axis.log", f"record.path:={node_bag}")
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > 100, "imu", axis=proc)
        time.sleep(1.0)
    finally:
        done.set()
        publisher.join(timeout=5)
        recorder.send_signal(signal.SIGINT)
        out, _ = recorder.communicate(timeout=60)
        probe.close()
        code = proc.stop() if proc is not None else None
    assert code == 0, proc.log()
    assert recorder.returncode == 0, out
    twin, sensor = bag_info(node_bag).metadata, bag_info(sensor_bag).metadata
    assert sensor.message_count > 50
    assert twin.start_ns < sensor.end_ns and sensor.start_ns < twin.end_ns, (twin, sensor)


def test_two_axes_with_publish_clock_warn_and_have_their_own_frames(tmp_path):
    """D11: /clock stays global (what use_sim_time nodes read), so a second publisher of it is
    a WARN in both axes' diagnostics; frames and joint names default to the namespace."""
    axes = [
        AxisProcess(
            domain(25),
            tmp_path / f"{ns}.log",
            "speed_factor:=0.0",
            "publish_clock:=true",
            "diagnostics_period:=0.2",
            ros=("-r", f"__ns:=/{ns}"),
        )
        for ns in ("x_axis", "y_axis")
    ]
    probe = Probe(domain(25))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.subscribe(Imu, "/x_axis/worktable/imu")
        probe.subscribe(Imu, "/y_axis/worktable/imu")

        def warned(ns: str) -> bool:
            return any(
                s.name.startswith(f"/{ns}/") and "publisher(s) of /clock" in s.message
                for m in probe.got("/diagnostics")
                for s in m.status
            )

        for ns in ("x_axis", "y_axis"):
            probe.wait_for(lambda ns=ns: warned(ns), f"{ns} warning about /clock", axis=axes[0])
        frames = {
            m.header.frame_id
            for ns in ("x_axis", "y_axis")
            for m in probe.got(f"/{ns}/worktable/imu")
        }
    finally:
        probe.close()
        codes = [a.stop() for a in axes]
    assert codes == [0, 0], [a.log() for a in axes]
    assert frames == {"x_axis/accelerometer", "y_axis/accelerometer"}


def test_double_sigint_still_finalizes_the_bag(tmp_path):
    """Issue 14: two SIGINTs 50 ms apart: exit 0, the bag has its summary and metadata.yaml,
    'recording finalized' is logged through ROS (no 'Failed to publish log message')."""
    bag = tmp_path / "twice"
    proc = AxisProcess(
        domain(26), tmp_path / "axis.log", "speed_factor:=0.0", f"record.path:={bag}"
    )
    probe = Probe(domain(26))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > 100, "imu", axis=proc)
    finally:
        probe.close()
    proc.proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    code = proc.stop(signal.SIGINT)
    log = proc.log()
    assert code == 0, log
    assert "Failed to publish log message" not in log, log
    assert "[feed_axis]: recording finalized" in log, log
    assert (bag / "metadata.yaml").is_file()
    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    assert (
        summary is not None
        and summary.statistics.message_count == bag_info(bag).metadata.message_count > 100
    )


def _axis_cli(tmp_path, *ros_args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.axis", "--ros-args", *ros_args],
        env=ros_env(domain(27)),
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )


def test_bad_start_arguments_exit_2_with_a_clear_message(tmp_path):
    """D5 and the minor one of issue 16: an unparsable --params-file and a wrongly typed
    -p value (which rcl would silently drop) exit 2, no traceback."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [\n")
    r = _axis_cli(tmp_path, "--params-file", str(bad))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "params file" in r.stderr, r.stderr
    r = _axis_cli(tmp_path, "-p", "speed_factor:=banana")
    assert r.returncode == 2 and "speed_factor" in r.stderr and "banana" in r.stderr, r.stderr
