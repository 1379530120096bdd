# SPDX-License-Identifier: Apache-2.0
"""The node's services never block and never drop a call; floods of bad commands are counted,
not logged one by one; a failed recording is said at once (domain offsets 20–22)."""

from __future__ import annotations

import math
import resource
import signal

from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from geometry_msgs.msg import TwistStamped
from mcap.reader import make_reader
from node_harness import WAIT, AxisProcess, Probe, diag_values
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from ballscrew_ros.bag.reader import bag_info


def _set_path(probe: Probe, path: str) -> bool:
    req = SetParameters.Request(
        parameters=[
            Parameter(
                name="record.path",
                value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=path),
            )
        ]
    )
    return probe.answer(SetParameters, "/feed_axis/set_parameters", req).results[0].successful


def test_reset_and_record_50_times_every_call_answers(tmp_path):
    """Issue 11 item 3 / D10: 50 parallel resets all answered; then record start, reset, stop
    50 times in a row while a subscriber counts: every call answers, no NaN, each bag complete
    (summary, metadata.yaml, every output period between its first and last imu)."""
    proc = AxisProcess(domain(20), tmp_path / "axis.log", "speed_factor:=0.0")
    probe = Probe(domain(20))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.subscribe(JointState, "/joint_states")
        probe.wait_for(lambda: probe.got("/worktable/imu"), "imu", axis=proc)
        # the client's own response queue must hold 50 answers too (the default keeps 10)
        client = probe.node.create_client(
            Trigger, "/feed_axis/reset", qos_profile=QoSProfile(depth=100)
        )
        assert client.wait_for_service(timeout_sec=WAIT)
        futures = [client.call_async(Trigger.Request()) for _ in range(50)]
        probe.wait_for(lambda: all(f.done() for f in futures), "50 parallel resets", axis=proc)
        assert all(f.result().success for f in futures)
        for i in range(50):
            assert _set_path(probe, str(tmp_path / f"bag{i:02d}"))
            res = probe.answer(Trigger, "/feed_axis/record/start", Trigger.Request())
            assert res.success, res.message
            assert probe.answer(Trigger, "/feed_axis/reset", Trigger.Request()).success
            res = probe.answer(Trigger, "/feed_axis/record/stop", Trigger.Request())
            assert res.success, res.message
        n = len(probe.got("/worktable/imu"))
        probe.wait_for(
            lambda: len(probe.got("/worktable/imu")) > n + 20, "the node goes on", axis=proc
        )
    finally:
        imu = probe.got("/worktable/imu")
        joints = probe.got("/joint_states")
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    assert all(math.isfinite(m.linear_acceleration.z) for m in imu)
    assert all(math.isfinite(m.position[0]) and math.isfinite(m.velocity[0]) for m in joints)
    log = proc.log()
    assert log.count("recording finalized") == 50, log
    for i in range(50):
        bag = tmp_path / f"bag{i:02d}"
        info = bag_info(bag)
        assert sum(t.message_count for t in info.metadata.topics) == info.metadata.message_count
        with open(next(bag.glob("*.mcap")), "rb") as f:  # a second reader: summary present
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None
            times = sorted(
                m.log_time for _, ch, m in reader.iter_messages() if ch.topic == "/worktable/imu"
            )
        assert summary.statistics.message_count == info.metadata.message_count
        assert all(b - a == 1_000_000 for a, b in zip(times, times[1:])), bag


def test_flood_of_bad_commands_is_counted_not_logged(tmp_path):
    """D1: 3000 NaN commands as fast as one publisher can send them: every one is either
    rejected or counted as lost before the node took it, and the log holds a handful of
    summary lines, not one per message."""
    proc = AxisProcess(
        domain(21), tmp_path / "axis.log", "speed_factor:=0.0", "diagnostics_period:=0.2"
    )
    probe = Probe(domain(21))
    sent = 3000
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")
        probe.wait_for(lambda: probe.got("/diagnostics"), "diagnostics", axis=proc)
        pub = probe.publisher(TwistStamped, "cmd_vel")
        bad = TwistStamped()
        bad.twist.linear.z = math.nan
        for _ in range(sent):
            pub.publish(bad)

        def accounted() -> int:
            got = probe.got("/diagnostics")
            v = diag_values(got[-1]) if got else {}
            return sum(
                int(v.get(k, 0)) for k in ("rejected_messages", "lost_commands", "dropped_commands")
            )

        probe.wait_for(lambda: accounted() >= sent, f"{sent} commands accounted for", axis=proc)
        assert accounted() == sent
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    lines = [x for x in proc.log().splitlines() if "not applied" in x]
    assert 1 <= len(lines) <= 20, lines
    assert "twist.linear.z = nan is not finite" in lines[-1]


def _file_size_limit() -> None:
    """In the child: files stop growing at 256 KiB (EFBIG, as a full disk), no SIGXFSZ."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (256 * 1024, 256 * 1024))


def test_failed_recording_goes_warn_and_is_logged_once(tmp_path):
    """D9: when the bag cannot grow any more, /diagnostics says WARN 'recording failed' and
    the log says it once; the simulation goes on."""
    bag = tmp_path / "full"
    proc = AxisProcess(
        domain(22),
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        f"record.path:={bag}",
        "diagnostics_period:=0.2",
        preexec=_file_size_limit,
    )
    probe = Probe(domain(22))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")

        def failed() -> bool:
            got = probe.got("/diagnostics")
            return bool(got) and "recording failed" in got[-1].status[0].message

        probe.wait_for(failed, "diagnostics saying the recording failed", axis=proc)
        last = probe.got("/diagnostics")[-1]
        assert last.status[0].level == b"\x01"
        assert diag_values(last)["recording"] == "failed"
        assert "disk full" in diag_values(last)["record_error"]
        n = len(probe.got("/diagnostics"))
        probe.wait_for(
            lambda: len(probe.got("/diagnostics")) > n + 3, "the node goes on", axis=proc
        )
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    assert proc.log().count(f"recording {bag} failed") == 1, proc.log()
