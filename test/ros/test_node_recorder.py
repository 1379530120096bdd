# SPDX-License-Identifier: Apache-2.0
"""The node's recorder and ballscrew-replay on a bag from a real node run (domain offsets 73–75).

One live run (module fixture) records commands (one rejected), a run-time parameter change and
a reset; it is read back with rosbags' AnyReader and with mcap's reader, compared with what a
subscriber received over DDS, and replayed. Messages are compared by value (floats by their bit
patterns): rclpy's CDR serializer leaves alignment padding bytes uninitialised, so the raw bytes
of equal messages can differ in their padding.
"""

from __future__ import annotations

import importlib
import json
import math
import signal
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from domains import domain
from geometry_msgs.msg import TwistStamped, WrenchStamped
from mcap.reader import make_reader
from node_harness import AxisProcess, Probe
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from ballscrew_ros.bag import BagWriter
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.replay import replay


def get_message(type_name: str) -> type:
    """'pkg/msg/Type' → the rclpy message class."""
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def bits(value):
    """A message (or field) as nested tuples; floats by their IEEE bits, so NaN == NaN."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    if hasattr(value, "get_fields_and_field_types"):
        return tuple(
            (name, bits(getattr(value, name))) for name in value.get_fields_and_field_types()
        )
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist") or hasattr(value, "typecode"):
        return tuple(bits(x) for x in value)
    return value


def decoded(bag: Path, skip=("/diagnostics",)) -> dict:
    """(topic, log_time, n) → message bits, read with the project's reader + rclpy."""
    out, seen = {}, {}
    for m in read_messages(bag):
        if m.topic in skip:
            continue
        n = seen.get((m.topic, m.log_time_ns), 0)
        seen[(m.topic, m.log_time_ns)] = n + 1
        out[(m.topic, m.log_time_ns, n)] = bits(deserialize_message(m.data, get_message(m.type)))
    return out


def twist(v: float) -> TwistStamped:
    m = TwistStamped()
    m.twist.linear.z = v
    return m


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """A recorded live run: (bag path, imu messages the probe received)."""
    tmp = tmp_path_factory.mktemp("live")
    bag = tmp / "run"
    proc = AxisProcess(
        domain(73),
        tmp / "axis.log",
        "speed_factor:=0.0",
        "command_timeout:=0.0",
        f"record.path:={bag}",
    )
    probe = Probe(domain(73))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: probe.got("/worktable/imu"), "imu", axis=proc)
        vel = probe.publisher(TwistStamped, "cmd_vel")
        vel.publish(twist(0.02))
        vel.publish(twist(math.nan))  # rejected, recorded
        force = WrenchStamped()
        force.wrench.force.z = 3000.0
        probe.publisher(WrenchStamped, "cmd_force").publish(force)
        req = SetParameters.Request(
            parameters=[
                Parameter(
                    name="excitation.amplitude",
                    value=ParameterValue(
                        type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                        double_array_value=[0.0, 0.0, 40.0],
                    ),
                ),
                Parameter(
                    name="excitation.frequency",
                    value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=200.0),
                ),
            ]
        )
        assert all(
            r.successful
            for r in probe.answer(SetParameters, "/feed_axis/set_parameters", req).results
        )
        n = len(probe.got("/worktable/imu"))
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > n + 50, "50 more imu", axis=proc)
        assert probe.answer(Trigger, "/feed_axis/reset", Trigger.Request()).success
        vel.publish(twist(-0.01))
        n = len(probe.got("/worktable/imu"))
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > n + 50, "50 more imu", axis=proc)
    finally:
        imu = probe.got("/worktable/imu")
        probe.close()
        code = proc.stop(signal.SIGINT)
    assert code == 0, proc.log()
    return bag, imu


def test_bag_reads_back_with_rosbags_and_mcap(live):
    bag, imu_received = live
    info = bag_info(bag)  # complete: summary + metadata.yaml
    custom = info.metadata.custom_data
    params = json.loads(custom["ballscrew_ros.parameters"])
    assert params["speed_factor"] == 0.0 and params["model.integrator.dt"] == 1e-4
    assert custom["ballscrew_ros.version"] and json.loads(custom["ballscrew_ros.command_line"])
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        rb_imu = {}
        cmd_vel = []
        for con, t, raw in reader.messages():
            msg = reader.deserialize(raw, con.msgtype)
            if con.topic == "/worktable/imu":
                rb_imu[t] = msg.linear_acceleration.z
            elif con.topic == "/cmd_vel":
                cmd_vel.append(msg.twist.linear.z)
    assert counts["/worktable/imu"] == len(rb_imu) > 100
    assert cmd_vel[0] == 0.02 and math.isnan(cmd_vel[1]) and cmd_vel[2] == -0.01
    # set_parameters (not atomically) applies its two parameters one after the other: the
    # simulation thread may take them at one output boundary or at two
    assert counts["/feed_axis/reset"] == 1 and counts["/feed_axis/applied_parameters"] in (1, 2)
    with open(next(bag.glob("*.mcap")), "rb") as f:
        mc_imu = {
            m.log_time: deserialize_message(m.data, Imu).linear_acceleration.z
            for _, _, m in make_reader(f).iter_messages(topics=["/worktable/imu"])
        }
    assert mc_imu == rb_imu
    # what went over DDS is in the bag, exactly, at its stamp (log_time = model time)
    for m in imu_received:
        t = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        assert rb_imu[t] == m.linear_acceleration.z


