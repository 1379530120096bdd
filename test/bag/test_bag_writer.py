# SPDX-License-Identifier: Apache-2.0
"""BagWriter: bags of rclpy-serialized messages read back by rosbags' AnyReader and mcap."""

from __future__ import annotations

import os
import shutil
import subprocess
import textwrap
from pathlib import Path

import pytest
import yaml
from bag_support import PYTHON, TOPICS, anyreader_messages, normalize, sample_stream, serialized
from mcap.reader import make_reader
from mcap.records import MessageIndex, Metadata
from mcap.stream_reader import StreamReader

from ballscrew_ros.bag import BagError, BagWriter, TopicQos
from ballscrew_ros.bag.metadata import read_metadata
from ballscrew_ros.bag.qos import parse_offered_qos
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.types import message_type
from ballscrew_ros.bag.writer import MAX_CHUNK_SIZE

CUSTOM = {
    "parameters": "integrator:\n  dt: 1.0e-05\n",
    "package_version": "0.1.0",
    "command_line": "ballscrew-sim run",
}
BEST_EFFORT = TopicQos(reliability="best_effort", depth=5)


def write_bag(path: Path, stream: list, **kwargs) -> BagWriter:
    with BagWriter(path, custom_data=CUSTOM, **kwargs) as bag:
        for topic, msgtype in TOPICS.items():
            qos = (BEST_EFFORT,) if topic == "/axis/imu" else (TopicQos(),)
            bag.add_topic(topic, msgtype, qos=qos)
        for topic, log_time, msg in stream:
            bag.write(topic, serialized(msg), log_time, log_time - 1000)
    return bag


@pytest.fixture(scope="module")
def stream() -> list:
    return sample_stream(3000)  # 12000 messages: several 1 MiB chunks


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory, stream: list) -> Path:
    path = tmp_path_factory.mktemp("bags") / "run"
    write_bag(path, stream)
    return path


@pytest.mark.slow
def test_anyreader_reads_exact_values(bag: Path, stream: list) -> None:
    expected = [(topic, t, normalize(msg)) for topic, t, msg in stream]
    assert anyreader_messages(bag) == expected


@pytest.mark.slow
def test_rclpy_deserializes_the_recorded_bytes(bag: Path, stream: list) -> None:
    from rclpy.serialization import deserialize_message

    from ballscrew_ros.bag.rosmsg import message_class

    got = list(read_messages(bag))
    assert len(got) == len(stream)
    for message, (topic, log_time, msg) in zip(got, stream):
        assert (message.topic, message.log_time_ns, message.publish_time_ns) == (
            topic,
            log_time,
            log_time - 1000,
        )
        assert deserialize_message(message.data, message_class(message.type)) == msg


@pytest.mark.slow
def test_mcap_layout_is_what_rosbag2_writes(bag: Path, stream: list) -> None:
    mcap_path = bag / "run_0.mcap"
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        by_topic = {c.topic: c for c in summary.channels.values()}
        assert set(by_topic) == set(TOPICS)
        for topic, msgtype in TOPICS.items():
            channel = by_topic[topic]
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "cdr"
            assert (schema.name, schema.encoding) == (msgtype, "ros2msg")
            assert schema.data.decode() == message_type(msgtype).definition
            assert channel.metadata["topic_type_hash"] == message_type(msgtype).type_hash
            qos = parse_offered_qos(channel.metadata["offered_qos_profiles"])
            assert qos == [BEST_EFFORT if topic == "/axis/imu" else TopicQos()]
        imu_schema = summary.schemas[by_topic["/axis/imu"].schema_id].data.decode()
        for nested in (
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: geometry_msgs/Quaternion",
            "MSG: geometry_msgs/Vector3",
        ):
            assert nested in imu_schema
        stats = summary.statistics
        assert stats.message_count == len(stream)
        assert stats.message_start_time == stream[0][1] and stats.message_end_time == stream[-1][1]
        assert {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()} == {
            t: len(stream) // len(TOPICS) for t in TOPICS
        }
        chunks = summary.chunk_indexes
        assert len(chunks) >= 2 and stats.chunk_count == len(chunks)
        assert all(c.compression == "zstd" for c in chunks)
        assert all(c.uncompressed_size <= MAX_CHUNK_SIZE for c in chunks)
        assert all(c.compressed_size < c.uncompressed_size for c in chunks)
        assert all(c.message_index_offsets and c.message_index_length > 0 for c in chunks)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    with open(mcap_path, "rb") as f:  # every chunk's CRC checks out
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == len(stream)
    assert metadata["custom_data"] == CUSTOM
    rosbag2 = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert rosbag2["message_count"] == len(stream) and rosbag2["version"] == 9
    records = list(StreamReader(str(mcap_path)).records)
    indexes = [r for r in records if isinstance(r, MessageIndex)]
    assert sum(len(r.records) for r in indexes) == len(stream)
    assert sum(isinstance(r, Metadata) for r in records) == 2


