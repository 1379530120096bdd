# SPDX-License-Identifier: Apache-2.0
"""A repair touches nothing but its bag, and a failed one leaves nothing: a metadata.yaml that
names another bag's file, a directory where metadata.yaml goes, a topic the repair cannot copy
(a half-written bag was left at -o OUT); and a foreign writer's bag whose channels carry no type
hash is repaired even for a type the type store does not know (it was refused whole)."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import pytest
from bag_support import write_sample_bag
from mcap.writer import Writer

from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.metadata import METADATA_FILE
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.repair import repair
from ballscrew_ros.cli import bag as bag_cli


def foreign_bag(bag: Path, schema_encoding: str = "ros2msg", count: int = 20) -> Path:
    """A closed MCAP file as a writer before Iron lays it out (no metadata.yaml, no type hash
    on the channel), of a driver's own type the type store does not know."""
    bag.mkdir()
    mcap = bag / f"{bag.name}_0.mcap"
    with open(mcap, "wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="another writer")
        schema = writer.register_schema(
            "acme_msgs/msg/Vibe", schema_encoding, b"float64 a\nuint32 n\n"
        )
        channel = writer.register_channel("/vibe", "cdr", schema, {"offered_qos_profiles": ""})
        for i in range(count):
            data = b"\x00\x01\x00\x00" + struct.pack("<dI", 0.5 * i, i)
            writer.add_message(channel, 10**18 + i * 10**6, data, 10**18 + i * 10**6)
        writer.finish()
    return mcap


def test_a_type_without_hash_and_unknown_to_the_store_is_repaired(tmp_path: Path) -> None:
    source = foreign_bag(tmp_path / "humble")
    report = repair(tmp_path / "humble", tmp_path / "out")
    assert report.message_count == 20
    info = bag_info(tmp_path / "out")
    assert [(t.name, t.type, t.type_hash) for t in info.metadata.topics] == [
        ("/vibe", "acme_msgs/msg/Vibe", "")
    ]
    kept = [m.data for m in read_messages(tmp_path / "out")]
    assert len(kept) == 20 and kept[3][4:12] == struct.pack("<d", 1.5)
    assert source.exists()


def test_a_failed_repair_leaves_no_bag_behind(tmp_path: Path, capsys) -> None:
    bag = tmp_path / "idl"
    mcap = foreign_bag(bag, schema_encoding="ros2idl")
    before = mcap.read_bytes()
    out = tmp_path / "out"
    assert bag_cli.main(["repair", str(bag), "-o", str(out)]) == 2
    assert "schema encoding 'ros2idl'" in capsys.readouterr().err
    assert not out.exists()  # an empty bag was left here
    assert bag_cli.main(["repair", str(bag)]) == 2
    assert sorted(p.name for p in bag.iterdir()) == [mcap.name]  # no .repair staging left
    assert mcap.read_bytes() == before


def test_a_directory_named_metadata_yaml_is_refused_before_anything_moves(
    tmp_path: Path, capsys
) -> None:
    bag = tmp_path / "bag"
    write_sample_bag(bag, per_topic=10)
    (bag / METADATA_FILE).unlink()
    (bag / METADATA_FILE).mkdir()
    mcap = next(bag.glob("*.mcap"))
    before = mcap.read_bytes()
    assert bag_cli.main(["repair", str(bag)]) == 2  # a traceback, with the file replaced
    err = capsys.readouterr().err
    assert f"{bag / METADATA_FILE} is a directory" in err and "Traceback" not in err
    assert sorted(p.name for p in bag.iterdir()) == [mcap.name, METADATA_FILE]
    assert mcap.read_bytes() == before


@pytest.mark.parametrize("name", ["../other/other_0.mcap", "{other}/other_0.mcap"])
def test_a_metadata_yaml_naming_another_bags_file_touches_only_its_own(
    tmp_path: Path, name: str
) -> None:
    bag, other = tmp_path / "bag", tmp_path / "other"
    count = write_sample_bag(bag, per_topic=10)
    write_sample_bag(other, per_topic=12)
    theirs = {p.name: p.read_bytes() for p in other.iterdir()}
    meta = bag / METADATA_FILE
    meta.write_text(meta.read_text().replace("bag_0.mcap", name.format(other=other)))
    with pytest.raises(BagError, match="not a file in the bag directory"):
        bag_info(bag)
    report = repair(bag)  # renamed other's file to .orig and wrote a new one in its place
    assert report.message_count == count
    assert {p.name: p.read_bytes() for p in other.iterdir()} == theirs
    assert bag_info(bag).metadata.file_name == "bag_0.mcap"
    shutil.rmtree(other)
    assert sum(1 for _ in read_messages(bag)) == count
