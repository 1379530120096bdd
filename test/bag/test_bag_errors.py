# SPDX-License-Identifier: Apache-2.0
"""Issue 21 item 6: each kind of bag failure has its own BagError subclass (as mcap has
InvalidMagic, EndOfFile, CRCValidationError), so a caller tells them apart by type; the
messages stay what they were. In process, on small bags made here."""

from __future__ import annotations

import errno
import shutil
import struct
from pathlib import Path

import pytest
from bag_support import TOPICS, sample_stream, serialized, write_sample_bag
from mcap.reader import make_reader

from ballscrew_ros.bag import BagWriter, errors
from ballscrew_ros.bag import writer as writer_module
from ballscrew_ros.bag.metadata import METADATA_FILE
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.repair import repair
from ballscrew_ros.errors import BallscrewError

# the chunk record: opcode u8, length u64, start u64, end u64, uncompressed size u64, then the
# uncompressed CRC u32 (MCAP spec, Chunk record)
CHUNK_CRC_OFFSET = 1 + 8 + 8 + 8 + 8


def make_bag(path: Path) -> Path:
    write_sample_bag(path, per_topic=40, chunk_size=4 * 1024)
    return path


def first_chunk_offset(mcap: Path) -> int:
    with open(mcap, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes[0].chunk_start_offset


def mcap_of(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


def raised(call, *args: object) -> errors.BagError:
    """The BagError `call(*args)` raises (a generator is run to its end)."""
    with pytest.raises(errors.BagError) as info:
        result = call(*args)
        if hasattr(result, "__next__"):
            list(result)
    return info.value


def test_the_hierarchy_keeps_every_bag_error_a_package_error() -> None:
    assert issubclass(errors.BagError, BallscrewError)
    assert issubclass(errors.BagCrcMismatchError, errors.BagCorruptError)
    assert issubclass(errors.BagCorruptError, errors.BagNeedsRepairError)
    assert issubclass(errors.BagWriteDiskFullError, errors.BagWriteError)
    assert issubclass(errors.BagWriteDiskFullError, errors.BagDiskFullError)
    assert issubclass(errors.BagWriteError, errors.BagNeedsRepairError)
    # a full disk at open leaves nothing to repair
    assert not issubclass(errors.BagDiskFullError, errors.BagNeedsRepairError)


def test_a_wrong_chunk_crc_is_a_crc_mismatch(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "crc")
    mcap = mcap_of(bag)
    raw = bytearray(mcap.read_bytes())
    at = first_chunk_offset(mcap) + CHUNK_CRC_OFFSET
    crc = struct.unpack_from("<I", raw, at)[0]
    assert crc != 0  # 0 would mean "no CRC": the check would be skipped
    struct.pack_into("<I", raw, at, crc ^ 0xFFFF)
    mcap.write_bytes(bytes(raw))
    exc = raised(read_messages, bag)
    assert type(exc) is errors.BagCrcMismatchError, repr(exc)
    assert "is corrupt (CRCValidationError" in str(exc) and "ballscrew-bag repair" in str(exc)


def test_damaged_bytes_are_corrupt_without_being_a_crc_mismatch(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "zeroed")
    mcap = mcap_of(bag)
    raw = bytearray(mcap.read_bytes())
    at = first_chunk_offset(mcap)
    raw[at : at + 9] = bytes(9)  # the chunk header no longer matches its index
    mcap.write_bytes(bytes(raw))
    exc = raised(read_messages, bag)
    assert type(exc) is errors.BagCorruptError and "does not match its index" in str(exc), repr(exc)


def test_a_cut_off_file_and_a_missing_metadata_need_repair(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "cut")
    mcap = mcap_of(bag)
    shutil.copy(bag / METADATA_FILE, tmp_path / "metadata.yaml")
    (bag / METADATA_FILE).unlink()
    exc = raised(bag_info, bag)
    assert type(exc) is errors.BagNeedsRepairError and "is missing" in str(exc), repr(exc)
    shutil.copy(tmp_path / "metadata.yaml", bag / METADATA_FILE)
    mcap.write_bytes(mcap.read_bytes()[:-100])
    exc = raised(read_messages, bag)
    assert type(exc) is errors.BagNeedsRepairError and "cut off" in str(exc), repr(exc)
    (bag / METADATA_FILE).write_text("rosbag2_bagfile_information: {}\n")
    exc = raised(bag_info, bag)
    assert type(exc) is errors.BagNeedsRepairError and "malformed" in str(exc), repr(exc)


@pytest.mark.parametrize("field", ["message_count", "nanoseconds_since_epoch"])
def test_an_infinite_number_in_metadata_yaml_needs_repair(tmp_path: Path, field: str) -> None:
    # YAML reads .inf (or 1e400) as a float, which int() cannot take: an OverflowError traceback
    # from info, replay and repair itself, the remedy
    bag = make_bag(tmp_path / "inf")
    meta = bag / METADATA_FILE
    text = meta.read_text()
    key = f"  {field}: " if field == "message_count" else f"{field}: "
    at = text.index(key) + len(key)
    meta.write_text(text[:at] + ".inf" + text[text.index("\n", at) :])
    exc = raised(bag_info, bag)
    assert type(exc) is errors.BagNeedsRepairError and "malformed" in str(exc), repr(exc)
    assert "OverflowError" in str(exc), str(exc)
    out = tmp_path / "out"
    repair(bag, out)  # rebuilt from the .mcap file
    assert bag_info(out).metadata.message_count > 0


def test_not_found_exists_and_not_mcap_are_their_own_types(tmp_path: Path) -> None:
    assert type(raised(read_messages, tmp_path / "none")) is errors.BagNotFoundError
    assert type(raised(bag_info, tmp_path / "none")) is errors.BagNotFoundError
    bag = make_bag(tmp_path / "bag")
    assert type(raised(BagWriter(bag).open)) is errors.BagExistsError
    mcap = mcap_of(bag)
    mcap.write_bytes(b"not an mcap file at all, but long enough to have a footer" * 4)
    assert type(raised(read_messages, bag)) is errors.BagFormatError


def test_repair_failures_are_typed(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "bag")
    mcap = mcap_of(bag)
    mcap.with_name(mcap.name + ".orig").write_bytes(b"")
    assert type(raised(repair, bag)) is errors.BagExistsError
    mcap.with_name(mcap.name + ".orig").unlink()
    with BagWriter(tmp_path / "live") as live:  # its writer holds the lock while it is open
        live.add_topic("/axis/state", TOPICS["/axis/state"])
        assert type(raised(repair, tmp_path / "live")) is errors.BagLockedError
    mcap.write_bytes(mcap.read_bytes()[:8] + bytes(4096))
    exc = raised(repair, bag, tmp_path / "out")
    assert type(exc) is errors.BagUnrecoverableError and "no message" in str(exc), repr(exc)


def test_a_full_disk_at_open_is_disk_full(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(writer_module.shutil, "disk_usage", lambda _path: usage._replace(free=0))
    exc = raised(BagWriter(tmp_path / "full").open)
    assert type(exc) is errors.BagDiskFullError and "disk full" in str(exc), repr(exc)
    assert not (tmp_path / "full").exists()


@pytest.mark.parametrize(
    ("code", "kind"),
    [(errno.ENOSPC, errors.BagWriteDiskFullError), (errno.EIO, errors.BagWriteError)],
)
def test_a_failed_write_needs_repair_and_says_if_the_disk_was_full(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, code: int, kind: type
) -> None:
    bag = BagWriter(tmp_path / "w", chunk_size=1024, flush_period=3600.0).open()
    bag.add_topic("/axis/state", TOPICS["/axis/state"])

    def failing_write(_self: object, _data: bytes) -> int:
        raise OSError(code, "simulated")

    monkeypatch.setattr(writer_module._File, "write", failing_write)
    with pytest.raises(errors.BagError) as info:
        for topic, ns, msg in sample_stream(200):
            if topic == "/axis/state":
                bag.write(topic, serialized(msg), ns)
    assert type(info.value) is kind, repr(info.value)
    assert isinstance(info.value, errors.BagNeedsRepairError)
    assert ("disk full" in str(info.value)) == (code == errno.ENOSPC)
    monkeypatch.undo()
    bag.close()  # raises nothing more: the failure was raised already
