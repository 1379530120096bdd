"""Rebuild a valid bag from a cut-off MCAP file or a bag directory without metadata.yaml.

A recording killed with SIGKILL (or cut by power loss or a full disk) ends in the middle of a
record and has no summary. `salvage` walks the data section record by record and keeps every
complete one: schemas, channels, chunks whose zstd data decompresses and whose CRC matches,
loose messages, and the `custom_data` metadata record; it stops at the first incomplete or
damaged record (the tail) or at DataEnd. `repair` writes what was kept through BagWriter, so
the result has the summary, chunk and message indexes, statistics, the `rosbag2` record and
metadata.yaml of a bag that was closed normally. Schemas, type hashes and QoS strings are
copied as recorded.

In place (the default) the cut-off file is kept next to the new one as `<file>.orig`.
"""

from __future__ import annotations

import itertools
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from .errors import BagError
from .metadata import METADATA_FILE
from .qos import DEFAULT_QOS, TopicQos, parse_offered_qos
from .reader import MCAP_MAGIC, find_mcap
from .types import SCHEMA_ENCODING, MessageType, message_type
from .writer import CUSTOM_DATA_RECORD, BagWriter

_RECORD_TYPES = {
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.CHUNK: Chunk,
    Opcode.METADATA: Metadata,
}
MAX_RECORD_BYTES = 1 << 32  # a longer length field is garbage, not a record


@dataclass(frozen=True)
class Salvage:
    """What a scan of an MCAP file kept."""

    records: list[Schema | Channel | Message | Metadata]
    good_bytes: int  # the file up to the end of the last complete record
    file_bytes: int
    complete: bool  # reached DataEnd (the file was closed)


@dataclass(frozen=True)
class RepairReport:
    """The outcome of a repair, for the CLI to print."""

    source: Path
    output: Path
    message_count: int
    topic_count: int
    dropped_bytes: int
    backup: Path | None


def salvage(mcap_path: Path) -> Salvage:
    """Every complete record of the data section, up to a cut-off or damaged tail (in memory:
    for inspection; `repair` streams instead)."""
    scan = _Scan(mcap_path)
    records = list(scan.records())
    return Salvage(records, scan.good_bytes, scan.file_bytes, scan.complete)


class _Scan:
    """One pass over an MCAP file; `good_bytes` and `complete` are final once records() ends."""

    def __init__(self, mcap_path: Path) -> None:
        self.path = mcap_path
        self.good_bytes = 0
        self.file_bytes = 0
        self.complete = False

    def records(self) -> Iterator[Schema | Channel | Message | Metadata]:
        try:
            self.file_bytes = self.path.stat().st_size
            with open(self.path, "rb") as f:
                if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                    raise BagError(f"{self.path} is not an MCAP file (bad magic)")
                self.good_bytes = f.tell()
                yield from self._scan(f)
        except OSError as exc:
            raise BagError(f"cannot read {self.path}: {exc.strerror or exc}") from None

    def _scan(self, f: BinaryIO) -> Iterator[Schema | Channel | Message | Metadata]:
        for opcode, body in _raw_records(f):
            if opcode == Opcode.DATA_END:
                self.good_bytes, self.complete = f.tell(), True
                return
            record_type = _RECORD_TYPES.get(opcode)
            if record_type is not None:
                try:
                    record = record_type.read(ReadDataStream(BytesIO(body)))
                    is_chunk = opcode == Opcode.CHUNK
                    parts = breakup_chunk(record, validate_crc=True) if is_chunk else [record]
                except Exception:  # garbage raises struct, zstd, CRC or unicode errors alike
                    return  # a damaged tail (e.g. zeros after a power loss)
                yield from parts
            self.good_bytes = f.tell()


def _raw_records(f: BinaryIO) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of each whole record; stops at a cut-off one."""
    while True:
        head = f.read(9)
        if len(head) < 9:
            return
        opcode, length = head[0], int.from_bytes(head[1:], "little")
        if length > MAX_RECORD_BYTES:
            return
        body = f.read(length)
        if len(body) < length:
            return
        yield opcode, body


def repair(bag: str | os.PathLike[str],
           output: str | os.PathLike[str] | None = None) -> RepairReport:
    """Rebuild `bag` (a directory, or an .mcap file with `output`) into `output` or in place."""
    source = Path(bag)
    if output is None and not source.is_dir():
        raise BagError(f"repairing a single file needs an output bag: -o OUT ({source})")
    mcap_path = _source_mcap(source)
    scan = _Scan(mcap_path)
    if output is not None:
        out = Path(output)
        count, topics = _rewrite(scan.records(), out, file_name=None)
        dropped = scan.file_bytes - scan.good_bytes
        return RepairReport(mcap_path, out, count, topics, dropped, None)
    backup = mcap_path.with_name(mcap_path.name + ".orig")
    if os.path.lexists(backup):
        raise BagError(f"{backup} exists from an earlier repair; remove it or repair with -o OUT")
    staging = source / ".repair"
    shutil.rmtree(staging, ignore_errors=True)  # left by an interrupted repair of ours
    count, topics = _rewrite(scan.records(), staging, file_name=mcap_path.name)
    os.replace(mcap_path, backup)
    os.replace(staging / mcap_path.name, mcap_path)
    os.replace(staging / METADATA_FILE, source / METADATA_FILE)
    staging.rmdir()
    dropped = scan.file_bytes - scan.good_bytes
    return RepairReport(backup, source, count, topics, dropped, backup)


def _source_mcap(source: Path) -> Path:
    if source.is_dir() and not (source / METADATA_FILE).exists():
        files = sorted(source.glob("*.mcap"))
        if len(files) != 1:
            raise BagError(f"bag {source} has no metadata.yaml and {len(files)} .mcap files; "
                           "expected exactly one")
        return files[0]
    return find_mcap(source)


def _rewrite(records: Iterator[Schema | Channel | Message | Metadata], out: Path,
             file_name: str | None) -> tuple[int, int]:
    """Write the records through BagWriter; the leading custom_data records become its own."""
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
    with BagWriter(out, flush_period=3600.0, custom_data=custom, file_name=file_name) as writer:
        for record in itertools.chain([first] if first is not None else [], records):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.id not in topics:
                definition = _definition(record, schemas.get(record.schema_id))
                writer.add_topic(record.topic, definition.name, qos=_qos(record),
                                 definition=definition)
                topics[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in topics:
                writer.write(topics[record.channel_id], record.data, record.log_time,
                             record.publish_time)
        count = writer.message_count
    return count, len(topics)


def _qos(channel: Channel) -> list[TopicQos]:
    text = channel.metadata.get("offered_qos_profiles", "")
    return parse_offered_qos(text) or [DEFAULT_QOS]


def _definition(channel: Channel, schema: Schema | None) -> MessageType:
    if schema is None:
        raise BagError(f"topic {channel.topic!r}: its schema (id {channel.schema_id}) is missing")
    if schema.encoding != SCHEMA_ENCODING:
        raise BagError(f"topic {channel.topic!r}: schema encoding {schema.encoding!r} is not "
                       f"supported (only {SCHEMA_ENCODING})")
    type_hash = channel.metadata.get("topic_type_hash") or message_type(schema.name).type_hash
    return MessageType(schema.name, schema.data.decode(), type_hash)
