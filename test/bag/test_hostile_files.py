# SPDX-License-Identifier: Apache-2.0
"""Damaged, malformed and hostile files given to the bag tools, replay and compare (issue 16,
D5-D8 and the minor items): a clear error and exit 2, never a traceback or altered data; repair
keeps every intact chunk and says what it lost. ROS_DOMAIN_ID offset 36 for the processes that init
rclpy."""

from __future__ import annotations

import re
import resource
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from bag_support import PYTHON, child_env, write_sample_bag
from domains import domain
from geometry_msgs.msg import TwistStamped
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu

from ballscrew_ros import recording
from ballscrew_ros import replay as replay_module
from ballscrew_ros.analysis.loaders import LoadError, load_signal
from ballscrew_ros.bag import BagError, BagWriter
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.repair import repair
from ballscrew_ros.node_settings import NODE_CONFIG, ros_parameters
from ballscrew_ros.params import load_params, to_dict
from ballscrew_ros.replay import ReplayError, replay
from ballscrew_ros.yaml_io import read_yaml_file

DOMAIN_ID = domain(36)
PER_TOPIC = 1500  # 6000 messages in some 70 chunks of 16 KiB


def make_bag(path: Path, per_topic: int = PER_TOPIC, chunk_size: int = 16 * 1024) -> int:
    return write_sample_bag(path, per_topic, chunk_size)


def chunks(mcap: Path) -> list[tuple[int, int]]:
    """(offset, length) of each chunk record, from the summary."""
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


def damage(mcap: Path, offset: int, data: bytes) -> None:
    raw = bytearray(mcap.read_bytes())
    raw[offset : offset + len(data)] = data
    mcap.write_bytes(bytes(raw))


def flip(mcap: Path, offset: int, n: int = 16) -> None:
    raw = mcap.read_bytes()
    damage(mcap, offset, bytes(b ^ 0xFF for b in raw[offset : offset + n]))


def cli(*args: str, limit_bytes: int | None = None) -> subprocess.CompletedProcess:
    def limit() -> None:
        if limit_bytes is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    return subprocess.run(
        [PYTHON, "-m", *args],
        capture_output=True,
        text=True,
        timeout=300,
        env=child_env(DOMAIN_ID),
        preexec_fn=limit,
        check=False,
    )


