# SPDX-License-Identifier: Apache-2.0
"""Rebuild a valid bag from a cut-off MCAP file or a bag directory without metadata.yaml.

A recording killed with SIGKILL (or cut by power loss or a full disk) ends in the middle of a
record and has no summary; a damaged disk page leaves a stretch of garbage in the middle.
`salvage` walks the data section record by record and keeps every intact one: schemas,
channels, chunks whose zstd data decompresses and whose CRC matches, loose messages, and the
`custom_data` metadata record. At a damaged record it goes on at the next intact chunk (the
skipped byte ranges are reported); it stops at DataEnd or at a tail with no intact chunk left.
`repair` writes what was kept through BagWriter, so the result has the summary, chunk and
message indexes, statistics, the `rosbag2` record and metadata.yaml of a bag that was closed
normally; a missing or malformed metadata.yaml is rebuilt. Schemas, type hashes and QoS
strings are copied as recorded (from the summary too, when the chunk holding them is lost).
A repair that keeps no message is an error and writes nothing.

In place (the default) the cut-off file is kept next to the new one as `<file>.orig`.

A file whose writer is still alive (a recording in progress holds an advisory lock on it,
writer.py) is refused: repairing it would split the recording between the new file and the
`.orig`. The scan maps the file but gives back the pages it has passed (MADV_DONTNEED), so a
repair's memory stays bounded by a window, not the file's size.
"""

from __future__ import annotations

import contextlib
import fcntl
import itertools
import mmap
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from .errors import (
    BagError,
    BagExistsError,
    BagFormatError,
    BagLockedError,
    BagUnrecoverableError,
)
from .metadata import METADATA_FILE, read_metadata
from .qos import DEFAULT_QOS, TopicQos, parse_offered_qos
from .reader import MCAP_MAGIC, find_mcap
from .types import SCHEMA_ENCODING, MessageType, message_type
from .writer import CUSTOM_DATA_RECORD, BagWriter, refuse_existing

#: the records a repair keeps, but Message: its read() needs the record's length
_RECORD_TYPES: dict[int, type[Schema | Channel | Chunk | Metadata]] = {
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.CHUNK: Chunk,
    Opcode.METADATA: Metadata,
}
#: every opcode MCAP defines; any other byte where a record should start is damage
_KNOWN_OPCODES = frozenset(int(op) for op in Opcode)
_CHUNK_COMPRESSIONS = ("", "zstd", "lz4")
_CHUNK_FIXED = 8 + 8 + 8 + 4  # start/end time, uncompressed size and CRC before the strings
#: bytes of the mapped file the scan keeps resident behind its position: the pages before
#: are given back, so a repair's memory does not grow with the file
_WINDOW = 64 << 20


@dataclass(frozen=True)
class Salvage:
    """What a scan of an MCAP file kept."""

    records: list[Schema | Channel | Message | Metadata]
    good_bytes: int  # the file up to the end of the last complete record
    file_bytes: int
    complete: bool  # reached DataEnd (the file was closed)
    damaged: tuple[tuple[int, int], ...] = ()  # [start, end) byte ranges skipped


@dataclass(frozen=True)
class RepairReport:
    """The outcome of a repair, for the CLI to print."""

    source: Path
    output: Path
    message_count: int
    topic_count: int
    dropped_bytes: int  # a cut-off tail
    backup: Path | None
    damaged: tuple[tuple[int, int], ...] = ()  # [start, end) byte ranges skipped as damaged
    expected_messages: int | None = None  # what the file's summary or metadata.yaml counted

    @property
    def damaged_bytes(self) -> int:
        return sum(end - start for start, end in self.damaged)


def salvage(mcap_path: Path) -> Salvage:
    """Every intact record of the data section, skipping damaged stretches (in memory: for
    inspection; `repair` streams instead)."""
    scan = _Scan(mcap_path)
    records = list(scan.records())
    return Salvage(records, scan.good_bytes, scan.file_bytes, scan.complete, tuple(scan.damaged))


