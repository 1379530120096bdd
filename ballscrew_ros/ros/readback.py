# SPDX-License-Identifier: Apache-2.0
"""The floats of a feed_axis node's outputs read back from its recording, in bulk.

The node packs every output with a fixed layout (ros/cdr.py): the messages of one output topic
have one length and the same bytes but for their values (the stamp and the float64 fields; the
frame ids and joint names, its only variable parts, are fixed per node). So the messages of a
topic are read in batches: joined, checked to have the node's layout byte for byte where it is
constant, and each field taken at its offset for the whole batch with numpy. A batch whose
messages do not all have the layout (another writer; a bag of messages serialized by rclpy,
which leaves padding uninitialised) is read message by message through rclpy, as every message
is with ``bulk=False``; both give the same doubles.

Reading every message through rclpy (``deserialize_message`` and a Python function of the
message object) took three times as long as the whole read-back takes now, mcap's reading of
the file included (``ballscrew-bench readback``); the bulk read is a few numpy operations per
batch.

The layouts are the node's own: two periods of random values packed by ``cdr.output_cdr`` with
the frames the recording's first messages show. The 4-byte words in which the two packings
differ hold values (CDR aligns every primitive to its size from the end of the encapsulation
header, so no word holds both a value and a byte of the layout), the rest is constant; a
field's offset is where the value rclpy reads of the first packing lies, the one 8-byte aligned
place that holds it.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message

from ballscrew_ros.axis.outputs import Frames
from ballscrew_ros.ros import cdr
from ballscrew_ros.session import Samples

#: the floats a reader takes of one message (rclpy's object of the topic's type)
Take = Callable[[Any], tuple[float, ...]]
#: messages of a topic read at a time: large enough that numpy's per-call cost vanishes, small
#: enough that the batches' bytes stay a few MB (the floats kept are 8 bytes each)
BATCH = 4096
#: two stamps [ns] in which every 4-byte word (sec, nanosec) differs
_STAMPS = (1_234_567_891_234_567_891, 987_654_321_987_654_321)
_DOUBLE = struct.Struct("<d")


@dataclass(frozen=True)
class Layout:
    """One output's fixed CDR layout: a message of it, which of its bytes every message of the
    layout has alike, and the offsets of the float64 fields a reader takes [bytes]."""

    template: np.ndarray  # uint8
    constant: np.ndarray  # bool, per byte of template
    offsets: tuple[int, ...]


def random_samples(rows: int, rng: np.random.Generator) -> Samples:
    """``rows`` output periods of normal random values in every field of Samples."""
    empty = Samples()
    return Samples(
        **{
            f.name: rng.standard_normal((rows, *getattr(empty, f.name).shape[1:]))
            for f in fields(Samples)
        }
    )


def node_layouts(frames: Frames, takes: Mapping[str, tuple[type, Take]]) -> dict[str, Layout]:
    """The layouts of the roles of ``takes`` that a node with ``frames`` packs (servo_state
    only with a motor joint); a role whose taken fields are not each in one place of its
    layout has none (it is read per message)."""
    rng = np.random.default_rng(0)
    # random values throughout, the torque constant too (at 1 N m/A the motor current in
    # servo/state would be packed equal to the torque: two places of one value)
    a, b = (
        dict(
            cdr.output_cdr(
                random_samples(1, rng),
                0,
                t_ns,
                replace(frames, torque_constant=float(rng.uniform(1.0, 2.0))),
                (0.1, 0.2, 9.8),
                True,
                False,
            )
        )
        for t_ns in _STAMPS
    )
    layouts = {}
    for role, (cls, take) in takes.items():
        if role not in a or len(a[role]) != len(b[role]):
            continue
        one, other = np.frombuffer(a[role], np.uint8), np.frombuffer(b[role], np.uint8)
        words = np.zeros(-(-one.size // 4) * 4, bool)  # the 4-byte words, the header first
        words[: one.size] = one != other
        varying = np.repeat(words.reshape(-1, 4).any(axis=1), 4)[: one.size]
        offsets = []
        for value in take(deserialize_message(a[role], cls)):
            packed = _DOUBLE.pack(value)
            places = [
                o for o in range(4, one.size - 7, 8) if a[role][o : o + 8] == packed
            ]  # float64 is aligned to 8 from the header's end (offset 4)
            if len(places) != 1:
                break
            offsets.append(places[0])
        else:
            layouts[role] = Layout(one, ~varying, tuple(offsets))
    return layouts


def bulk_read(batch: list[bytes], layout: Layout) -> np.ndarray | None:
    """The taken fields of ``batch`` (one row per message), or None unless every message has
    the layout: its length and its constant bytes."""
    size = layout.template.size
    if any(len(data) != size for data in batch):
        return None
    joined = b"".join(batch)
    rows = np.frombuffer(joined, np.uint8).reshape(len(batch), size)
    if not (rows[:, layout.constant] == layout.template[layout.constant]).all():
        return None
    out = np.empty((len(batch), len(layout.offsets)))
    for k, offset in enumerate(layout.offsets):
        # the field of every message at once: a strided view of the joined bytes
        out[:, k] = np.ndarray((len(batch),), "<f8", joined, offset, (size,))
    return out


def message_read(batch: list[bytes], cls: type, take: Take) -> np.ndarray:
    """The taken fields of ``batch`` (one row per message), each message through rclpy."""
    return np.array([take(deserialize_message(data, cls)) for data in batch], float)


def _frames(
    batches: Mapping[str, list[bytes]], takes: Mapping[str, tuple[type, Take]]
) -> Frames | None:
    """The frames of the node whose first deflection and joint_states messages head
    ``batches``: the base frame, the joint and the motor joint (servo mode); None without them,
    or with joint_states of other than one or two joints (not a node's)."""
    if not (batches.get("deflection") and batches.get("joint_states")):
        return None
    base: str = deserialize_message(
        batches["deflection"][0], takes["deflection"][0]
    ).header.frame_id
    joints: list[str] = list(
        deserialize_message(batches["joint_states"][0], takes["joint_states"][0]).name
    )
    if len(joints) not in (1, 2):
        return None
    return Frames(base=base, imu="", joint=joints[0], motor_joint="".join(joints[1:]))


class OutputReader:
    """The fields ``takes`` names of a recording's outputs, message by message as they are
    added, read a batch at a time (bulk where a batch has the node's layout, module
    docstring); ``bulk=False`` reads every message through rclpy."""

    def __init__(self, takes: Mapping[str, tuple[type, Take]], bulk: bool = True) -> None:
        self.takes = takes
        self.bulk = bulk
        self._batches: dict[str, list[bytes]] = {role: [] for role in takes}
        self._read: dict[str, list[np.ndarray]] = {role: [] for role in takes}
        self._layouts: dict[str, Layout] | None = None  # found at the first batch read

    def add(self, role: str, data: bytes) -> None:
        batch = self._batches[role]
        batch.append(data)
        if len(batch) == BATCH:
            self._flush(role)

    def _flush(self, role: str) -> None:
        batch = self._batches[role]
        if not batch:
            return
        if self._layouts is None:
            # the first batch read: every output's first message is still in its batch
            frames = _frames(self._batches, self.takes) if self.bulk else None
            self._layouts = {} if frames is None else node_layouts(frames, self.takes)
        cls, take = self.takes[role]
        layout = self._layouts.get(role)
        rows = bulk_read(batch, layout) if layout is not None else None
        if rows is None or not np.array_equal(
            rows[0], take(deserialize_message(batch[0], cls)), equal_nan=True
        ):  # (rclpy reads the first message as read here: the offsets are right)
            rows = message_read(batch, cls, take)
        self._read[role].append(rows)
        self._batches[role] = []

    def pop_rows(self, role: str) -> np.ndarray:
        """The fields of every message of ``role`` added, a row per message (of shape (0, 0)
        when none was), handed over: the reader keeps none of them."""
        self._flush(role)
        read = self._read.pop(role)
        return np.concatenate(read) if read else np.zeros((0, 0))
