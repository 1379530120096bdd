# SPDX-License-Identifier: Apache-2.0
"""A cut-off MCAP file written without chunks (its messages are top-level records, as some
writers lay them out) is repaired with every message. Found by mypy (issue 21 item 6): the
salvage read such a message without its record length, failed, and took it for damage."""

from __future__ import annotations

from pathlib import Path

from bag_support import write_sample_bag
from mcap.reader import make_reader
from mcap.writer import Writer

from ballscrew_ros.bag.reader import read_messages
from ballscrew_ros.bag.repair import repair


def test_a_cut_off_unchunked_file_keeps_every_message(tmp_path: Path) -> None:
    chunked = tmp_path / "chunked"
    write_sample_bag(chunked, per_topic=30)
    source = next(chunked.glob("*.mcap"))
    flat = tmp_path / "flat.mcap"
    with open(source, "rb") as f, open(flat, "wb") as out:
        writer = Writer(out, use_chunking=False)
        writer.start(profile="ros2", library="test")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        expected = []
        for schema, channel, message in make_reader(f).iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id], channel.metadata
                )
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time
            )
            expected.append((channel.topic, message.log_time, message.data))
        writer.finish()
    raw = flat.read_bytes()
    flat.write_bytes(raw[: len(raw) * 9 // 10])  # the summary and the last messages are gone
    report = repair(flat, tmp_path / "repaired")
    kept = [(m.topic, m.log_time_ns, m.data) for m in read_messages(tmp_path / "repaired")]
    assert report.message_count == len(kept) > 0.8 * len(expected)
    assert kept == expected[: len(kept)]  # written in log-time order: a prefix survives
    assert not report.damaged  # a cut-off tail only: nothing inside was taken for damage