@pytest.mark.slow
def test_metadata_yaml_is_consistent(bag: Path, stream: list) -> None:
    raw = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert raw["version"] == 9 and raw["storage_identifier"] == "mcap"
    assert raw["relative_file_paths"] == ["run_0.mcap"] and (bag / "run_0.mcap").is_file()
    assert raw["starting_time"]["nanoseconds_since_epoch"] == stream[0][1]
    assert raw["duration"]["nanoseconds"] == stream[-1][1] - stream[0][1]
    assert raw["files"][0]["message_count"] == raw["message_count"] == len(stream)
    assert raw["custom_data"] == CUSTOM
    for entry in raw["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["type"] == TOPICS[meta["name"]] and meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == message_type(meta["type"]).type_hash
        assert isinstance(meta["offered_qos_profiles"], list)  # version 9: a list, not a string
        assert entry["message_count"] == len(stream) // len(TOPICS)
    info = bag_info(bag)  # metadata.yaml checked against the MCAP summary
    assert info.metadata == read_metadata(bag) and info.compression == ("zstd",)


def test_oversize_message_gets_a_chunk_of_its_own(tmp_path: Path) -> None:
    big = [("/axis/state", 10_000 + i, _array(200_000 if i == 1 else 3)) for i in range(3)]
    write_bag(tmp_path / "big", big)
    with open(tmp_path / "big" / "big_0.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert [c.uncompressed_size > MAX_CHUNK_SIZE for c in chunks] == [False, True, False]
    assert [m.log_time_ns for m in read_messages(tmp_path / "big")] == [10_000, 10_001, 10_002]


def _array(n: int):
    from std_msgs.msg import Float64MultiArray

    return Float64MultiArray(data=[float(i) for i in range(n)])


def test_refuses_to_overwrite(tmp_path: Path) -> None:
    existing = tmp_path / "old"
    existing.mkdir()
    (existing / "keep.txt").write_text("recorded earlier")
    with pytest.raises(BagError, match="already exists"):
        BagWriter(existing).open()
    assert os.listdir(existing) == ["keep.txt"]
    (tmp_path / "file").write_text("x")
    with pytest.raises(BagError, match="already exists"):
        BagWriter(tmp_path / "file").open()


def test_bad_calls_are_clear_errors(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as bag:
        bag.add_topic("/a", "std_msgs/msg/Float64MultiArray")
        with pytest.raises(BagError, match="was not added"):
            bag.write("/b", b"\0\1\0\0", 1)
        with pytest.raises(BagError, match="serialized bytes"):
            bag.write("/a", _array(1), 1)
        with pytest.raises(BagError, match="not an integer"):
            bag.write("/a", b"\0\1\0\0", 1.5)
        with pytest.raises(BagError, match="already in"):
            bag.add_topic("/a", "sensor_msgs/msg/Imu")
        with pytest.raises(BagError, match="unknown"):
            bag.add_topic("/c", "no_such_msgs/msg/Thing")
    with pytest.raises(BagError, match="not open"):
        bag.write("/a", b"\0\1\0\0", 1)


def test_read_only_directory_is_an_error_at_open(tmp_path: Path) -> None:
    read_only = tmp_path / "ro"
    read_only.mkdir()
    read_only.chmod(0o555)
    try:
        if os.geteuid() != 0:
            with pytest.raises(BagError, match="cannot create bag .*Permission denied"):
                BagWriter(read_only / "bag").open()
            return
        # root ignores permission bits: drop the capabilities that let it
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("running as root without setpriv: cannot make a directory read-only")
        code = textwrap.dedent(f"""
            from ballscrew_ros.bag import BagWriter, BagError
            try:
                BagWriter({str(read_only / "bag")!r}).open()
            except BagError as exc:
                print(exc)
        """)
        out = subprocess.run(
            [
                setpriv,
                "--bounding-set",
                "-dac_override,-dac_read_search,-fowner",
                PYTHON,
                "-c",
                code,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert "cannot create bag" in out.stdout and "Permission denied" in out.stdout, out
        assert not (read_only / "bag").exists()
    finally:
        read_only.chmod(0o755)


def test_flush_writes_the_open_chunk(tmp_path: Path) -> None:
    stream = sample_stream(5)
    bag = BagWriter(tmp_path / "f", flush_period=3600.0).open()
    for topic, msgtype in TOPICS.items():
        bag.add_topic(topic, msgtype)
    for topic, t, msg in stream:
        bag.write(topic, serialized(msg), t)
    size_before = (tmp_path / "f" / "f_0.mcap").stat().st_size
    bag.flush()
    assert (tmp_path / "f" / "f_0.mcap").stat().st_size > size_before + 500
    bag.close()
    bag.close()  # idempotent
    assert [m[0:2] for m in anyreader_messages(tmp_path / "f")] == [s[0:2] for s in stream]


def test_installed_msg_files_give_the_store_definitions() -> None:
    """The fallback for types the rosbags store lacks: parse the installed .msg files."""
    from rosbags.typesys import Stores, get_typestore

    from ballscrew_ros.bag.types import register_installed_type

    empty = get_typestore(Stores.EMPTY)
    for msgtype in TOPICS.values():
        register_installed_type(empty, msgtype)
        assert empty.hash_rihs01(msgtype) == message_type(msgtype).type_hash
        assert empty.generate_msgdef(msgtype, ros_version=2)[0] == message_type(msgtype).definition
    with pytest.raises(BagError, match="no_such_msgs/msg/Thing.msg"):
        register_installed_type(empty, "no_such_msgs/msg/Thing")


def test_reads_and_repairs_a_bag_written_by_rosbags(tmp_path: Path) -> None:
    """Our reader against another writer: rosbags' rosbag2 Writer (version 9, MCAP)."""
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RosbagsWriter

    from ballscrew_ros.bag.repair import repair
    from ballscrew_ros.bag.types import typestore

    stream = sample_stream(50)
    with RosbagsWriter(tmp_path / "rb", version=9, storage_plugin=StoragePlugin.MCAP) as bag:
        conns = {t: bag.add_connection(t, ty, typestore=typestore()) for t, ty in TOPICS.items()}
        for topic, t, msg in stream:
            bag.write(conns[topic], t, serialized(msg))
    info = bag_info(tmp_path / "rb")
    assert info.metadata.message_count == len(stream)
    assert {t.name: t.type for t in info.metadata.topics} == TOPICS
    assert [(m.topic, m.log_time_ns) for m in read_messages(tmp_path / "rb")] == [
        (topic, t) for topic, t, _ in stream
    ]
    (tmp_path / "rb" / "metadata.yaml").unlink()
    assert repair(tmp_path / "rb").message_count == len(stream)
    assert anyreader_messages(tmp_path / "rb") == [(tp, t, normalize(m)) for tp, t, m in stream]


def _write_many_chunks(path: Path, chunks: int) -> BagWriter:
    """A bag of `chunks` chunks over 7 topics (one flush per round of 7 messages)."""
    topics = [f"/t{i}" for i in range(7)]
    bag = BagWriter(path).open()
    for topic in topics:
        bag.add_topic(topic, "std_msgs/msg/String")
    for n in range(chunks):
        for i, topic in enumerate(topics):
            bag.write(topic, n.to_bytes(8, "little") * (12 + 6 * i), (7 * n + i) * 1_000_000)
        bag.flush()
    return bag


@pytest.mark.slow
def test_memory_kept_per_chunk_is_its_encoded_index(tmp_path: Path) -> None:
    """Issue 16 D13: what a recording keeps grows only by the summary's chunk index records
    (77 + 10 B per channel per chunk), not by ~1 KB of mcap ChunkIndex objects a chunk. Counts
    Python allocations still held (tracemalloc), so the test does not depend on RSS."""
    import tracemalloc

    chunks = 1500
    bag = _write_many_chunks(tmp_path / "warm", 20)  # imports, type store, first allocations
    tracemalloc.start()
    try:
        base = _write_many_chunks(tmp_path / "few", 100)
        few = tracemalloc.get_traced_memory()[0]
        many = _write_many_chunks(tmp_path / "many", 100 + chunks)
        held_per_chunk = (tracemalloc.get_traced_memory()[0] - few) / chunks
        kept = many._mcap._Writer__chunk_indices  # type: ignore[union-attr]
        assert type(kept).__name__ == "PackedChunkIndexes", "mcap's Writer changed its indexes"
        assert len(kept) == 100 + chunks
        index_bytes = kept.nbytes / len(kept)
    finally:
        tracemalloc.stop()
    for b in (bag, base, many):
        b.close()
    assert index_bytes == 9 + 68 + 7 * 10  # record header, fixed fields with "zstd", channels
    # the first bag (100 chunks) is still open: "many" alone is measured, its record plus the
    # bytes object and list slot holding it (~200 B); mcap's objects were ~1 KB a chunk
    assert held_per_chunk < 400, f"{held_per_chunk:.0f} B of Python memory held per chunk"
    with open(many.mcap_path, "rb") as f:  # the summary the packed records became
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) == 100 + chunks
    assert [len(c.message_index_offsets) for c in summary.chunk_indexes] == [7] * (100 + chunks)
    times = [m.log_time for _, _, m in make_reader(open(many.mcap_path, "rb")).iter_messages()]
    assert times == [t * 1_000_000 for t in range(7 * (100 + chunks))]