def assert_clean_exit_2(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    for w in words:
        assert w in result.stderr, result.stderr


@pytest.fixture()
def flipped(tmp_path: Path) -> tuple[Path, int]:
    """A bag with 16 bytes flipped inside the compressed data of its first chunk."""
    bag = tmp_path / "flipped"
    count = make_bag(bag)
    shutil.copytree(bag, tmp_path / "pristine")
    mcap = next(bag.glob("*.mcap"))
    offset, length = chunks(mcap)[0]
    assert length > 300
    flip(mcap, offset + 200)
    return bag, count


# -- D6: CRCs are checked on read ------------------------------------------------------------


def test_a_flipped_chunk_is_an_error_not_altered_payloads(flipped: tuple[Path, int]) -> None:
    bag, _ = flipped
    with pytest.raises(BagError, match="is corrupt"):
        for _ in read_messages(bag):
            pass
    with pytest.raises(LoadError, match="not a readable bag.*corrupt"):
        load_signal(bag, "/axis/imu")
    assert_clean_exit_2(cli("ballscrew_ros.cli.play", str(bag)), "corrupt")
    # info reads the summary, and checks every chunk against its CRC before it prints it
    assert_clean_exit_2(cli("ballscrew_ros.cli.bag", "info", str(bag)), "corrupt")
    pristine = cli("ballscrew_ros.cli.bag", "info", str(bag.parent / "pristine"))
    assert pristine.returncode == 0 and "Messages:" in pristine.stdout, pristine.stderr


def test_repair_of_a_flipped_chunk_says_what_was_lost(
    flipped: tuple[Path, int], tmp_path: Path
) -> None:
    bag, count = flipped
    report = repair(bag, tmp_path / "out")
    assert report.expected_messages == count
    assert 0.9 * count < report.message_count < count  # the first chunk only is lost
    assert len(report.damaged) == 1 and report.damaged_bytes > 0
    assert report.dropped_bytes == 0  # the file was closed: no cut-off tail
    kept = list(read_messages(tmp_path / "out"))
    assert len(kept) == report.message_count
    # what is kept is what was written: the intact chunks, unaltered
    original = {(m.topic, m.log_time_ns): m.data for m in read_messages(tmp_path / "pristine")}
    assert all(original[(m.topic, m.log_time_ns)] == m.data for m in kept)
    result = cli("ballscrew_ros.cli.bag", "repair", str(bag), "-o", str(tmp_path / "cli"))
    assert result.returncode == 0, result.stderr
    assert f"{report.message_count} messages of the {count} recorded" in result.stdout
    assert "damaged bytes in 1 place (byte offsets" in result.stdout and "lost" in result.stdout


# -- D7: repair goes on after damage; rebuilds a malformed metadata.yaml ---------------------


@pytest.mark.slow
def test_a_zeroed_page_costs_only_the_chunks_it_hits(tmp_path: Path) -> None:
    bag = tmp_path / "zeroed"
    count = make_bag(bag)
    mcap = next(bag.glob("*.mcap"))
    assert len(chunks(mcap)) > 30
    page = (mcap.stat().st_size // 3) // 4096 * 4096
    damage(mcap, page, bytes(4096))
    with pytest.raises(BagError, match="corrupt"):
        list(read_messages(bag))
    report = repair(bag)  # in place
    assert report.backup is not None and report.backup.exists()
    assert report.message_count >= 0.95 * count, (report.message_count, count)
    assert report.damaged and report.damaged[0][0] <= page + 4096
    assert len(list(read_messages(bag))) == report.message_count
    assert bag_info(bag).metadata.message_count == report.message_count


@pytest.mark.parametrize(
    "metadata",
    [
        b"rosbag2_bagfile_information: \xff\xfe\n",
        b"rosbag2_bagfile_information: [&a [x, x], [*a, *a]]\n",
        b"rosbag2_bagfile_information:\n  version: 9\n",
        b"\x00" * 64,
    ],
)
def test_a_malformed_metadata_yaml_is_an_error_and_repair_rebuilds_it(
    tmp_path: Path, metadata: bytes
) -> None:
    bag = tmp_path / "bag"
    count = make_bag(bag, per_topic=50)
    (bag / "metadata.yaml").write_bytes(metadata)
    assert_clean_exit_2(cli("ballscrew_ros.cli.bag", "info", str(bag)), "metadata.yaml")
    result = cli("ballscrew_ros.cli.bag", "repair", str(bag))
    assert result.returncode == 0, result.stderr
    assert f"repaired {bag}: {count} messages on 4 topics" in result.stdout
    assert bag_info(bag).metadata.message_count == count


# -- D5: damaged lengths, random bytes, empty files ------------------------------------------


def test_a_garbage_record_length_does_not_allocate(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    make_bag(bag)
    mcap = next(bag.glob("*.mcap"))
    offset, length = chunks(mcap)[2]
    cut = tmp_path / "cut.mcap"  # three chunks, then a chunk header claiming ~4 GiB
    cut.write_bytes(
        mcap.read_bytes()[: offset + length]
        + b"\x06"
        + (0xFFFFFFF0).to_bytes(8, "little")
        + bytes(100)
    )
    with open(mcap, "rb") as f:
        first_three = sum(
            1 for m in make_reader(f).iter_messages() if m[2].log_time <= _last_time(mcap, 2)
        )
    # 2 GiB of address space: reading the claimed length would be a MemoryError
    result = cli(
        "ballscrew_ros.cli.bag",
        "repair",
        str(cut),
        "-o",
        str(tmp_path / "out"),
        limit_bytes=2 << 30,
    )
    assert result.returncode == 0, result.stderr
    assert f"{first_three} messages" in result.stdout
    assert "cut-off tail of 109 bytes" in result.stdout


def _last_time(mcap: Path, index: int) -> int:
    with open(mcap, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes[index].message_end_time


def test_random_bytes_after_the_magic_are_refused(tmp_path: Path) -> None:
    bag = tmp_path / "random"
    bag.mkdir()
    mcap = bag / "random_0.mcap"
    mcap.write_bytes(b"\x89MCAP0\r\n" + np.random.default_rng(1).bytes(200_000))
    before = mcap.read_bytes()
    assert_clean_exit_2(
        cli("ballscrew_ros.cli.bag", "repair", str(bag)),
        "no message could be recovered",
        "nothing was written",
    )
    assert mcap.read_bytes() == before and sorted(p.name for p in bag.iterdir()) == [mcap.name]
    out = tmp_path / "out"
    assert_clean_exit_2(
        cli("ballscrew_ros.cli.bag", "repair", str(mcap), "-o", str(out)),
        "no message could be recovered",
    )
    assert not out.exists()


def test_info_takes_the_mcap_file_or_says_what_it_expects(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    count = make_bag(bag, per_topic=20)
    mcap = next(bag.glob("*.mcap"))
    result = cli("ballscrew_ros.cli.bag", "info", str(mcap))
    assert result.returncode == 0, result.stderr
    assert f"Messages:          {count}" in result.stdout
    lone = tmp_path / "lone.mcap"
    shutil.copy(mcap, lone)
    assert_clean_exit_2(cli("ballscrew_ros.cli.bag", "info", str(lone)), "expected a bag directory")
    assert_clean_exit_2(
        cli("ballscrew_ros.cli.bag", "info", str(tmp_path / "none")),
        "does not exist",
        "expected a bag directory",
    )


def test_an_empty_or_damaged_npz_is_a_clear_error(tmp_path: Path) -> None:
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(LoadError, match="empty.npz: not a readable .npz archive.*empty"):
        load_signal(empty, rate=1000.0)
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04" + bytes(60))
    with pytest.raises(LoadError, match="not a readable .npz archive"):
        load_signal(broken, rate=1000.0)
    np.save(tmp_path / "single.npy", np.zeros(10))
    (tmp_path / "single.npy").rename(tmp_path / "single.npz")
    with pytest.raises(LoadError, match="not an archive"):
        load_signal(tmp_path / "single.npz", rate=1000.0)
    sim = tmp_path / "sim"
    sim.mkdir()
    (sim / "timeseries.npz").write_bytes(b"")
    result = cli(
        "ballscrew_ros.cli.compare",
        "--measured",
        str(empty),
        "--rate",
        "1000",
        "--sim",
        str(sim),
        "--out",
        str(tmp_path / "o"),
    )
    assert_clean_exit_2(result, "not a readable .npz archive")


# -- replay: damaged input and the linear input scan (D5, D8) --------------------------------


def feed_axis_recording(
    path: Path, periods: int, outputs_first: int = 0, cut: int | None = None
) -> int:
    """A bag as the node records it (custom_data, topics) with a cmd_vel at every output
    boundary of a 1 kHz run; replay needs no more. The first ``outputs_first`` periods have an
    imu message instead (a chunk with no input when they fill one); the cmd_vel of period
    ``cut`` is cut short. Returns the number of inputs."""
    parameters = ros_parameters(read_yaml_file(NODE_CONFIG), str(NODE_CONFIG))
    # the frames and joint default to the node's namespace, so the node records what it derived
    parameters.update(
        {
            "command_max_age": 0.0,
            "backend": "fast",
            "frame_id": "feed_axis_base",
            "imu_frame_id": "accelerometer",
            "joint_name": "feed_axis_joint",
        }
    )
    names = {
        role: f"/feed_axis/{role}"
        for role in (
            "cmd_vel",
            "cmd_force",
            "accel",
            "imu",
            "pose",
            "deflection",
            "joint_states",
            "contact",
        )
    }
    topics = recording.record_topics(names, "/feed_axis")
    custom = recording.custom_data(parameters, to_dict(load_params()), "fast", "/feed_axis", topics)
    inputs = 0
    with BagWriter(path, custom_data={**custom, recording.KEY_START: "0"}) as bag:
        for role, name in topics.names.items():
            bag.add_topic(name, topics.types[role])
        for k in range(periods):
            ns = k * 1_000_000
            if k < outputs_first:
                imu = Imu()
                imu.header.stamp.sec, imu.header.stamp.nanosec = divmod(ns, 1_000_000_000)
                bag.write(names["imu"], serialize_message(imu), ns, ns)
                continue
            msg = TwistStamped()
            msg.header.frame_id = parameters["frame_id"]
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            msg.twist.linear.x = 0.01 * (k % 7)
            data = serialize_message(msg)
            bag.write(names["cmd_vel"], data[:30] if k == cut else data, ns, ns)
            inputs += 1
    return inputs


class CountedNs(int):
    """A log time that counts the comparisons made with it."""

    comparisons = 0

    def _count(self, other: object, op: str) -> bool:
        CountedNs.comparisons += 1
        return getattr(int(self), op)(other)

    def __lt__(self, other: object) -> bool:
        return self._count(other, "__lt__")

    def __le__(self, other: object) -> bool:
        return self._count(other, "__le__")

    def __gt__(self, other: object) -> bool:
        return self._count(other, "__gt__")

    def __ge__(self, other: object) -> bool:
        return self._count(other, "__ge__")

    def __eq__(self, other: object) -> bool:
        return self._count(other, "__eq__")

    __hash__ = int.__hash__


@pytest.mark.slow
def test_replay_looks_at_each_input_a_bounded_number_of_times(tmp_path: Path, monkeypatch) -> None:
    """The work of the input scan is linear in periods + inputs (it was periods × inputs)."""
    periods = 400
    inputs = feed_axis_recording(tmp_path / "rec", periods)
    read = replay_module._inputs

    def counted(bag, desc):
        return {CountedNs(t): items for t, items in read(bag, desc).items()}

    monkeypatch.setattr(replay_module, "_inputs", counted)
    CountedNs.comparisons = 0
    result = replay(tmp_path / "rec", tmp_path / "out")
    assert result.periods == periods - 1  # up to the last input's boundary
    # sorting costs n log n; the old scan cost periods * inputs / 2 = 80,000 here
    bound = inputs * np.log2(inputs) + 4 * (periods + inputs)
    assert CountedNs.comparisons <= bound, (CountedNs.comparisons, bound)


#: run in a child before anything else: ROS is not installed there (rclpy, rosidl and every
#: message or interface package cannot be imported)
NO_ROS = """
import sys
class NoRos:
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if (top in ("rclpy", "rpyutils") or top.startswith("rosidl")
                or top.endswith(("_msgs", "_srvs", "_interfaces"))):
            raise ModuleNotFoundError(f"No module named {name!r} (no ROS install)")
        return None
sys.meta_path.insert(0, NoRos())
"""


@pytest.mark.slow
def test_replay_needs_no_ros_install(tmp_path: Path) -> None:
    """ballscrew-replay in a process that cannot import rclpy or a message package replays a
    recording, and writes the same messages as a replay here (where rclpy is importable)."""
    feed_axis_recording(tmp_path / "rec", 300)
    code = NO_ROS + (
        "from ballscrew_ros.cli.replay import main\n"
        "sys.exit(main([sys.argv[1], '-o', sys.argv[2]]))"
    )
    done = subprocess.run(
        [PYTHON, "-c", code, str(tmp_path / "rec"), str(tmp_path / "a")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    replay(tmp_path / "rec", tmp_path / "b")
    a, b = (
        [(m.topic, m.log_time_ns, m.data) for m in read_messages(tmp_path / x)] for x in ("a", "b")
    )
    assert len(a) > 600 and a == b
    # the check blocks what it says: the node's message conversion cannot load there
    blocked = subprocess.run(
        [PYTHON, "-c", NO_ROS + "import ballscrew_ros.ros.convert"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert blocked.returncode != 0 and "(no ROS install)" in blocked.stderr, blocked.stderr


def test_replay_of_a_cut_command_names_it(tmp_path: Path) -> None:
    """Bytes that are not the message, recorded as the node took them (a raw publisher's): the
    node rejected them, and replay does so too, naming them (the CLI prints it), instead of
    refusing the whole bag."""
    feed_axis_recording(tmp_path / "rec", 50, cut=20)
    result = replay(tmp_path / "rec", tmp_path / "out")
    assert len(result.rejected) == 1, result.rejected
    assert re.fullmatch(
        r"/feed_axis/cmd_vel at 20000000 ns: geometry_msgs/"
        r"msg/TwistStamped: the message cannot be decoded: .+",
        result.rejected[0],
    ), result.rejected
    out = cli("ballscrew_ros.cli.replay", str(tmp_path / "rec"), "-o", str(tmp_path / "o2"))
    assert out.returncode == 0 and "1 command(s) not applied: /feed_axis/cmd_vel" in out.stdout


def test_replay_of_a_damaged_bag_exits_2(tmp_path: Path) -> None:
    bag = tmp_path / "rec"
    feed_axis_recording(bag, 3000)
    mcap = next(bag.glob("*.mcap"))
    offset, _ = chunks(mcap)[0]
    flip(mcap, offset + 200)
    with pytest.raises(ReplayError, match="corrupt"):
        replay(bag, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert_clean_exit_2(
        cli("ballscrew_ros.cli.replay", str(bag), "-o", str(tmp_path / "o2")), "corrupt"
    )


@pytest.mark.slow
def test_replay_refuses_a_bag_damaged_where_only_outputs_are(tmp_path: Path) -> None:
    # the stress suite's flipped chunk: replay reads only the inputs, yet must not pass over a
    # damaged chunk of outputs as if the bag were whole
    bag = tmp_path / "rec"
    feed_axis_recording(bag, 6000, outputs_first=5000)
    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    imu_only = [
        c
        for c in summary.chunk_indexes
        if set(c.message_index_offsets)
        == {next(i for i, ch in summary.channels.items() if ch.topic.endswith("/imu"))}
    ]
    assert imu_only, "the bag has no chunk of outputs only"
    flip(mcap, imu_only[0].chunk_start_offset + imu_only[0].chunk_length // 2)
    with pytest.raises(ReplayError, match="corrupt"):
        replay(bag, tmp_path / "out")