class _Scan:
    """One pass over an MCAP file; `good_bytes`, `complete` and `damaged` are final once
    records() ends.

    A record is kept when its length fits in the file, it parses, and (a chunk) its data
    decompresses to a matching CRC. Anything else is damage: the scan looks for the next
    record that is an intact chunk and goes on from there, so a zeroed page costs the chunk
    it hit, not the rest of the file. Lengths are checked against the file size before
    anything is read, so a garbage length never allocates.
    """

    def __init__(self, mcap_path: Path) -> None:
        self.path = mcap_path
        self.good_bytes = 0
        self.file_bytes = 0
        self.complete = False
        self.damaged: list[tuple[int, int]] = []
        self._released = 0  # the mapped pages before this offset were given back

    @property
    def tail_bytes(self) -> int:
        """The cut-off or damaged tail dropped (not the summary after DataEnd: it is rebuilt)."""
        return 0 if self.complete else self.file_bytes - self.good_bytes

    def records(self) -> Iterator[Schema | Channel | Message | Metadata]:
        try:
            with open(self.path, "rb") as f:
                self.file_bytes = os.fstat(f.fileno()).st_size
                if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                    raise BagFormatError(f"{self.path} is not an MCAP file (bad magic)")
                self.good_bytes = len(MCAP_MAGIC)
                if self.file_bytes == len(MCAP_MAGIC):
                    return
                with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
                    yield from self._scan(data)
        except OSError as exc:
            raise BagError(f"cannot read {self.path}: {exc.strerror or exc}") from None

    def _scan(self, data: mmap.mmap) -> Iterator[Schema | Channel | Message | Metadata]:
        pos = len(MCAP_MAGIC)
        while pos < self.file_bytes:
            self._release(data, pos)
            parsed = _record_at(data, pos, self.file_bytes)
            if parsed is None:
                resume = self._next_chunk(data, pos + 1)
                if resume is None:  # a cut-off or damaged tail: dropped_bytes reports it
                    return
                self.damaged.append((pos, resume))
                pos = resume
                continue
            opcode, end, parts = parsed
            if opcode == Opcode.DATA_END:
                self.good_bytes, self.complete = end, True
                return
            yield from parts
            pos = self.good_bytes = end

    def _release(self, data: mmap.mmap, pos: int) -> None:
        """Give back the mapped pages more than _WINDOW behind ``pos`` (read-only pages of a
        file: dropped from memory, read again from the file should anything touch them)."""
        upto = (pos - _WINDOW) // mmap.PAGESIZE * mmap.PAGESIZE
        if upto > self._released:
            data.madvise(mmap.MADV_DONTNEED, self._released, upto - self._released)
            self._released = upto

    def _next_chunk(self, data: mmap.mmap, start: int) -> int | None:
        """The offset of the next intact chunk record at or after `start`, else None; the
        search goes window by window, giving the pages behind it back."""
        opcode = bytes([Opcode.CHUNK])
        pos = start
        while pos < self.file_bytes:
            self._release(data, pos)
            end = min(pos + _WINDOW, self.file_bytes)
            hit = data.find(opcode, pos, end)
            if hit == -1:
                pos = end
            elif _record_at(data, hit, self.file_bytes) is not None:
                return hit
            else:
                pos = hit + 1
        return None


def _record_at(
    data: mmap.mmap, pos: int, size: int
) -> tuple[int, int, list[Schema | Channel | Message | Metadata]] | None:
    """(opcode, end offset, records kept) of an intact record at `pos`, else None."""
    if pos + 9 > size:
        return None
    opcode, length = data[pos], int.from_bytes(data[pos + 1 : pos + 9], "little")
    end = pos + 9 + length
    if opcode not in _KNOWN_OPCODES or end > size:
        return None
    record_type = _RECORD_TYPES.get(opcode)
    if record_type is None and opcode != Opcode.MESSAGE:  # header, message index, ...: dropped
        return opcode, end, []
    if opcode == Opcode.CHUNK and not _chunk_shape(data, pos + 9, length):
        return None
    try:
        stream = ReadDataStream(BytesIO(data[pos + 9 : end]))
        # a message outside a chunk (an unchunked file): read as mcap's stream reader does
        record = Message.read(stream, length) if record_type is None else record_type.read(stream)
        parts = breakup_chunk(record, validate_crc=True) if opcode == Opcode.CHUNK else [record]
    except Exception:  # garbage raises struct, zstd, CRC, unicode or key errors alike
        return None
    return opcode, end, [r for r in parts if isinstance(r, (Schema, Channel, Message, Metadata))]


