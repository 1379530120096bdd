# SPDX-License-Identifier: Apache-2.0
"""A trajectory_msgs/JointTrajectory as arrays: from its CDR bytes (what the node takes from DDS
and a bag holds) or from a message object (rclpy's, rosbags'), checked for its layout.

Per point, a message object costs Python objects and attribute reads: rclpy's deserialization of
a 10 000-point trajectory (a part program's 100 s block, a point every 10 ms) took ~200 ms and
reading its fields ~100 ms more, on the simulation thread that must keep a 1 kHz period. The
bytes are read here with numpy instead: the points of a valid message all have the same number of
entries in each sequence, so from the second point on their fields lie at offsets that repeat
every point (:func:`_predicted`); every sequence's count is read at its predicted offset and
compared, and a message whose points differ (an effort on some of them) is walked point by
point instead.

CDR here is XCDR1 (what rmw_fastrtps and rosbag2 use), little or big endian: each primitive
aligned to its size counted from the end of the 4-byte encapsulation header, a sequence a
uint32 count before its elements, a string a uint32 length (with the NUL) before its bytes.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_ros.errors import BallscrewError

#: the sequences of a JointTrajectoryPoint, in their order (effort is not used by the axis)
SEQUENCES = ("positions", "velocities", "accelerations", "effort")


class LayoutError(BallscrewError, ValueError):
    """A joint_trajectory that is not valid CDR or whose points' sequences do not fit its
    joint_names; the text names the field."""


@dataclass(frozen=True)
class Time:
    sec: int
    nanosec: int


@dataclass(frozen=True)
class Header:
    stamp: Time
    frame_id: str


@dataclass(frozen=True)
class TrajectoryArrays:
    """The message's header and joint names, each point's time_from_start [s] and, per
    sequence of SEQUENCES but effort, its values (points × joints) or None where no point
    gives any."""

    header: Header
    joint_names: list[str]
    time: np.ndarray
    values: tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]


def _check_counts(counts: np.ndarray, n_names: int) -> None:
    """LayoutError naming the first point whose positions, velocities or accelerations
    (``counts``: points × those three) do not have one entry per joint name or whose positions
    are empty, or a velocity or acceleration given on some points only."""
    mismatch = (counts != 0) & (counts != n_names)
    # per point, judged in this order: positions' count, positions empty, the others' counts
    problems = np.column_stack((mismatch[:, 0], counts[:, 0] == 0, mismatch[:, 1:]))
    bad = np.flatnonzero(problems.any(axis=1))
    if bad.size:
        k = int(bad[0])
        which = int(np.argmax(problems[k]))
        if which == 1:
            raise LayoutError(f"points[{k}].positions is empty")
        f = 0 if which == 0 else which - 1
        raise LayoutError(
            f"points[{k}].{SEQUENCES[f]} has {int(counts[k, f])} entries for {n_names} names"
        )
    for f, name in ((1, "velocity"), (2, "acceleration")):
        given = counts[:, f] > 0
        if given.any() and not given.all():
            raise LayoutError(
                f"{name} given on some points only (points[{int(np.argmin(given))}] has none): "
                "give it on every point or on none"
            )


def _arrays(
    header: Header,
    names: list[str],
    time: np.ndarray,
    counts: np.ndarray,
    gather: Callable[[int], np.ndarray],
) -> TrajectoryArrays:
    """Checked counts (points × SEQUENCES, or its first three) → the arrays; ``gather(f)``
    gives sequence f's values (points × joints) where every point has them."""
    _check_counts(counts[:, :3], len(names))

    def given(f: int) -> np.ndarray | None:
        return gather(f) if len(counts) and counts[0, f] else None

    return TrajectoryArrays(header, names, time, (given(0), given(1), given(2)))


def from_message(msg: Any) -> TrajectoryArrays:
    """A message object's fields (rclpy's or rosbags' JointTrajectory)."""
    names = list(msg.joint_names)
    points = list(msg.points)
    # effort is not read: the axis takes no effort from a trajectory
    seqs = [[np.asarray(getattr(p, name), dtype=float) for p in points] for name in SEQUENCES[:3]]
    counts = np.array([[len(s[k]) for s in seqs] for k in range(len(points))], dtype=np.int64)
    time = np.array(
        [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in points], dtype=float
    )
    h = msg.header
    return _arrays(
        Header(Time(int(h.stamp.sec), int(h.stamp.nanosec)), str(h.frame_id)),
        names,
        time,
        counts.reshape(len(points), len(seqs)),
        lambda f: np.array(seqs[f]),
    )


def _align(offset: int | np.ndarray, size: int) -> Any:
    return offset + (-offset % size)


def _point_layout(start: int, counts: list[int]) -> tuple[list[int], list[int], int, int]:
    """Where a point starting at ``start`` with these sequence ``counts`` has its counts, its
    sequences' first float64s and its time_from_start, and where it ends (body offsets)."""
    count_at, values_at, offset = [], [], start
    for count in counts:
        at = _align(offset, 4)
        first = _align(at + 4, 8) if count else at + 4
        count_at.append(at)
        values_at.append(first)
        offset = first + 8 * count
    time_at = _align(offset, 4)
    return count_at, values_at, time_at, time_at + 8


