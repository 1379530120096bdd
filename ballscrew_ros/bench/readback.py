# SPDX-License-Identifier: Apache-2.0
"""Read-back benchmark (`ballscrew-bench readback`, `python -m ballscrew_ros.bench.readback`):
how long ``ballscrew-program live`` takes to read a node's recording back into the table's
series (ros/program_client.py ``series_from_bag``), per minute of a run, at pose_rate 1000 and
100 Hz, in kinematic and in servo mode; the bulk path (the node's fixed CDR layouts read with
numpy, ros/readback.py) against the per-message rclpy path in the same run, and their ratio;
and what of it is the bag reader's: iterating ``read_messages`` over the same topics alone, and
mcap's reader alone (decompression and record parsing, without read_messages' per-message
object). Both paths' series are checked equal, element for element.

The recording is written as the node writes it (BagWriter, the node's topics and custom_data
roles, every output packed by ros/cdr.py ``output_cdr`` each period, joint_trajectory and
cmd_force commands), with random values in the Samples rows (compression sees real variety;
the layouts, and so the read-back's work, are the node's). Prints one JSON line; figures, no
pass/fail (process CPU time).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from geometry_msgs.msg import WrenchStamped
from mcap.reader import NonSeekingReader
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ballscrew_ros.axis.outputs import Frames
from ballscrew_ros.bag.reader import find_mcap, read_messages
from ballscrew_ros.bag.writer import BagWriter
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.recording import KEY_TOPICS, record_topics, role_qos
from ballscrew_ros.ros import cdr
from ballscrew_ros.ros.program_client import COMMAND_ROLES, SERIES_FIELDS, series_from_bag
from ballscrew_ros.ros.readback import random_samples

#: the node's topic names by role (its defaults, as a recording without a namespace has them)
NODE_TOPICS = {
    "accel": "/worktable/accel",
    "imu": "/worktable/imu",
    "deflection": "/worktable/deflection",
    "pose": "/worktable/pose",
    "joint_states": "/joint_states",
    "contact": "/worktable/contact",
    "following_error": "/worktable/following_error",
    "servo_state": "/servo/state",
    "cmd_force": "/cmd_force",
    "joint_trajectory": "/joint_trajectory",
}
NODE = "/feed_axis"
PUBLISH_RATE = 1000  # Hz, the node's shipped publish_rate
POSE_RATES = (1000, 100)  # Hz
#: a command every this many periods (a part program's blocks and loads)
COMMAND_EVERY = 5000
#: the frames of the node's shipped parameters
FRAMES = Frames(
    base="feed_axis_base",
    imu="accelerometer",
    joint="feed_axis_joint",
    motor_joint="feed_axis_motor_joint",
    torque_constant=1.5,
)


def synthetic_recording(
    path: Path, seconds: float, pose_rate: int, servo: bool, seed: int = 0
) -> Path:
    """A recording of ``seconds`` of a node at publish_rate 1000 Hz and ``pose_rate`` [Hz],
    written as the node writes it (module docstring), in servo mode (servo/state, the motor
    joint) or kinematic; the bag directory ``path``."""
    frames = FRAMES if servo else Frames(FRAMES.base, FRAMES.imu, FRAMES.joint)
    roles = {r: t for r, t in NODE_TOPICS.items() if servo or r != "servo_state"}
    topics = record_topics(roles, NODE)
    periods = round(seconds * PUBLISH_RATE)
    pose_every = PUBLISH_RATE // pose_rate
    rng = np.random.default_rng(seed)
    # one random block of periods, repeated with other stamps: packing is the cost here, and
    # blocks longer than a chunk (1 MiB) keep zstd from seeing the repetition
    block = 4096
    s = random_samples(block, rng)
    trajectory = serialize_message(
        JointTrajectory(joint_names=[FRAMES.joint], points=[JointTrajectoryPoint(positions=[0.5])])
    )
    force = serialize_message(WrenchStamped())
    with BagWriter(path, custom_data={KEY_TOPICS: json.dumps(topics.names)}) as bag:
        for role, name in topics.names.items():
            bag.add_topic(name, topics.types[role], qos=role_qos(role))
        for k in range(periods):
            t_ns = 1_000_000 * k
            if k % COMMAND_EVERY == 0:
                bag.write(topics.names["cmd_force"], force, t_ns, t_ns)
                bag.write(topics.names["joint_trajectory"], trajectory, t_ns, t_ns)
            for role, data in cdr.output_cdr(
                s, k % block, t_ns, frames, (0.0, 0.0, 9.81), k % pose_every == 0, False
            ):
                bag.write(topics.names[role], data, t_ns, t_ns)
    return path


def _cpu(run: Callable[[], object]) -> float:
    """CPU time of ``run()`` [s]."""
    t0 = time.process_time()
    run()
    return time.process_time() - t0


def _mcap_alone(bag: Path, topics: list[str]) -> None:
    """mcap's reader over ``topics`` as read_messages reads them in file order (a stream),
    without read_messages' checks and per-message object."""
    with open(find_mcap(bag), "rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        for _ in reader.iter_messages(topics=set(topics), log_time_order=False):
            pass


def measure(bag: Path, seconds: float) -> dict[str, float]:
    """The read-back's figures of ``bag`` (``seconds`` long) per minute of run [s] (CPU time),
    after checking that the bulk and the per-message read give equal series."""
    per_minute = 60.0 / seconds
    names = [NODE_TOPICS[r] for r in (*SERIES_FIELDS, *COMMAND_ROLES)]  # what the read-back reads
    bulk, reference = series_from_bag(bag), series_from_bag(bag, bulk=False)
    for name in bulk[0].__dataclass_fields__:
        a, b = getattr(bulk[0], name), getattr(reference[0], name)
        assert (a is None and b is None) or np.array_equal(a, b), name
    assert bulk[1:] == reference[1:]

    def count(log_time_order: bool) -> None:
        sum(1 for _ in read_messages(bag, topics=names, log_time_order=log_time_order))

    out = {
        "bulk_s": _cpu(lambda: series_from_bag(bag)),
        "per_message_s": _cpu(lambda: series_from_bag(bag, bulk=False)),
        # what of it is reading the bag: read_messages alone, in the order the read-back asks
        # for (the file's) and in log-time order (read_messages' default, the read-back's
        # before), and mcap's reader alone
        "read_messages_s": _cpu(lambda: count(False)),
        "read_messages_log_time_order_s": _cpu(lambda: count(True)),
        "mcap_reader_s": _cpu(lambda: _mcap_alone(bag, names)),
    }
    figures = {f"{k}_per_min": v * per_minute for k, v in out.items()}
    figures["bulk_over_per_message"] = out["bulk_s"] / out["per_message_s"]
    return figures


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(prog="ballscrew-bench readback")
    ap.add_argument("--seconds", type=float, default=60.0, help="length of each recording [s]")
    args = ap.parse_args(argv)
    out: dict[str, object] = {"seconds": args.seconds, "publish_rate_hz": PUBLISH_RATE}
    with tempfile.TemporaryDirectory() as tmp:
        for servo in (False, True):
            for pose_rate in POSE_RATES:
                key = f"{'servo' if servo else 'kinematic'}_pose_rate_{pose_rate}"
                bag = synthetic_recording(Path(tmp) / key, args.seconds, pose_rate, servo)
                out[key] = measure(bag, args.seconds)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
