# SPDX-License-Identifier: Apache-2.0
"""Reading bags written by BagWriter or `ros2 bag record -s mcap` (mcap's reader, no rclpy).

- `bag_info(bag) -> BagInfo`: metadata.yaml checked against the MCAP summary.
- `read_messages(bag, topics=None, log_time_order=True) -> Iterator[BagMessage]`: serialized
  messages in log-time order, or the file's (deserialize with
  `rclpy.serialization.deserialize_message` or rosbags).
- `require_topic_types(bag, {topic: type})`: BagError naming a missing or mistyped topic.

`bag` is a bag directory or its .mcap file. A file that was not closed (kill -9, power loss) has
no summary: BagNeedsRepairError telling to run `ballscrew-bag repair`. Every chunk header is
checked against the summary's index and every chunk's CRC as it is read, so a damaged chunk is a
BagCorruptError (BagCrcMismatchError for a CRC) naming the file, never altered or silently
missing messages.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import McapReader, NonSeekingReader, make_reader
from mcap.stream_reader import CRCValidationError
from mcap.summary import Summary
from zstandard import ZstdError

from ballscrew_ros.yaml_io import short_text

from .errors import (
    BagCorruptError,
    BagCrcMismatchError,
    BagError,
    BagFormatError,
    BagNeedsRepairError,
    BagNotFoundError,
)
from .metadata import METADATA_FILE, BagMetadata, read_metadata
from .types import MESSAGE_ENCODING

MCAP_MAGIC = b"\x89MCAP0\r\n"
FOOTER_OPCODE = 0x02
FOOTER_RECORD_SIZE = 1 + 8 + 20
#: opcode, record length, message start and end time, uncompressed size of a chunk record
_CHUNK_HEAD = struct.Struct("<BQQQQ")
#: what mcap's reader raises on damaged bytes: its own errors, CRC mismatches (ValueError),
#: zstd/struct errors of garbage, unknown ids, and a huge allocation for a garbage length
CORRUPTION_ERRORS = (
    McapError,
    OSError,
    ValueError,
    EOFError,
    struct.error,
    ZstdError,
    KeyError,
    IndexError,
    MemoryError,
)


@dataclass(frozen=True)
class BagMessage:
    """One recorded message, still serialized."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass(frozen=True)
class BagInfo:
    """What `ros2 bag info` shows, plus the MCAP facts it rests on."""

    path: Path
    mcap_path: Path
    size_bytes: int
    metadata: BagMetadata
    chunk_count: int
    compression: tuple[str, ...]


def find_mcap(bag: str | os.PathLike[str]) -> Path:
    """The MCAP file of a bag directory (the one metadata.yaml names, else the only one)."""
    path = Path(bag)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagNotFoundError(f"bag {path} does not exist")
    if (path / METADATA_FILE).exists():
        name = read_metadata(path).file_name
        file = path / name
        if file.parent != path:  # "../other/x.mcap", an absolute path: another bag's file
            raise BagNeedsRepairError(
                f"bag {path}: metadata.yaml names {name!r}, not a file in the bag "
                f"directory; run `ballscrew-bag repair {path}`"
            )
        if not file.is_file():
            raise BagNotFoundError(f"bag {path}: metadata.yaml names {name!r}, which is missing")
        return file
    files = sorted(path.glob("*.mcap"))
    if len(files) != 1:
        kind = BagError if files else BagNotFoundError
        raise kind(f"bag {path} has {len(files)} .mcap files; expected exactly one")
    return files[0]


