# SPDX-License-Identifier: Apache-2.0
"""A measured run read from a bag: every channel through the one bag path (loaders.bag_signal on
bag/reader), so a damaged chunk, a missing, mistyped or empty topic and a message without the
field are refused with a message naming the file and the topic. The bags are written by the
project's BagWriter; no ROS node, no domain."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from ballscrew_ros.analysis import synthetic_run
from ballscrew_ros.analysis.loaders import (
    LoadError,
    bag_signal,
    effort_field,
    force_field,
    joint_field,
)
from ballscrew_ros.analysis.measured_run import RunChannels, load_run
from ballscrew_ros.cli import twin

RATE = 1000.0
#: the bag's topics as synthetic_run.write_bag names them
CHANNELS = RunChannels(
    accel="/worktable/imu",
    position="/joint_states",
    position_units="m",
    force="/table/wrench",
)
#: every bag reading of a run but the accelerometer's (loaders' own): topic, field
BAG_FIELDS = [
    ("/joint_states", joint_field("position")),
    ("/joint_states", joint_field("velocity")),
    ("/table/wrench", force_field("z")),
    ("/joint_states", effort_field("feed_axis_motor_joint")),
]
#: offset of the uncompressed-data CRC in an MCAP chunk record: opcode (1), record length (8),
#: message start and end time (8 + 8), uncompressed size (8)
CHUNK_CRC_OFFSET = 33


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """1 s of a run: accel sin, position 1 mm/s, force cos, each at 1 kHz from t = 1 s."""
    t = 1.0 + np.arange(int(RATE) + 1) / RATE
    series = {"accel": (t, np.sin(t)), "position": (t, 1e-3 * t), "force": (t, np.cos(t))}
    return synthetic_run.write_bag(tmp_path_factory.mktemp("bag") / "run", series)


def damaged(bag: Path, tmp_path: Path, offset_in_chunk: int) -> Path:
    """A copy of ``bag`` with 4 bytes flipped at ``offset_in_chunk`` of every chunk: which
    chunk holds a topic's first message depends on when the writer's timed flushes fell (on a
    loaded machine the last chunk held none of /joint_states', which was then read up to a
    message without the field before any damage)."""
    copy = tmp_path / "damaged"
    shutil.copytree(bag, copy)
    mcap = next(copy.glob("*.mcap"))
    with open(mcap, "rb") as f:
        chunks = [c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes]
    data = bytearray(mcap.read_bytes())
    for chunk in chunks:
        for i in range(4):
            data[chunk + offset_in_chunk + i] ^= 0xFF
    mcap.write_bytes(bytes(data))
    return copy


def test_every_channel_of_a_bag(bag: Path) -> None:
    run = load_run(bag, CHANNELS)
    assert run.source == "run"
    assert run.motion_from == "position '/joint_states:JointState.position[0]'"
    assert run.accel.name == "/worktable/imu:z"
    assert run.force is not None and run.force.name == "/table/wrench:wrench.force.z"
    assert run.force.rate == pytest.approx(RATE, rel=1e-6)
    assert run.force.start_time == pytest.approx(1.0)
    np.testing.assert_allclose(run.force.values, np.cos(run.force.times), atol=1e-9)
    np.testing.assert_allclose(run.motion.velocity, 1e-3, atol=1e-6)


@pytest.mark.parametrize(
    ("offset", "cause"),
    [
        (CHUNK_CRC_OFFSET, r"CRCValidationError"),
        (200, r"CRCValidationError|ZstdError"),  # inside the compressed data
        # rosbags' AnyReader, which read the position, force and motor topics before, finds
        # the chunks by the summary's offsets and never checks their headers: it read them
        (1, r"the chunk at byte \d+ does not match its index"),
    ],
)
def test_a_damaged_chunk_is_refused_naming_the_file(
    bag: Path, tmp_path: Path, offset: int, cause: str
) -> None:
    copy = damaged(bag, tmp_path, offset)
    match = rf"damaged: not a readable bag \(.*is corrupt \({cause}"
    with pytest.raises(LoadError, match=match):
        load_run(copy, CHANNELS)
    # each channel on its own, not only the accelerometer that load_run reads first
    for topic, field in BAG_FIELDS:
        with pytest.raises(LoadError, match=match):
            bag_signal(copy, topic, field)


def test_a_metadata_yaml_that_disagrees_is_refused(bag: Path, tmp_path: Path) -> None:
    """As for the accelerometer, replay and info (AnyReader, which read the position, force
    and motor topics before, took the bag's word)."""
    copy = tmp_path / "disagrees"
    shutil.copytree(bag, copy)
    meta = copy / "metadata.yaml"
    text = meta.read_text()
    count = text.split("message_count: ", 1)[1].split()[0]
    meta.write_text(text.replace(f"message_count: {count}", f"message_count: {int(count) + 5}", 1))
    match = r"disagrees: not a readable bag \(.*disagrees with"
    with pytest.raises(LoadError, match=match):
        load_run(copy, CHANNELS)
    for topic, field in BAG_FIELDS:
        with pytest.raises(LoadError, match=match):
            bag_signal(copy, topic, field)


def test_ballscrew_twin_refuses_a_damaged_bag(
    bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The run is loaded before anything is simulated: exit 2 and the file named, at once."""
    argv = ["--measured", str(damaged(bag, tmp_path, CHUNK_CRC_OFFSET))]
    argv += ["--position-topic", "/joint_states", "--position-units", "m"]
    argv += ["--accel-topic", "/worktable/imu", "--out", str(tmp_path / "o")]
    assert twin.main(argv) == 2
    err = capsys.readouterr().err
    assert "damaged" in err and "is corrupt" in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"force": "/nothing"},
            r"run: no topic '/nothing' \(topics: /empty/wrench \(geometry_msgs/msg/WrenchStamped\)"
            r", /joint_states \(sensor_msgs/msg/JointState\)",
        ),
        ({"force": "/empty/wrench"}, r"run: topic /empty/wrench: no messages"),
        (
            {"force": "/joint_states"},
            r"run: topic '/joint_states' is sensor_msgs/msg/JointState, expected "
            r"geometry_msgs/msg/WrenchStamped \(the force\)",
        ),
        (
            {"position": "/table/wrench"},
            r"run: topic '/table/wrench' is geometry_msgs/msg/WrenchStamped, expected "
            r"sensor_msgs/msg/JointState \(the position\)",
        ),
        (
            {"accel": "/joint_states"},
            r"run: topic '/joint_states' is sensor_msgs/msg/JointState, expected "
            r"sensor_msgs/msg/Imu or geometry_msgs/msg/AccelStamped \(the acceleration\)",
        ),
        ({"accel": "/nothing"}, r"run: no topic '/nothing' \(topics: "),
        # a topic given without its leading slash is found
        ({"force": "empty/wrench"}, r"run: topic /empty/wrench: no messages"),
        (
            {"position": None, "velocity": "/joint_states"},
            r"run: topic '/joint_states': a message without JointState.velocity\[0\]",
        ),
        (
            {"motor": "/joint_states"},
            r"run: topic '/joint_states': a message without an effort of feed_axis_motor_joint",
        ),
    ],
)
def test_bad_topics_are_named(bag: Path, change: dict[str, str | None], message: str) -> None:
    with pytest.raises(LoadError, match=message):
        load_run(bag, replace(CHANNELS, **change))


def test_non_finite_values_are_named(tmp_path: Path) -> None:
    t = 1.0 + np.arange(101) / RATE
    x = 1e-3 * t
    x[7] = np.nan
    series = {"accel": (t, np.sin(t)), "position": (t, x), "force": (t, np.cos(t))}
    bag = synthetic_run.write_bag(tmp_path / "nan", series)
    with pytest.raises(
        LoadError,
        match=r"nan: topic /joint_states: 1 sample\(s\) are NaN or infinite \(the first at "
        r"sample 7\)",
    ):
        load_run(bag, CHANNELS)