def _chunk_shape(data: mmap.mmap, body: int, length: int) -> bool:
    """Cheap test that a chunk's fields add up to its length (before decompressing it)."""
    if length < _CHUNK_FIXED + 4 + 8:
        return False
    at = body + _CHUNK_FIXED
    name_len = int.from_bytes(data[at : at + 4], "little")
    if name_len > 4:
        return False
    name = data[at + 4 : at + 4 + name_len]
    at += 4 + name_len
    records_len = int.from_bytes(data[at : at + 8], "little")
    return (
        name.decode("ascii", "replace") in _CHUNK_COMPRESSIONS
        and at + 8 + records_len == body + length
    )


def _summary_topics(mcap_path: Path) -> tuple[list[Schema | Channel], int | None]:
    """Schemas and channels of the file's summary (they also survive a lost first chunk) and
    its message count; nothing when the file has no readable summary."""
    try:
        with open(mcap_path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # a cut-off or damaged file: the scan alone decides
        return [], None
    if summary is None:
        return [], None
    count = summary.statistics.message_count if summary.statistics is not None else None
    return [*summary.schemas.values(), *summary.channels.values()], count


def repair(
    bag: str | os.PathLike[str], output: str | os.PathLike[str] | None = None
) -> RepairReport:
    """Rebuild `bag` (a directory, or an .mcap file with `output`) into `output` or in place.

    BagUnrecoverableError, with nothing written and the source untouched, when not one message
    survives.
    """
    source = Path(bag)
    if output is None and not source.is_dir():
        raise BagError(f"repairing a single file needs an output bag: -o OUT ({source})")
    mcap_path = _source_mcap(source)
    with _writer_gone(mcap_path):
        return _repair(source, mcap_path, output)


@contextlib.contextmanager
def _writer_gone(mcap_path: Path) -> Iterator[None]:
    """Hold the file's advisory lock for the repair; BagLockedError when its writer holds it
    (the recording is in progress)."""
    try:
        fd = os.open(mcap_path, os.O_RDONLY)
    except OSError as exc:
        raise BagError(f"cannot read {mcap_path}: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BagLockedError(
                f"{mcap_path} is still being recorded (its writer holds the "
                "file's lock); stop the recording first: a finished recording "
                "needs no repair"
            ) from None
        except OSError:
            pass  # a file system without flock (some network mounts): nothing to check
        yield
    finally:
        os.close(fd)


def _repair(source: Path, mcap_path: Path, output: str | os.PathLike[str] | None) -> RepairReport:
    known, expected = _summary_topics(mcap_path)
    if expected is None and source.is_dir():
        expected = _recorded_count(source)
    scan = _Scan(mcap_path)
    if output is not None:
        out = Path(output)
        count, topics = _rewrite(scan.records(), known, out, file_name=None)
        _refuse_empty(count, mcap_path, scan, expected, out)
        return RepairReport(
            mcap_path, out, count, topics, scan.tail_bytes, None, tuple(scan.damaged), expected
        )
    backup = mcap_path.with_name(mcap_path.name + ".orig")
    if os.path.lexists(backup):
        raise BagExistsError(
            f"{backup} exists from an earlier repair; remove it or repair with -o OUT"
        )
    if os.path.isdir(source / METADATA_FILE):  # checked before anything is moved
        raise BagError(
            f"{source / METADATA_FILE} is a directory; move it away to repair in "
            "place, or repair with -o OUT"
        )
    staging = source / ".repair"
    shutil.rmtree(staging, ignore_errors=True)  # left by an interrupted repair of ours
    count, topics = _rewrite(scan.records(), known, staging, file_name=mcap_path.name)
    _refuse_empty(count, mcap_path, scan, expected, staging)
    os.replace(mcap_path, backup)
    os.replace(staging / mcap_path.name, mcap_path)
    os.replace(staging / METADATA_FILE, source / METADATA_FILE)
    staging.rmdir()
    return RepairReport(
        backup, source, count, topics, scan.tail_bytes, backup, tuple(scan.damaged), expected
    )


def _refuse_empty(
    count: int, mcap_path: Path, scan: _Scan, expected: int | None, written: Path
) -> None:
    """BagUnrecoverableError (and the new bag removed) when the repair kept no message."""
    if count:
        return
    shutil.rmtree(written, ignore_errors=True)  # made by this repair: BagWriter refuses old paths
    damaged = sum(end - start for start, end in scan.damaged)
    lost = scan.tail_bytes + damaged
    of = f" of the {expected} recorded" if expected else ""
    raise BagUnrecoverableError(
        f"{mcap_path}: no message{of} could be recovered ({lost} of "
        f"{scan.file_bytes} bytes are damaged or cut off); nothing was "
        "written"
    )


def _recorded_count(bag_dir: Path) -> int | None:
    """The message count metadata.yaml states, if it is readable."""
    try:
        return read_metadata(bag_dir).message_count
    except BagError:
        return None


def _source_mcap(source: Path) -> Path:
    """The .mcap file to repair: the one metadata.yaml names, else the only one (metadata.yaml
    may be missing or damaged: rebuilding it is what repair is for)."""
    if source.is_dir():
        try:
            return find_mcap(source)
        except BagError:
            files = sorted(source.glob("*.mcap"))
            if len(files) != 1:
                raise BagError(
                    f"bag {source} has no readable metadata.yaml and {len(files)} "
                    ".mcap files; expected exactly one"
                ) from None
            return files[0]
    return find_mcap(source)


def _rewrite(
    records: Iterator[Schema | Channel | Message | Metadata],
    known: list[Schema | Channel],
    out: Path,
    file_name: str | None,
) -> tuple[int, int]:
    """Write the records through BagWriter; the leading custom_data records become its own.
    `known` (the summary's schemas and channels) are registered first, so messages whose
    channel record was in a damaged chunk are kept too."""
    custom: dict[str, str] = {}
    first = None
    for record in records:
        if not isinstance(record, Metadata):
            first = record
            break
        if record.name == CUSTOM_DATA_RECORD:
            custom.update(record.metadata)
    schemas: dict[int, Schema] = {}
    topics: dict[int, str] = {}
    refuse_existing(out)  # before anything is made: what a failure below removes is ours
    try:
        with BagWriter(out, flush_period=3600.0, custom_data=custom, file_name=file_name) as w:
            for record in itertools.chain(known, [first] if first is not None else [], records):
                if isinstance(record, Schema):
                    schemas.setdefault(record.id, record)
                elif isinstance(record, Channel) and record.id not in topics:
                    if record.schema_id not in schemas:
                        continue  # its schema was in a lost chunk: its messages cannot be typed
                    definition = _definition(record, schemas[record.schema_id])
                    w.add_topic(
                        record.topic, definition.name, qos=_qos(record), definition=definition
                    )
                    topics[record.id] = record.topic
                elif isinstance(record, Message) and record.channel_id in topics:
                    w.write(
                        topics[record.channel_id], record.data, record.log_time, record.publish_time
                    )
            count = w.message_count
    except BaseException:  # a topic refused, a write failed, Ctrl-C: no half-written bag left
        shutil.rmtree(out, ignore_errors=True)
        raise
    return count, len(topics)


def _qos(channel: Channel) -> list[TopicQos]:
    text = channel.metadata.get("offered_qos_profiles", "")
    return parse_offered_qos(text) or [DEFAULT_QOS]


def _definition(channel: Channel, schema: Schema) -> MessageType:
    if schema.encoding != SCHEMA_ENCODING:
        raise BagError(
            f"topic {channel.topic!r}: schema encoding {schema.encoding!r} is not "
            f"supported (only {SCHEMA_ENCODING})"
        )
    type_hash = channel.metadata.get("topic_type_hash") or _store_hash(schema.name)
    return MessageType(schema.name, schema.data.decode(), type_hash)


def _store_hash(name: str) -> str:
    """The type store's hash of a type whose channel recorded none (a writer before Iron); none
    for a type the store does not know (a driver's own message): its schema is copied as
    recorded all the same."""
    try:
        return message_type(name).type_hash
    except BagError:
        return ""