class _Reader:
    """Reads a CDR body (the bytes after the encapsulation header) from ``offset`` on."""

    def __init__(self, body: memoryview, order: str) -> None:
        self.body, self.offset = body, 0
        self._u32 = struct.Struct(order + "I").unpack_from
        self._time = struct.Struct(order + "iI").unpack_from

    def uint32(self) -> int:
        self.offset = _align(self.offset, 4)
        (value,) = self._u32(self.body, self.offset)
        self.offset += 4
        return int(value)

    def time(self) -> tuple[int, int]:
        self.offset = _align(self.offset, 4)
        sec, nanosec = self._time(self.body, self.offset)
        self.offset += 8
        return int(sec), int(nanosec)

    def string(self, field: str) -> str:
        size = self.uint32()
        raw = bytes(self.body[self.offset : self.offset + size])
        if size == 0 or len(raw) < size or raw[-1] != 0:
            raise LayoutError(f"{field}: not a CDR string (length {size})")
        self.offset += size
        try:
            return raw[:-1].decode()
        except UnicodeDecodeError:
            raise LayoutError(f"{field}: not UTF-8") from None

    def counts(self) -> list[int]:
        """One point's sequence counts, the reader left at its end."""
        counts = []
        for _ in SEQUENCES:
            count = self.uint32()
            counts.append(count)
            self.offset = (_align(self.offset, 8) if count else self.offset) + 8 * count
        self.offset = _align(self.offset, 4) + 8
        return counts


def _predicted(start: int, counts: list[int], n: int) -> tuple[np.ndarray, ...]:
    """(count offsets, values offsets, time offsets, ends) of ``n`` points from ``start``
    that all have ``counts``. A point's layout depends only on its start mod 8 (0 or 4), and
    only through the padding before its first non-empty sequence's float64s (4 bytes from one
    start, none from the other; after them every offset is 0 mod 8): its two sizes differ by 4
    or are equal, so one of the starts leads to itself, and the second point's start mod 8 is
    that of every later point."""
    layouts = {a: _point_layout(a, counts) for a in (0, 4)}
    size = {a: lay[3] - a for a, lay in layouts.items()}
    first = start % 8
    later = (first + size[first]) % 8
    phase = np.full(n, later)
    phase[:1] = first
    sizes = np.where(phase == 0, size[0], size[4])
    starts = start + np.concatenate(([0], np.cumsum(sizes)[:-1]))
    rel = {a: np.array([*lay[0], *lay[1], lay[2]]) - a for a, lay in layouts.items()}
    at = starts[:, None] + np.where(phase[:, None] == 0, rel[0], rel[4])
    return at[:, :4], at[:, 4:8], at[:, 8], starts + sizes


def from_cdr(data: bytes | bytearray | memoryview) -> TrajectoryArrays:
    """The fields of a serialized JointTrajectory; LayoutError naming what is wrong."""
    if len(data) < 8 or data[0] != 0 or data[1] not in (0, 1):
        raise LayoutError(
            f"not CDR: encapsulation {bytes(data[:4]).hex() or 'missing'} (expected "
            "00010000, little endian, or 00000000)"
        )
    order = "<" if data[1] == 1 else ">"
    body = memoryview(data)[4:]
    r = _Reader(body, order)
    try:
        sec, nanosec = r.time()
        frame_id = r.string("header.frame_id")
        names = [r.string(f"joint_names[{k}]") for k in range(r.uint32())]
        n = r.uint32()
        if n * 24 > len(body) - r.offset:  # a point takes 24 bytes at least
            raise LayoutError(f"points: {n} points do not fit the message's {len(data)} bytes")
        start = r.offset
        first = r.counts() if n else [0] * len(SEQUENCES)
        count_at, values_at, time_at, ends = _predicted(start, first, n)
        u32 = np.frombuffer(data, dtype=order + "u4", count=len(data) // 4)
        regular = n == 0 or (
            ends[-1] <= len(body)
            and np.array_equal(u32[(count_at + 4) // 4], np.broadcast_to(first, count_at.shape))
        )
        if regular:
            counts = np.broadcast_to(np.array(first, dtype=np.int64), (n, len(SEQUENCES)))
        else:  # walked: each point's counts read where the one before it ends
            r.offset = start
            walked = []
            starts = []
            for _ in range(n):
                starts.append(r.offset)
                walked.append(r.counts())
            if r.offset > len(body):
                raise LayoutError(f"the message ends early ({len(data)} bytes)")
            counts = np.array(walked, dtype=np.int64).reshape(n, len(SEQUENCES))
            layouts = [_point_layout(s, c) for s, c in zip(starts, walked)]
            values_at = np.array([lay[1] for lay in layouts], dtype=np.int64).reshape(n, 4)
            time_at = np.array([lay[2] for lay in layouts], dtype=np.int64)
    except struct.error:
        raise LayoutError(f"the message ends early ({len(data)} bytes)") from None
    if n and time_at[-1] + 8 > len(body):
        raise LayoutError(f"the message ends early ({len(data)} bytes)")
    i32 = np.frombuffer(data, dtype=order + "i4", count=len(data) // 4)
    time_sec = i32[(time_at + 4) // 4].astype(float)
    time_nsec = u32[(time_at + 8) // 4].astype(float)
    f64 = np.frombuffer(data, dtype=order + "f8", offset=4, count=(len(data) - 4) // 8)
    joints = np.arange(len(names))

    def gather(f: int) -> np.ndarray:
        return f64[(values_at[:, f] // 8)[:, None] + joints].astype(float)

    return _arrays(
        Header(Time(sec, nanosec), frame_id),
        names,
        time_sec + time_nsec * 1e-9,
        counts,
        gather,
    )


def trajectory_arrays(msg: Any) -> TrajectoryArrays:
    """A joint_trajectory as CDR bytes or as a message object."""
    return from_cdr(msg) if isinstance(msg, (bytes, bytearray, memoryview)) else from_message(msg)
