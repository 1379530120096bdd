# SPDX-License-Identifier: Apache-2.0
"""BagWriter: writes a rosbag2 bag directory (metadata.yaml version 9 + one MCAP file).

The file is what `ros2 bag record -s mcap` writes: profile `ros2`, message encoding `cdr`,
`ros2msg` schemas with every nested definition, channel metadata `offered_qos_profiles` and
`topic_type_hash` (RIHS01), zstd chunks of at most `chunk_size` (1 MiB) uncompressed bytes,
message indexes, statistics, summary, and at close the `rosbag2` metadata record with the
serialized metadata. `custom_data` goes into metadata.yaml and, at open, into an MCAP Metadata
record named `custom_data`, so it survives a crash.

API (all times are integer nanoseconds; the writer imports no rclpy)::

    from ballscrew_ros.bag import BagWriter, BagError, TopicQos

    with BagWriter(path, flush_period=1.0, custom_data={"params": "..."}) as bag:   # opens
        bag.add_topic("/axis/imu", "sensor_msgs/msg/Imu")            # qos=(TopicQos(),)
        bag.write("/axis/imu", rclpy.serialization.serialize_message(msg), log_time_ns)
    # leaving the block closes: summary + metadata.yaml

- `BagWriter(path, *, flush_period=1.0, chunk_size=1 MiB, custom_data=None, file_name=None)`:
  nothing touches the disk until `open()`; the file is `<dir name>_0.mcap` unless named.
- `open() -> BagWriter`: creates the directory `path` and `<name>_0.mcap`, writes the header and
  the custom_data record, fsyncs. BagError at once if `path` exists (never overwrites), the
  parent is read-only or missing, or the disk is full.
- `add_topic(topic, msgtype, qos=(DEFAULT_QOS,), definition=None)`: registers a topic
  (definition and hash from `types.message_type(msgtype)` unless given). Adding the same topic
  again with the same type is a no-op; with another type a BagError.
- `write(topic, data, log_time_ns, publish_time_ns=None)`: appends one CDR-serialized message
  (bytes from `rclpy.serialization.serialize_message`); publish time defaults to log time.
  BagError for an unknown topic, a non-bytes payload, a negative time, or a failed write.
- `flush()`: closes the open chunk, writes it and fsyncs now.
- `close()`: flushes, writes the summary and metadata.yaml (atomically). Idempotent.
- `message_count`, `failure` (the BagError that stopped the writer, or None), `metadata()`
  (what metadata.yaml says so far), `path`, `mcap_path`.

Flush semantics: a background thread flushes every `flush_period` seconds when messages are
pending: the open chunk is closed, written with its message indexes, and the file fsync'ed
(fsync runs outside the lock, so `write()` does not wait for the disk). Full chunks are written
by `write()` itself as they fill. A SIGKILL or power loss therefore loses at most about one
flush period; `ballscrew-bag repair` rebuilds summary and metadata.yaml from what is on disk.

Threading: every public method takes one lock, so the writer may be used from any one thread
(the simulation thread) while its flusher runs; calls from several threads are serialized.

Errors: after a failed write (disk full, I/O error) the file is cut back to the end of the last
complete chunk, so everything flushed before stays readable after `repair`; the writer is then
failed: `write()` raises the same BagWriteError (BagWriteDiskFullError for a full disk) at once,
`close()` writes nothing more and raises it only if it was not raised before. A failure in the
flusher thread is raised by the next call. The error types are in errors.py.

Memory: a recording holds, besides the open chunk, only what the summary at close needs: one
encoded chunk index record per chunk (147 B with 7 channels; `PackedChunkIndexes` replaces the
~1 KB of objects mcap's Writer keeps per chunk, issue 16 D13), about 1 MB per hour of the node's
recording. `ballscrew-bench bag --memory-minutes 15` prints the slope.

Why mcap's Writer: `ballscrew-bench bag` (100k Imu messages of 324 bytes, a
2-core machine under load) gave BagWriter 80k msg/s, bare mcap Writer 105k, rosbags' rosbag2
Writer 117k; mcap_ros2's writer, which also serializes the Python messages itself, was measured
at about 15k msg/s (issue 4). rosbags is faster, but its channels carry no `topic_type_hash`,
and it keeps the open chunk in memory until the chunk is full or the bag closed, with no way to
flush: a kill loses up to 1 MiB of messages however old. mcap's `Writer.flush()` closes the open
chunk on demand, which is what bounds the loss to a flush period, and it writes message indexes
and summary offsets. 80k msg/s is over ten times what the node writes (a few topics at 1 kHz).
"""