def test_replay_is_deterministic_and_reproduces_the_live_run(live, tmp_path):
    """Tolerance 0: commands are logged at the boundary where the live node applied them, so
    replay applies them at the same model time (see ballscrew_ros.replay)."""
    bag, _ = live
    r1 = replay(bag, tmp_path / "r1")
    replay(bag, tmp_path / "r2")
    a, b, c = decoded(bag), decoded(tmp_path / "r1"), decoded(tmp_path / "r2")
    assert b == c
    assert a.keys() == b.keys()
    diff = [k for k in a if a[k] != b[k]]
    assert not diff, diff[:5]
    assert r1.periods > 100


def test_replays_in_two_processes_are_equal_byte_for_byte(live, tmp_path):
    """The output bytes, not only the values: replay writes canonical CDR (zeroed padding)."""
    bag, _ = live
    for name in ("p1", "p2"):
        proc = _replay_cli(str(bag), "-o", str(tmp_path / name))
        assert proc.returncode == 0, proc.stderr
    one, two = (list(read_messages(tmp_path / n)) for n in ("p1", "p2"))
    assert len(one) == len(two) > 100
    assert all(
        (a.topic, a.log_time_ns, a.data) == (b.topic, b.log_time_ns, b.data)
        for a, b in zip(one, two)
    )


def test_sigterm_finalizes_the_bag(tmp_path):
    bag = tmp_path / "term"
    proc = AxisProcess(
        domain(74), tmp_path / "axis.log", "speed_factor:=0.0", f"record.path:={bag}"
    )
    probe = Probe(domain(74))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > 20, "imu", axis=proc)
    finally:
        probe.close()
        code = proc.stop(signal.SIGTERM)
    assert code == 0, proc.log()
    info = bag_info(bag)
    assert (bag / "metadata.yaml").is_file() and info.metadata.message_count > 20
    assert sum(t.message_count for t in info.metadata.topics) == info.metadata.message_count


def _replay_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.replay", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_replay_errors_are_clear(live, tmp_path):
    bag, _ = live
    # a truncated file (cut off like a kill -9, no summary)
    cut = tmp_path / "cut"
    cut.mkdir()
    mcap = next(bag.glob("*.mcap"))
    (cut / mcap.name).write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    (cut / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    r = _replay_cli(str(cut), "-o", str(tmp_path / "o1"))
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "repair" in r.stderr or "corrupt" in r.stderr or "truncated" in r.stderr, r.stderr
    # a missing metadata.yaml
    nometa = tmp_path / "nometa"
    nometa.mkdir()
    (nometa / mcap.name).write_bytes(mcap.read_bytes())
    r = _replay_cli(str(nometa), "-o", str(tmp_path / "o2"))
    assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
    assert "metadata.yaml" in r.stderr, r.stderr
    # a valid bag that no feed_axis node recorded
    other = tmp_path / "other"
    with BagWriter(other) as w:
        w.add_topic("/x", "sensor_msgs/msg/Imu")
    r = _replay_cli(str(other), "-o", str(tmp_path / "o3"))
    assert r.returncode != 0 and "not a feed_axis recording" in r.stderr, r.stderr
    # the output exists already: never overwritten
    r = _replay_cli(str(bag), "-o", str(other))
    assert r.returncode != 0 and "exists" in r.stderr, r.stderr


def test_record_start_stop_at_run_time(tmp_path):
    """~/record/start with record.path set at run time, ~/record/stop finalizes; an existing
    bag is refused at once while the simulation goes on; a bag started mid-run is readable but
    replay says it needs one from the start."""
    bag = tmp_path / "later"
    proc = AxisProcess(domain(78), tmp_path / "axis.log", "speed_factor:=0.0")
    probe = Probe(domain(78))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: probe.got("/worktable/imu"), "imu", axis=proc)
        res = probe.answer(Trigger, "/feed_axis/record/start", Trigger.Request())
        assert not res.success and "record.path" in res.message
        req = SetParameters.Request(
            parameters=[
                Parameter(
                    name="record.path",
                    value=ParameterValue(
                        type=ParameterType.PARAMETER_STRING, string_value=str(bag)
                    ),
                )
            ]
        )
        assert probe.answer(SetParameters, "/feed_axis/set_parameters", req).results[0].successful
        assert probe.answer(Trigger, "/feed_axis/record/start", Trigger.Request()).success
        n = len(probe.got("/worktable/imu"))
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > n + 30, "30 more imu", axis=proc)
        assert probe.answer(Trigger, "/feed_axis/record/stop", Trigger.Request()).success
        res = probe.answer(Trigger, "/feed_axis/record/start", Trigger.Request())
        assert not res.success and "exists" in res.message
        n = len(probe.got("/worktable/imu"))
        probe.wait_for(
            lambda: len(probe.got("/worktable/imu")) > n + 10, "the node goes on", axis=proc
        )
    finally:
        probe.close()
        assert proc.stop() == 0, proc.log()
    assert bag_info(bag).metadata.message_count > 30
    r = _replay_cli(str(bag), "-o", str(tmp_path / "o"))
    assert r.returncode != 0 and "from the start of the run" in r.stderr, r.stderr