def check_complete(mcap_path: Path) -> None:
    """BagError unless the file starts and ends like a finished MCAP file."""
    try:
        size = mcap_path.stat().st_size
        with open(mcap_path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
            if size >= 2 * len(MCAP_MAGIC) + FOOTER_RECORD_SIZE:
                f.seek(size - len(MCAP_MAGIC) - FOOTER_RECORD_SIZE)
                tail = f.read()
            else:
                tail = b""
    except OSError as exc:
        raise BagError(f"cannot read {mcap_path}: {exc.strerror or exc}") from None
    if head != MCAP_MAGIC:
        raise BagFormatError(f"{mcap_path} is not an MCAP file (bad magic)")
    if not tail or tail[-len(MCAP_MAGIC) :] != MCAP_MAGIC or tail[0] != FOOTER_OPCODE:
        raise BagNeedsRepairError(
            f"{mcap_path} is cut off ({size} bytes, no summary: it was "
            f"not closed); run `ballscrew-bag repair {mcap_path.parent}`"
        )


def read_summary(mcap_path: Path) -> Summary:
    """The MCAP summary of a complete file; BagError if missing, unreadable or not ros2/cdr."""
    check_complete(mcap_path)
    try:
        with open(mcap_path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            header = reader.get_header()
            summary = reader.get_summary()
    except CORRUPTION_ERRORS as exc:
        raise _corrupt(mcap_path, exc) from None
    if header.profile != "ros2":
        raise BagFormatError(f"{mcap_path}: MCAP profile is {header.profile!r}, not 'ros2'")
    if summary is None or summary.statistics is None:
        raise BagNeedsRepairError(
            f"{mcap_path} has no summary statistics; run `ballscrew-bag repair`"
        )
    for channel in summary.channels.values():
        if channel.message_encoding != MESSAGE_ENCODING:
            raise BagFormatError(
                f"{mcap_path}: topic {channel.topic!r} has message encoding "
                f"{channel.message_encoding!r}, not 'cdr'"
            )
    return summary


def bag_info(bag: str | os.PathLike[str]) -> BagInfo:
    """metadata.yaml plus the MCAP summary; BagError if they disagree (counts, types). The
    first and last log time are the summary's, whatever metadata.yaml says (_disagreement)."""
    path = bag_directory(bag)
    meta = read_metadata(path)
    mcap_path = find_mcap(path)
    summary = read_summary(mcap_path)
    disagreement = _disagreement(meta, summary)
    if disagreement is not None:
        said, found = disagreement
        raise BagNeedsRepairError(
            f"bag {path}: metadata.yaml ({said}) disagrees with {mcap_path.name} ({found}); "
            f"run `ballscrew-bag repair {path}`"
        )
    return BagInfo(
        path=path,
        mcap_path=mcap_path,
        size_bytes=mcap_path.stat().st_size + (path / METADATA_FILE).stat().st_size,
        metadata=_summary_times(meta, summary),
        chunk_count=len(summary.chunk_indexes),
        compression=tuple(sorted({c.compression or "none" for c in summary.chunk_indexes})),
    )


def _summary_times(meta: BagMetadata, summary: Summary) -> BagMetadata:
    """``meta`` with the first and last log time of the MCAP summary's statistics."""
    stats = summary.statistics
    assert stats is not None
    if not stats.message_count:
        return meta
    return replace(meta, start_ns=stats.message_start_time, end_ns=stats.message_end_time)


def _disagreement(meta: BagMetadata, summary: Summary) -> tuple[str, str] | None:
    """(what metadata.yaml says, what the MCAP summary says) of the first thing they disagree
    on: the message counts, a topic's, a topic's type. Not the times: rosbag2 itself writes a
    starting_time + duration short of the last message when a message older than the first
    is written after it (SequentialWriter lowers the start but keeps the duration), so the
    bag's times are taken from the summary (bag_info)."""
    stats = summary.statistics
    assert stats is not None
    counts = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    listed = {t.name: t.message_count for t in meta.topics if t.message_count}
    if stats.message_count != meta.message_count:
        return f"{meta.message_count} messages", str(stats.message_count)
    for topic in sorted(counts.keys() | listed.keys()):
        if counts.get(topic, 0) != listed.get(topic, 0):
            return f"{listed.get(topic, 0)} messages on {topic}", str(counts.get(topic, 0))
    recorded = _schema_names(summary)
    for t in meta.topics:
        if recorded.get(t.name, t.type) != t.type:
            return f"{t.name} is {t.type}", recorded[t.name]
    return None


def bag_directory(bag: str | os.PathLike[str]) -> Path:
    """The bag directory of `bag`: itself, or the folder of an .mcap file that holds the
    metadata.yaml naming it; BagError saying what is expected otherwise."""
    path = Path(bag)
    if path.is_dir():
        return path
    if not path.exists():
        raise BagNotFoundError(
            f"{path} does not exist (expected a bag directory: the folder "
            "holding metadata.yaml and the .mcap file)"
        )
    if (path.parent / METADATA_FILE).is_file() and read_metadata(
        path.parent
    ).file_name == path.name:
        return path.parent
    raise BagNeedsRepairError(
        f"{path} is a file without a bag directory (no {METADATA_FILE} "
        "next to it names it); expected a bag directory, or run "
        f"`ballscrew-bag repair {path} -o OUT` to make one"
    )


def topic_types(bag: str | os.PathLike[str]) -> dict[str, str]:
    """{topic: 'pkg/msg/Type'} of a complete bag file."""
    return _schema_names(read_summary(find_mcap(bag)))


def _schema_names(summary: Summary) -> dict[str, str]:
    return {
        c.topic: summary.schemas[c.schema_id].name
        for c in summary.channels.values()
        if c.schema_id in summary.schemas
    }


def require_topic_types(bag: str | os.PathLike[str], expected: Mapping[str, str]) -> None:
    """BagError naming the first topic that is missing or has another type than expected."""
    found = topic_types(bag)
    for topic, msgtype in expected.items():
        if topic not in found:
            raise BagError(f"bag {bag} has no topic {topic!r} (it has {sorted(found)})")
        if found[topic] != msgtype:
            raise BagError(
                f"bag {bag}: topic {topic!r} has type {found[topic]}, expected {msgtype}"
            )


def read_messages(
    bag: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
    log_time_order: bool = True,
) -> Iterator[BagMessage]:
    """Messages of a complete bag in log-time order (only `topics` if given), or with
    ``log_time_order=False`` in the order of the file (a stable sort by log time then gives
    the log-time order: mcap breaks ties by position), read as a stream, a chunk at a time:
    mcap's seeking reader orders them with a heap of Python comparisons (about 40 % of its
    reading time), and in the file's order it would queue every message of the file before
    the first (the whole bag in memory)."""
    mcap_path = find_mcap(bag)
    summary = read_summary(mcap_path)
    wanted = None if topics is None else set(topics)  # mcap looks up every message's topic
    try:
        with open(mcap_path, "rb") as f:
            reader: McapReader
            if log_time_order:
                reader = make_reader(f, validate_crcs=True)  # reads the magic here
                _check_chunk_headers(f, summary, mcap_path)
            else:
                _check_chunk_headers(f, summary, mcap_path)
                f.seek(0)  # the stream is read from the magic on (CRCs checked)
                reader = NonSeekingReader(f, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(
                topics=wanted, log_time_order=log_time_order
            ):
                yield BagMessage(
                    channel.topic,
                    schema.name if schema else "",
                    message.data,
                    message.log_time,
                    message.publish_time,
                )
    except CORRUPTION_ERRORS as exc:
        raise _corrupt(mcap_path, exc) from None


def verify(bag: str | os.PathLike[str]) -> None:
    """BagError unless every chunk of the bag reads back with a valid CRC and the messages add
    up to the summary's count (reads the whole file; `ballscrew-bag info` checks with it)."""
    mcap_path = find_mcap(bag)
    expected = read_summary(mcap_path).statistics
    count = sum(1 for _ in read_messages(bag))
    if expected is not None and count != expected.message_count:
        raise BagCorruptError(
            f"{mcap_path} is corrupt ({count} messages read, the summary "
            f"says {expected.message_count}); `ballscrew-bag repair` keeps "
            "what is intact"
        )


def _check_chunk_headers(f: BinaryIO, summary: Summary, mcap_path: Path) -> None:
    """BagError unless every chunk record starts as the summary's index says. The CRC check
    cannot see a damaged chunk header: zeros there read as an empty chunk without a CRC."""
    for index in summary.chunk_indexes:
        f.seek(index.chunk_start_offset)
        head = f.read(_CHUNK_HEAD.size)
        fields = _CHUNK_HEAD.unpack(head) if len(head) == _CHUNK_HEAD.size else None
        if fields != (
            Opcode.CHUNK,
            index.chunk_length - 9,
            index.message_start_time,
            index.message_end_time,
            index.uncompressed_size,
        ):
            raise BagCorruptError(
                f"{mcap_path} is corrupt (the chunk at byte "
                f"{index.chunk_start_offset} does not match its index); "
                "`ballscrew-bag repair` keeps what is intact"
            )


def _corrupt(mcap_path: Path, exc: Exception) -> BagCorruptError:
    """The error for damaged bytes in a bag file: a CRC mismatch when mcap's check caught it."""
    kind = BagCrcMismatchError if isinstance(exc, CRCValidationError) else BagCorruptError
    return kind(
        f"{mcap_path} is corrupt ({type(exc).__name__}: {short_text(exc)}); "
        "`ballscrew-bag repair` keeps what is intact"
    )