from __future__ import annotations

import fcntl
import operator
import os
import shutil
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, cast

from mcap.data_stream import RecordBuilder
from mcap.records import Channel, ChunkIndex, Schema
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..entry import release_free_memory
from .errors import (
    BagDiskFullError,
    BagError,
    BagExistsError,
    BagWriteDiskFullError,
    BagWriteError,
    is_disk_full,
)
from .metadata import BagMetadata, TopicRecord, serialized_metadata, write_metadata
from .qos import DEFAULT_QOS, TopicQos, offered_qos_yaml
from .types import MESSAGE_ENCODING, SCHEMA_ENCODING, MessageType, message_type

MAX_CHUNK_SIZE = 1024 * 1024  # bytes of records per chunk before compression
MIN_FREE_BYTES = 4 * MAX_CHUNK_SIZE  # refuse to start a bag on a disk with less free space
PROFILE = "ros2"
LIBRARY = f"ballscrew_ros/{__version__}"
CUSTOM_DATA_RECORD = "custom_data"
ROSBAG2_RECORD = "rosbag2"  # what rosbag2's MCAP plugin names its metadata record
MESSAGE_RECORD_OVERHEAD = 31  # opcode 1 + length 8 + channel 2 + sequence 4 + 2 times 8


def refuse_existing(path: str | os.PathLike[str]) -> None:
    """BagExistsError if something is at `path` already: a bag is never overwritten."""
    if os.path.lexists(path):
        raise BagExistsError(f"bag {path} already exists; refusing to overwrite it")


def mcap_file_name(bag_dir: Path) -> str:
    """`<dir>_0.mcap`, the name rosbag2 gives the first file of a bag."""
    return f"{Path(bag_dir).name}_0.mcap"


class _File:
    """Unbuffered file for mcap's Writer: whole writes or an OSError, and a tracked offset.

    The writer holds an exclusive advisory lock (flock) on the file while it is open, so a
    tool that would rewrite the file (`ballscrew-bag repair`) sees that its writer is alive;
    the kernel drops the lock when the descriptor closes, a SIGKILL included."""

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # a new file: nobody else has it
        self.offset = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self.fd, view)
            self.offset += written
            view = view[written:]
        return len(data)

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        """Nothing is buffered here; durability is fsync()'s job."""

    def fsync(self) -> None:
        os.fsync(self.fd)

    def truncate(self, offset: int) -> None:
        os.ftruncate(self.fd, offset)
        os.lseek(self.fd, offset, os.SEEK_SET)
        self.offset = offset

    def close(self) -> None:
        os.close(self.fd)


