# SPDX-License-Identifier: Apache-2.0
"""In-node recording: the feed_axis node writes its run into a rosbag2/MCAP bag from the
simulation thread, at the full publish rate, with no DDS round trip (ballscrew_ros.bag.BagWriter).
Once a recorder is handed over, only the simulation thread writes to, and closes, it: start and
stop reach it through the same hand-over as the commands, so nothing writes into a bag being
finalized (what :meth:`Recorder.open` writes, it writes before the hand-over).

Time (the contract with replay and with bags of other recorders): every log_time is ROS time,
``stamp_origin_ns`` + model time [ns], where ``stamp_origin_ns`` (custom_data key) is the ROS
time model time 0 maps to: the node clock when the first output period runs, or 0 when the node
runs on /clock (publish_clock or use_sim_time). So a bag of the twin lies on the same timeline
as a bag ``ballscrew-record`` made of a real sensor at the same time, and model time stays
exact (log_time − stamp_origin_ns).

What a bag holds (topic names fully resolved, so /x_axis/... under a namespace):
- every command as received on ``cmd_vel`` / ``cmd_force``, rejected ones too: log_time is the
  output-period boundary at which the node took it (and applied it, if valid; the stamps'
  clock), publish_time its receive time on the node clock (ROS time; model time on /clock):
  its stamp was checked against the span between the two (axis/driver.py ``Received``);
- ``<node>/applied_parameters`` (std_msgs/String, JSON): the full set of run-time parameters
  each time a change takes effect, and ``<node>/reset`` (std_msgs/Empty) at a reset. (Not
  rcl_interfaces/ParameterEvent: rosbags cannot read the CDR rclpy writes for its empty
  int64[]/float64[] sequences, so readers other than rclpy would fail on the bag.)
- every output (imu, accel, deflection, pose, joint_states, contact, /clock) and /diagnostics,
  log_time = publish_time = the message stamp, the same CDR bytes that went to DDS;
- ``<node>/imperfections`` (std_msgs/String, the custom_data label's text) once, at the first
  boundary, on a topic whose offered QoS is the node's latched one (transient_local), so
  ``ros2 bag play`` latches it again for the subscribers of the played bag;
- custom_data (metadata.yaml and an MCAP metadata record): the node's full parameter set, the
  resolved model parameter tree, backend, package version, command line, topic roles, the model
  time at which recording started and ``stamp_origin_ns``. Together these let
  ``ballscrew-replay`` rerun the run (the keys, roles and texts: ballscrew_ros/recording.py).
"""

from __future__ import annotations

import os
from typing import Any

from rclpy.serialization import serialize_message
from std_msgs.msg import Empty, String

from ballscrew_ros.axis.driver import Handover
from ballscrew_ros.axis.settings import Settings
from ballscrew_ros.bag import BagError, BagWriter
from ballscrew_ros.bag.types import message_type
from ballscrew_ros.recording import (
    KEY_IMPERFECTIONS,
    KEY_NODE,
    KEY_ORIGIN,
    KEY_START,
    LABEL,
    RecordTopics,
    role_qos,
    settings_json,
)

#: answers of ~/record/start that name the bag (message of a success, and of the refusal)
STARTED = "recording to {path} from the next output period"
ALREADY = "already recording to {path}"


def recording_path(answer: str) -> str | None:
    """The bag directory a ~/record/start answer names (:data:`STARTED` or :data:`ALREADY`),
    else None: a client's one way to read it, whatever the path holds (spaces too)."""
    for template in (STARTED, ALREADY):
        head, tail = template.split("{path}")
        if answer.startswith(head) and answer.endswith(tail) and len(answer) > len(head + tail):
            return answer[len(head) : len(answer) - len(tail)]
    return None


def settings_message(settings: Settings) -> String:
    """The run-time parameters in force from now on (recording.py ``settings_json``)."""
    return String(data=settings_json(settings))


class Recorder:
    """A bag being written by the node; errors stop the recording, never the simulation.
    Every ``*_ns`` argument of the methods is ROS time (origin + model time). The bag is made
    by :meth:`open`, which needs the stamp origin: at once when the node runs, else when the
    simulation thread attaches it at the first output period (the origin is taken there)."""

    def __init__(
        self,
        path: str,
        flush_period: float,
        topics: RecordTopics,
        custom_data: dict[str, str],
        cmd_vel_type: str,
    ) -> None:
        self.topics = topics
        self.node_name = custom_data[KEY_NODE]
        self._types = {**topics.types, "cmd_vel": cmd_vel_type}
        for msgtype in set(self._types.values()):  # BagError now; and open() is quick then
            message_type(msgtype)  # cached: the definitions take 0.5 s the first time
        self._flush_period = flush_period
        self._custom_data = custom_data
        self.error = ""
        #: absolute: the path is said to clients (~/record/start) that may run elsewhere
        self.path = os.path.abspath(path)
        self.writer: BagWriter | None = None  # once opened
        self._by_topic = {name: role for role, name in topics.names.items()}

    def open(self, start_ns: int, origin_ns: int) -> None:
        """Make the bag: ``start_ns`` is the model time of its first boundary, ``origin_ns`` the
        ROS time of model time 0; the label goes in at that boundary, its first message.
        BagError at once: exists, read-only, disk full."""
        writer = BagWriter(
            self.path,
            flush_period=self._flush_period,
            custom_data={**self._custom_data, KEY_START: str(start_ns), KEY_ORIGIN: str(origin_ns)},
        )
        writer.open()
        try:
            for role, name in self.topics.names.items():
                writer.add_topic(name, self._types[role], qos=role_qos(role))
            if LABEL in self.topics.names:
                boundary_ns = origin_ns + start_ns
                writer.write(
                    self.topics.names[LABEL],
                    serialize_message(String(data=self._custom_data[KEY_IMPERFECTIONS])),
                    boundary_ns,
                    boundary_ns,
                )
        except BagError:
            writer.close()
            raise
        self.writer = writer

    def write(self, topic: str, data: bytes, log_ns: int, publish_ns: int) -> None:
        """One serialized message; a failure is kept in ``error`` and ends the recording."""
        if self.error:
            return
        assert self.writer is not None  # the node records with a Recorder once it is open
        try:
            self.writer.write(topic, data, log_ns, publish_ns)
        except BagError as exc:
            self.error = str(exc)

    def _write(self, topic: str, msg: Any, log_ns: int, publish_ns: int) -> None:
        """A message object, or its CDR bytes (a raw subscription's: joint_trajectory)."""
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        self.write(topic, data, log_ns, publish_ns)

    def handover(self, h: Handover, boundary_ns: int) -> None:
        """What the simulation thread took at the boundary ``boundary_ns``."""
        names = self.topics.names
        if h.reset:
            self._write(names["reset"], Empty(), boundary_ns, boundary_ns)
        if h.settings is not None:
            self._write(names["parameters"], settings_message(h.settings), boundary_ns, boundary_ns)
        for r in h.received:
            self._write(
                names[r.kind], r.msg, boundary_ns, r.receive_ns if r.node_ns is None else r.node_ns
            )

    @property
    def message_count(self) -> int:
        return self.writer.message_count if self.writer is not None else 0

    def status(self) -> dict[str, str]:
        return {
            "recording": "failed" if self.error else self.path,
            "record_path": self.path,
            "messages_recorded": str(self.message_count),
            "record_error": self.error or "none",
        }

    def close(self) -> None:
        if self.writer is None:
            return
        try:
            self.writer.close()
        except BagError as exc:
            self.error = self.error or str(exc)
