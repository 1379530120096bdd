# SPDX-License-Identifier: Apache-2.0
"""Replay a recorded feed_axis run into a :class:`Session`, offline and as fast as possible.

The bag's custom_data (written by the node's recorder) gives the node parameters, the resolved
model parameter tree and the backend; its command topics give every command as received, logged
at the model time of the output-period boundary where the live node took it. Replay rebuilds
the session and, period by period, hands the same inputs to the same
:class:`~ballscrew_ros.axis.driver.AxisDriver` the node uses (reset, run-time parameters, then the
commands, checked against their recorded receive time), advances one period and writes the same
output messages (``cdr.output_cdr``, packed as the node packs them) to a new bag, with the
inputs and the label (``<node>/imperfections``, latched) copied over. No ROS install needed:
the commands are decoded by rosbags' type store (bag/types.py ``decode_cdr``) and checked on
their fields by the same code as the node's (axis/commands.py); nothing here imports rclpy or a
message package.

Why a live run is reproduced exactly: the only approximation between what a controller sent and
what the model saw is the time quantisation of commands to output periods — a command takes
effect at the first boundary after it arrived, up to one output period (1 ms at 1 kHz) late —
and that quantisation happens once, in the live node, and is recorded in the log time. Replay
applies each command at that same boundary, so with the same backend the outputs are equal bit
for bit (the tests check exact equality). A different backend (``--backend``) reproduces them
to its own agreement with the reference (fast vs reference: ~1e-9 relative). /diagnostics is
not replayed: it reports wall-clock figures of the live run.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ballscrew_ros.axis.driver import (
    COMMAND_KINDS,
    AxisDriver,
    Handover,
    Received,
)
from ballscrew_ros.axis.outputs import output_frames
from ballscrew_ros.axis.session_factory import axis_session
from ballscrew_ros.axis.settings import Structure, runtime_settings, structure
from ballscrew_ros.bag import BagError, BagWriter
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.types import decode_cdr
from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.params import ModelParams, ParameterError, from_dict
from ballscrew_ros.recording import (
    KEY_BACKEND,
    KEY_MODEL,
    KEY_ORIGIN,
    KEY_PARAMETERS,
    KEY_START,
    KEY_TOPICS,
    LABEL,
    role_qos,
    settings_from_message,
)
from ballscrew_ros.ros import cdr

INPUT_ROLES = (*COMMAND_KINDS, "parameters", "reset")
#: the recorded topics replay copies to its bag as they are: the inputs (which it also applies)
#: and the run's label (which it does not)
COPIED_ROLES = (*INPUT_ROLES, LABEL)
#: outputs replay writes (not /diagnostics: wall-clock figures of the live run)
OUTPUT_ROLES = (
    "accel",
    "imu",
    "deflection",
    "pose",
    "joint_states",
    "contact",
    "clock",
    "following_error",
    "servo_state",
)


class ReplayError(BallscrewError, ValueError):
    """The bag cannot be replayed; the text says why."""


@dataclass(frozen=True)
class RunDescription:
    """What a recording says about its run."""

    parameters: dict[str, Any]
    model: ModelParams
    backend: str
    topics: dict[str, str]  # role → topic
    types: dict[str, str]  # topic → type name
    custom_data: dict[str, str]
    end_ns: int  # log time of the last recorded message


@dataclass(frozen=True)
class ReplayResult:
    messages: int
    periods: int
    model_time: float  # s
    wall_time: float  # s, of the replay loop (without loading)
    #: the commands the driver did not apply, as the node did not: "topic at log time ns: why"
    rejected: tuple[str, ...] = ()


def describe(bag: str | Path) -> RunDescription:
    """The run a node recording describes; ReplayError if it is not one or cannot be replayed."""
    try:
        info = bag_info(bag)
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    meta = info.metadata
    custom = dict(meta.custom_data)
    missing = [
        k
        for k in (KEY_PARAMETERS, KEY_MODEL, KEY_BACKEND, KEY_TOPICS, KEY_START)
        if k not in custom
    ]
    if missing:
        raise ReplayError(
            f"{bag}: not a feed_axis recording (custom_data lacks "
            f"{', '.join(missing)}); record with the node's record.path"
        )
    if int(custom[KEY_START]) != 0:
        raise ReplayError(
            f"{bag}: recording started at model time "
            f"{int(custom[KEY_START]) * 1e-9:.6f} s; replay needs a recording "
            "from the start of the run (record.path set when the node starts)"
        )
    try:
        model = from_dict(json.loads(custom[KEY_MODEL]))
        parameters = json.loads(custom[KEY_PARAMETERS])
        topics = json.loads(custom[KEY_TOPICS])
    except (ValueError, ParameterError) as exc:
        raise ReplayError(f"{bag}: custom_data is unreadable: {exc}") from None
    return RunDescription(
        parameters=parameters,
        model=model,
        backend=custom[KEY_BACKEND],
        topics=topics,
        types={t.name: t.type for t in meta.topics},
        custom_data=custom,
        end_ns=meta.end_ns,
    )


#: the input types replay decodes (with rosbags' type store: no ROS install needed; its message
#: dataclasses have the ROS field names, and the command checks read fields only)
INPUT_TYPES = (
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/WrenchStamped",
    "std_msgs/msg/String",
    "std_msgs/msg/Empty",
    "geometry_msgs/msg/PointStamped",
    "sensor_msgs/msg/JointState",
    "trajectory_msgs/msg/JointTrajectory",
)


def _inputs(bag: str | Path, desc: RunDescription) -> dict[int, list[tuple[str, Any, Any]]]:
    """log_time → [(role, message, BagMessage)] of the recorded inputs (and the label), in
    receive order; a command's message is its CDR bytes, as the node took it."""
    by_topic = {desc.topics[r]: r for r in COPIED_ROLES if r in desc.topics}
    out: dict[int, list[tuple[str, Any, Any]]] = defaultdict(list)
    try:
        # every chunk is read, so its CRC is checked: a bag damaged where only outputs are
        # is refused too (repair it first), not replayed as if it were whole
        for m in read_messages(bag):
            if m.topic not in by_topic:
                continue
            if m.type not in INPUT_TYPES:
                raise ReplayError(
                    f"{bag}: {m.topic} has type {m.type!r}, expected one of "
                    f"{', '.join(INPUT_TYPES)}"
                )
            role = by_topic[m.topic]
            try:
                # a command as its bytes, as the node took it (the driver reads them)
                msg = bytes(m.data) if role in COMMAND_KINDS else decode_cdr(m.data, m.type)
            except BagError as exc:
                raise ReplayError(f"{bag}: {m.topic} at {m.log_time_ns} ns: {exc}") from None
            out[m.log_time_ns].append((role, msg, m))
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    for items in out.values():
        items.sort(key=lambda x: x[2].publish_time_ns if x[0] in COMMAND_KINDS else -1)
    return out


