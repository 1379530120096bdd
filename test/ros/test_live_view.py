# SPDX-License-Identifier: Apache-2.0
"""The live view: a real node process serving foxglove.port, read by an independent client of the
Foxglove WebSocket protocol written here on plain ``websockets`` (JSON control messages, binary
message data: opcode 1, uint32 subscription id, uint64 log time, payload). The client decodes
the CDR with a rosbags type store built only from the advertised ros2msg schema, and compares
the bytes with what a ROS subscriber on DDS receives (domain offsets 30–31)."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
import socket
import struct
import time
from pathlib import Path

import pytest
from domains import domain
from node_harness import WAIT, AxisProcess, Probe
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import Imu

from ballscrew_ros.ros.live_view import SUBPROTOCOL

websockets = pytest.importorskip("websockets", reason="websockets is in requirements-test.txt")

LAYOUT = Path(__file__).resolve().parents[2] / "config" / "foxglove" / "feed_axis.json"
IMU = "/worktable/imu"
COUNT = 500  # messages the client receives (a count, not a wall-clock window)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def foxglove_client(port: int, topic: str, count: int) -> tuple[dict, list]:
    """Connect, read the advertisements, subscribe ``topic``; (channels by topic, [(log_time,
    payload)]) of the first ``count`` messages."""
    end = time.monotonic() + WAIT
    while True:
        try:
            ws = await websockets.connect(
                f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None
            )
            break
        except OSError:
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.2)
    async with ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels: dict[str, dict] = {}
        while topic not in channels:
            msg = json.loads(await asyncio.wait_for(ws.recv(), WAIT))
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        await ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [{"id": 7, "channelId": channels[topic]["id"]}],
                }
            )
        )
        got: list[tuple[int, bytes]] = []
        while len(got) < count:
            frame = await asyncio.wait_for(ws.recv(), WAIT)
            if isinstance(frame, str):  # later advertisements
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
                continue
            op, sub_id, log_time = struct.unpack_from("<BIQ", frame)
            assert (op, sub_id) == (1, 7)
            got.append((log_time, frame[13:]))
    return channels, got


def _stamp_ns(cdr: bytes) -> int:
    """The header stamp [ns] of a serialized stamped message (sec, nanosec after the 4-byte
    encapsulation header)."""
    sec, nanosec = struct.unpack_from("<iI", cdr, 4)
    return sec * 10**9 + nanosec


def test_imu_live_at_1khz_decoded_from_the_advertised_schema(tmp_path):
    port = free_port()
    axis = AxisProcess(domain(30), tmp_path / "axis.log", f"foxglove.port:={port}")
    probe = Probe(domain(30))
    try:
        probe.subscribe(Imu, "/worktable/imu", raw=True)
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > 0, "imu on DDS", axis=axis)
        channels, got = asyncio.run(foxglove_client(port, IMU, COUNT))
        # DDS and the live view deliver on threads of their own: under load the probe's
        # subscription was hundreds of messages behind the live view (69 of 500 in common)
        probe.wait_for(
            lambda: _stamp_ns(probe.latest("/worktable/imu")) >= got[-1][0],
            "DDS up to the live view's last stamp",
            axis=axis,
        )
        dds = [bytes(b) for b in probe.got("/worktable/imu")]
    finally:
        probe.close()
        assert axis.stop() == 0, axis.log()
    imu = channels[IMU]
    assert (imu["encoding"], imu["schemaName"], imu["schemaEncoding"]) == (
        "cdr",
        "sensor_msgs/msg/Imu",
        "ros2msg",
    )
    assert {
        "/worktable/accel",
        "/worktable/deflection",
        "/worktable/contact",
        "/joint_states",
        "/diagnostics",
    } <= set(channels)

    # decode with a store that knows only what the server advertised
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(imu["schema"], imu["schemaName"]))
    times = [t for t, _ in got]
    assert len(got) == COUNT
    steps = {b - a for a, b in itertools.pairwise(times)}
    assert steps == {1_000_000}, f"log times not 1 ms apart (none dropped): {sorted(steps)[:5]}"
    for t, payload in got:
        m = store.deserialize_cdr(payload, "sensor_msgs/msg/Imu")
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t
        assert m.header.frame_id == "accelerometer"
        assert m.orientation_covariance[0] == -1.0
        assert math.isfinite(m.linear_acceleration.z)
    # the very bytes DDS carried, message for message (by stamp)
    by_time = dict(got)
    on_dds = {_stamp_ns(b): b for b in dds}
    both = sorted(set(on_dds) & set(by_time))
    assert len(both) > 0.5 * len(got), f"only {len(both)} of {len(got)} stamps also on DDS"
    assert all(on_dds[t] == by_time[t] for t in both)


def test_layout_plots_topics_the_node_serves():
    layout = json.loads(LAYOUT.read_text())
    paths = [s["value"] for cfg in layout["configById"].values() for s in cfg.get("paths", [])]
    assert paths, "the layout has no plot series"
    topics = {p.split(".", 1)[0] for p in paths}
    served = {
        "/worktable/accel",
        "/worktable/imu",
        "/worktable/deflection",
        "/worktable/contact",
        "/joint_states",
        "/diagnostics",
        "/worktable/following_error",
        "/servo/state",
    }  # servo/state: drive.model = servo
    assert topics <= served, topics - served
    assert any("rtf" in p for p in paths) and any("contact" in p for p in paths)


def test_a_live_view_that_cannot_bind_leaves_the_node_running(tmp_path):
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    axis = AxisProcess(domain(31), tmp_path / "axis.log", f"foxglove.port:={port}")
    probe = Probe(domain(31))
    try:
        probe.subscribe(Imu, "worktable/imu")
        probe.wait_for(lambda: len(probe.got("worktable/imu")) > 50, "imu messages", axis=axis)
        log = axis.log()
    finally:
        probe.close()
        assert axis.stop() == 0, axis.log_path.read_text()
        taken.close()
    assert "no live view" in log and str(port) in log, log
