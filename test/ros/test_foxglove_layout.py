# SPDX-License-Identifier: Apache-2.0
"""The shipped Foxglove layout against a real bag of the node (issue 22 item 8, domain offset
64): Foxglove's Plot drops every message of a series whose ``timestampMethod`` is
``headerStamp`` when the message has no top-level ``header`` (std_msgs/Float64,
Float64MultiArray), so every such series must be of a topic whose recorded message definition
has one. The definitions are read back with rosbags' AnyReader, not the project's reader. The
node runs the servo drive (drive.model = servo), which publishes every output of the kinematic
axis and servo/state besides."""

from __future__ import annotations

import json
from pathlib import Path

from domains import domain
from node_harness import AxisProcess, Probe
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import Imu

LAYOUT = Path(__file__).resolve().parents[2] / "config" / "foxglove" / "feed_axis.json"


def _series(layout: dict) -> list[dict]:
    return [s for cfg in layout["configById"].values() for s in cfg.get("paths", [])]


def _topic(path: str) -> str:
    """The topic of a message path: '/worktable/contact.data[0]' → '/worktable/contact'."""
    return path.split(".", 1)[0]


def _has_header(msgtype: str, msgdef: str) -> bool:
    """True if the message (ros2msg text with its dependencies) has a std_msgs/Header field
    named header at its top level."""
    _, fields = get_types_from_msg(msgdef, msgtype)[msgtype]
    return any(name == "header" and spec[1] == "std_msgs/msg/Header" for name, spec in fields)


def test_every_header_stamp_series_is_of_a_message_with_a_header(tmp_path):
    bag = tmp_path / "bag"
    # servo.cycle 0.5 ms: a multiple of the harness' coarse Newmark step (0.1 ms)
    proc = AxisProcess(
        domain(64),
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        "diagnostics_period:=0.1",
        f"record.path:={bag}",
        "model.drive.model:=servo",
        "servo.cycle:=0.0005",
    )
    probe = Probe(domain(64))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > 300, "imu", axis=proc)
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        definitions = {c.topic: (c.msgtype, c.msgdef.data) for c in reader.connections}
    series = _series(json.loads(LAYOUT.read_text()))
    stamped = [s["value"] for s in series if s.get("timestampMethod") == "headerStamp"]
    assert stamped, "no series plotted by header stamp"
    for s in series:
        assert s.get("timestampMethod") in ("headerStamp", "receiveTime"), s
        assert _topic(s["value"]) in definitions, f"{s['value']}: the node records no such topic"
    headerless = [p for p in stamped if not _has_header(*definitions[_topic(p)])]
    assert not headerless, (
        f"{headerless}: timestampMethod headerStamp on messages without a "
        "header, which Foxglove's Plot drops; use receiveTime"
    )