def replay(
    bag: str | Path, out: str | Path, backend: str | None = None, flush_period: float = 1.0
) -> ReplayResult:
    """Replay ``bag`` into a new bag ``out`` (never overwritten); ReplayError/BagError."""
    desc = describe(bag)
    # a parameter newer than the recording (axis.gravity_axial, foxglove.*, ...) has the
    # default it had before it existed
    parameters = {**node_defaults(), **desc.parameters}
    try:
        st: Structure = structure(parameters)
        settings = runtime_settings(parameters)
        session = axis_session(st, desc.model, parameters, backend=backend or desc.backend)
    except (KeyError, ValueError, ParameterError) as exc:
        raise ReplayError(f"{bag}: cannot rebuild the run: {exc}") from None
    frames = output_frames(st, desc.model, session.cascade is not None)
    driver = AxisDriver(
        session,
        settings,
        st.frame_id,
        st.joint_name,
        frames.motor_joint,
        float(parameters["servo.stream_stop_after"]),
    )
    inputs = _inputs(bag, desc)
    outputs = {r: desc.topics[r] for r in OUTPUT_ROLES if r in desc.topics}
    custom = {
        **desc.custom_data,
        "ballscrew_ros.replay_of": str(bag),
        KEY_BACKEND: session.backend.name,
    }
    origin = int(desc.custom_data.get(KEY_ORIGIN, "0"))  # ROS time of model time 0
    periods, rejected = 0, []
    t_wall = time.perf_counter()
    with BagWriter(out, flush_period=flush_period, custom_data=custom) as writer:
        for role in (*COPIED_ROLES, *OUTPUT_ROLES):
            topic = desc.topics.get(role)
            if topic is not None and topic in desc.types:
                writer.add_topic(topic, desc.types[topic], qos=role_qos(role))
        # the input times in order, consumed from the front: each period looks at one time,
        # so the loop is linear in periods + inputs (scanning every pending one was quadratic)
        pending = deque(sorted(inputs))
        while True:
            boundary = origin + driver.model_time_ns
            if pending and pending[0] < boundary:
                raise ReplayError(
                    f"{bag}: input logged at {pending[0] * 1e-9:.9f} s is not on "
                    "an output-period boundary of the run"
                )
            if boundary >= desc.end_ns:
                break
            h = Handover()
            taken = inputs[pending.popleft()] if pending and pending[0] == boundary else []
            for role, msg, raw in taken:
                writer.write(raw.topic, raw.data, raw.log_time_ns, raw.publish_time_ns)
                if role == LABEL:
                    continue
                if role == "reset":
                    h.reset = True
                elif role == "parameters":
                    try:
                        h.settings = settings_from_message(msg)
                    except ValueError as exc:
                        raise ReplayError(
                            f"{bag}: {raw.topic} at {raw.log_time_ns} ns: {exc}"
                        ) from None
                else:
                    # taken at the boundary (log time) on the stamps' clock, received at its
                    # publish time on the node clock (ros/recorder.py)
                    h.received.append(
                        Received(role, msg, raw.log_time_ns, raw.publish_time_ns, raw.type)
                    )
            rejected += [
                f"{desc.topics[r.received.kind]} at {r.received.receive_ns} ns: {r.reason}"
                for r in driver.handover(h)
            ]
            samples, model_ns = driver.advance()
            t_ns = origin + model_ns
            # the node's own packing (canonical bytes: two replays of one bag are equal byte
            # for byte); an output the recording lacks (an older bag) is not written
            for role, data in cdr.output_cdr(
                samples,
                0,
                t_ns,
                frames,
                driver.settings.gravity,
                periods % st.pose_every == 0,
                "clock" in outputs,
            ):
                if role in outputs:
                    writer.write(outputs[role], data, t_ns, t_ns)
            periods += 1
        count = writer.message_count
    return ReplayResult(
        messages=count,
        periods=periods,
        model_time=driver.model_time,
        wall_time=time.perf_counter() - t_wall,
        rejected=tuple(rejected),
    )