class BagWriter:
    """Writes one rosbag2/MCAP bag directory; see the module docstring for the contract."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        flush_period: float = 1.0,
        chunk_size: int = MAX_CHUNK_SIZE,
        custom_data: Mapping[str, str] | None = None,
        file_name: str | None = None,
    ) -> None:
        if not flush_period > 0:
            raise BagError(f"flush_period must be > 0 s, got {flush_period!r}")
        if not 0 < chunk_size <= MAX_CHUNK_SIZE:
            raise BagError(f"chunk_size must be in (0, {MAX_CHUNK_SIZE}] bytes, got {chunk_size!r}")
        custom = dict(custom_data or {})
        bad = [k for k, v in custom.items() if not (isinstance(k, str) and isinstance(v, str))]
        if bad:
            raise BagError(f"custom_data must map strings to strings; bad keys: {bad!r}")
        self.path = Path(path)
        self.mcap_path = self.path / (file_name or mcap_file_name(self.path))
        self.flush_period = float(flush_period)
        self.chunk_size = int(chunk_size)
        self.custom_data = custom
        self._lock = threading.Lock()
        self._file: _File | None = None
        self._mcap: Writer | None = None
        self._topics: dict[str, TopicRecord] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_bytes = 0  # records in the open chunk
        self._pending = 0  # messages not yet written to the file
        self._synced_offset = 0  # end of the last complete chunk on disk
        self._count = 0
        self._start_ns = 0
        self._end_ns = 0
        self._failure: BagError | None = None
        self._failure_raised = False
        self._closed = False
        self._stop = threading.Event()
        self._flusher: threading.Thread | None = None

    # -- lifecycle -------------------------------------------------------------------------

    def open(self) -> BagWriter:
        """Create the bag; BagError at once if it exists or cannot be written."""
        with self._lock:
            if self._mcap is not None or self._closed:
                raise BagError(f"bag {self.path} was already opened")
            refuse_existing(self.path)
            parent = self.path.parent if str(self.path.parent) else Path(".")
            created = False
            try:
                # the directory first: a read-only mount, a name too long, /proc say why here
                # (their free space is 0 too, which is not the reason)
                self.path.mkdir()
                created = True
                free = shutil.disk_usage(self.path).free
                if free < MIN_FREE_BYTES:
                    shutil.rmtree(self.path, ignore_errors=True)
                    raise BagDiskFullError(
                        f"cannot create bag {self.path}: disk full ({free} bytes free in {parent})"
                    )
                self._file = _File(self.mcap_path)
                # _File has the write/tell/flush that mcap's Writer calls of a binary file
                self._mcap = Writer(
                    cast("IO[bytes]", self._file),
                    chunk_size=self.chunk_size,
                    compression=CompressionType.ZSTD,
                )
                _pack_chunk_indexes(self._mcap)
                self._mcap.start(profile=PROFILE, library=LIBRARY)
                if self.custom_data:
                    self._mcap.add_metadata(CUSTOM_DATA_RECORD, self.custom_data)
                self._file.fsync()
                _fsync_dir(self.path)
                _fsync_dir(parent)
            except OSError as exc:
                self._abandon()
                if created:  # nothing of value in it yet
                    shutil.rmtree(self.path, ignore_errors=True)
                kind = BagDiskFullError if is_disk_full(exc) else BagError
                raise kind(f"cannot create bag {self.path}: {_reason(exc)}") from None
            self._synced_offset = self._file.offset
        self._flusher = threading.Thread(
            target=self._flush_loop, daemon=True, name=f"bag-flush {self.path.name}"
        )
        self._flusher.start()
        return self

    def close(self) -> None:
        """Finish the file (summary) and write metadata.yaml; idempotent."""
        self._stop.set()
        if self._flusher is not None and self._flusher is not threading.current_thread():
            self._flusher.join()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._mcap is None:
                return
            try:
                if self._failure is None:
                    self._finish()
            finally:
                self._abandon()
            if self._failure is not None and not self._failure_raised:
                self._failure_raised = True
                raise self._failure

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- writing ---------------------------------------------------------------------------

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        qos: Sequence[TopicQos] = (DEFAULT_QOS,),
        definition: MessageType | None = None,
    ) -> None:
        """Register a topic before writing to it (definition and hash from the type store, or
        `definition` as given, e.g. copied from another bag; then `msgtype` is not used)."""
        mtype = definition or message_type(msgtype)
        with self._lock:
            self._check_writable()
            known = self._topics.get(topic)
            if known is not None:
                if known.type != mtype.name:
                    raise BagError(
                        f"topic {topic!r} is already in {self.path} with type "
                        f"{known.type}, not {mtype.name}"
                    )
                return
            qos_text = offered_qos_yaml(list(qos))
            metadata = {"offered_qos_profiles": qos_text, "topic_type_hash": mtype.type_hash}
            assert self._mcap is not None
            try:
                # A chunk without messages is never closed by mcap, so after this flush the
                # schema and channel records cannot close one behind our back.
                self._write_chunk()
                schema_id = self._schemas.get(mtype.name)
                data = mtype.definition.encode()
                if schema_id is None:
                    schema_id = self._mcap.register_schema(mtype.name, SCHEMA_ENCODING, data)
                    self._schemas[mtype.name] = schema_id
                    self._chunk_bytes += _record_size(
                        Schema(id=schema_id, name=mtype.name, encoding=SCHEMA_ENCODING, data=data)
                    )
                channel_id = self._mcap.register_channel(
                    topic, MESSAGE_ENCODING, schema_id, metadata
                )
                self._chunk_bytes += _record_size(
                    Channel(
                        id=channel_id,
                        topic=topic,
                        message_encoding=MESSAGE_ENCODING,
                        metadata=metadata,
                        schema_id=schema_id,
                    )
                )
            except OSError as exc:
                raise self._fail(exc) from None
            self._channels[topic] = channel_id
            self._topics[topic] = TopicRecord(topic, mtype.name, mtype.type_hash, qos_text)

    def write(
        self,
        topic: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one serialized (CDR) message; see the module docstring."""
        if type(data) is not bytes:  # the common case skips the isinstance checks
            if not isinstance(data, (bytearray, memoryview)):
                raise BagError(
                    f"message on {topic!r} must be serialized bytes, got {type(data).__name__}"
                )
            data = bytes(data)
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
        if type(log_time_ns) is not int or type(publish_time_ns) is not int:
            log_time_ns, publish_time_ns = _ns(topic, log_time_ns), _ns(topic, publish_time_ns)
        if log_time_ns < 0 or publish_time_ns < 0:
            raise BagError(
                f"message on {topic!r} has a negative time ({log_time_ns}, {publish_time_ns})"
            )
        record = MESSAGE_RECORD_OVERHEAD + len(data)
        with self._lock:
            if self._failure is not None or self._closed or self._mcap is None:
                self._check_writable()
            assert self._mcap is not None  # _check_writable raised otherwise
            channel_id = self._channels.get(topic)
            if channel_id is None:
                raise BagError(
                    f"topic {topic!r} was not added to {self.path} "
                    f"(known: {sorted(self._channels)})"
                )
            try:
                if self._chunk_bytes and self._chunk_bytes + record > self.chunk_size:
                    self._write_chunk()
                # mcap closes a chunk only once it exceeds chunk_size: a lone oversize message
                self._mcap.add_message(channel_id, log_time_ns, data, publish_time_ns)
            except OSError as exc:
                raise self._fail(exc) from None
            self._pending += 1
            self._chunk_bytes += record
            if self._chunk_bytes > self.chunk_size:  # mcap has written it
                self._chunk_written()
            if self._count == 0:
                self._start_ns = self._end_ns = log_time_ns
            elif log_time_ns > self._end_ns:
                self._end_ns = log_time_ns
            elif log_time_ns < self._start_ns:
                self._start_ns = log_time_ns
            self._count += 1
            self._topics[topic].message_count += 1

    def flush(self) -> None:
        """Write the open chunk and fsync now."""
        with self._lock:
            self._check_writable()
            try:
                self._write_chunk()
            except OSError as exc:
                raise self._fail(exc) from None
            fd_file = self._file
        self._sync(fd_file)

    # -- state -----------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        return self._count

    @property
    def failure(self) -> BagError | None:
        """The error that stopped this writer, if any."""
        return self._failure

    def metadata(self) -> BagMetadata:
        """What metadata.yaml says now (final after close)."""
        return BagMetadata(
            file_name=self.mcap_path.name,
            topics=[TopicRecord(**vars(t)) for t in self._topics.values()],
            message_count=self._count,
            start_ns=self._start_ns,
            end_ns=self._end_ns,
            custom_data=dict(self.custom_data),
        )

    # -- internals (called with the lock held unless said otherwise) -------------------------

    def _check_writable(self) -> None:
        if self._failure is not None:
            self._failure_raised = True
            raise self._failure
        if self._mcap is None or self._closed:
            raise BagError(f"bag {self.path} is not open")

    def _write_chunk(self) -> None:
        """Close the open chunk and write it with its indexes (no fsync)."""
        assert self._mcap is not None
        if self._pending:  # mcap keeps a chunk without messages open (schemas, channels)
            self._mcap.flush()
            self._chunk_written()

    def _chunk_written(self) -> None:
        self._chunk_bytes = 0
        self._pending = 0
        assert self._file is not None
        self._synced_offset = self._file.offset

    def _finish(self) -> None:
        assert self._mcap is not None and self._file is not None
        meta = self.metadata()
        try:
            self._mcap.add_metadata(
                ROSBAG2_RECORD, {"serialized_metadata": serialized_metadata(meta)}
            )
            self._mcap.finish()
            self._file.fsync()
        except OSError as exc:
            raise self._fail(exc) from None
        write_metadata(self.path, meta)

    def _fail(self, exc: OSError) -> BagWriteError:
        """Record a write failure; cut the file back to its last complete chunk."""
        kind = BagWriteDiskFullError if is_disk_full(exc) else BagWriteError
        failure = kind(
            f"writing {self.mcap_path} failed: {_reason(exc)}; {self._count} messages recorded, "
            f"the file is kept up to its last complete chunk "
            f"(run `ballscrew-bag repair {self.path}`)"
        )
        self._failure, self._failure_raised = failure, True
        if self._file is not None:
            try:
                self._file.truncate(self._synced_offset)
                self._file.fsync()
            except OSError:
                pass  # repair drops a partial tail anyway
        return failure

    def _abandon(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
        self._file = None
        self._mcap = None

    def _sync(self, file: _File | None) -> None:
        """fsync without the lock; a failure is kept for the next call."""
        if file is None:
            return
        try:
            file.fsync()
        except OSError as exc:
            with self._lock:
                if self._failure is None and not self._closed:
                    self._failure = self._fail(exc)
                    self._failure_raised = False

    def _flush_loop(self) -> None:
        """Background: every flush_period, write the open chunk and fsync (no lock in fsync)."""
        while not self._stop.wait(self.flush_period):
            with self._lock:
                if self._closed or self._failure is not None or self._mcap is None:
                    return
                if not self._pending:
                    continue
                try:
                    self._write_chunk()
                except OSError as exc:
                    self._fail(exc)
                    self._failure_raised = False
                    return
                file = self._file
            self._sync(file)
            # what that chunk freed, back to the system: glibc keeps free pages inside its
            # arenas, and chunks built in one thread and flushed from this one left them
            # fragmented (the recording node grew 0.19 MB/min, issue 16 D13; flat with this)
            release_free_memory()


def _reason(exc: OSError) -> str:
    """The cause of a failed write in words (a full disk and a file size limit alike)."""
    if is_disk_full(exc):
        return f"disk full ({exc.strerror})"
    return exc.strerror or str(exc)


def _ns(topic: str, value: object) -> int:
    """An integer time (numpy integers too); BagError for floats and the like."""
    try:
        return operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise BagError(
            f"message on {topic!r}: time {value!r} is not an integer number of nanoseconds"
        ) from None


class PackedChunkIndexes:
    """What mcap's Writer keeps of every chunk for the summary, as the encoded records.

    mcap's Writer appends one ChunkIndex object per chunk to a list that lives as long as the
    file: about 1 KB of Python objects per chunk with 7 channels (dataclass, dict of message
    index offsets, big ints), while the record it becomes in the summary is 77 + 10 bytes per
    channel. The node writes one to two chunks a second (1 MiB chunks filling, plus the
    flusher's), so that list was a steady growth of a recording's memory (issue 16 D13):
    ~0.1 MB per minute, 6 MB an hour. Each index is encoded when it is appended, into its own
    small bytes object (147 B with 7 channels, ~210 B held with its list slot). Small objects
    come from Python's allocator; one long-lived growing buffer would instead leave a hole in
    the malloc heap at each reallocation (measured: no better than the objects). What stays is
    what the file's summary must hold anyway: ~1 MB per hour of recording."""

    def __init__(self) -> None:
        self._builder = RecordBuilder()
        self._records: list[bytes] = []

    def append(self, index: ChunkIndex) -> None:
        index.write(self._builder)
        self._records.append(self._builder.end())

    @property
    def nbytes(self) -> int:
        """Bytes of the encoded ChunkIndex records held."""
        return sum(map(len, self._records))

    def __len__(self) -> int:
        return len(self._records)

    def __iter__(self) -> Iterator[PackedChunkIndexes]:
        """What `Writer.finish()` iterates to write them: one item writing all records."""
        if self._records:
            yield self

    def write(self, stream: RecordBuilder) -> None:
        for record in self._records:
            stream.write(record)


def _pack_chunk_indexes(writer: Writer) -> None:
    """Give `writer` a PackedChunkIndexes for its chunk index list (see that class). mcap 1.x
    keeps the list in the private `__chunk_indices` and only appends to it and iterates it in
    finish(); if a later mcap keeps something else there, its own list is left alone (the
    bag is then the same, only bigger in memory; a unit test notices)."""
    if getattr(writer, "_Writer__chunk_indices", None) == []:
        writer._Writer__chunk_indices = PackedChunkIndexes()  # type: ignore[attr-defined]


def _record_size(record: Schema | Channel) -> int:
    builder = RecordBuilder()
    record.write(builder)
    return builder.count


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
