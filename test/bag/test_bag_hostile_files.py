# SPDX-License-Identifier: Apache-2.0
"""Issue 23 items 12 and 13: repair refuses a bag whose writer is alive (it holds the file's
advisory lock) and repairs it once the writer is gone; repair's memory does not grow with the
file (a 1 GB sparse tail); compare refuses a bag whose metadata.yaml lies about its counts, as
info and replay do; a 0-sample WAV is a LoadError. The writers are real processes."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import scipy.io.wavfile
from bag_support import PYTHON, TOPICS, sample_stream, serialized, write_sample_bag

from ballscrew_ros.analysis.loaders import LoadError, load_signal
from ballscrew_ros.bag import BagError, BagNeedsRepairError, BagWriter
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.repair import repair
from ballscrew_ros.replay import ReplayError, describe

#: a recorder in its own process that writes, flushes and then waits for stdin to close
LIVE_WRITER = textwrap.dedent("""
    import sys
    from bag_support import TOPICS, sample_stream, serialized
    from ballscrew_ros.bag import BagWriter
    bag = BagWriter(sys.argv[1], flush_period=3600.0).open()
    for topic, msgtype in TOPICS.items():
        bag.add_topic(topic, msgtype)
    for topic, ns, msg in sample_stream(200):
        bag.write(topic, serialized(msg), ns)
    bag.flush()
    print("written", flush=True)
    sys.stdin.read()
    if sys.argv[2] == "close":
        bag.close()
""")


def live_writer(bag: Path, end: str) -> subprocess.Popen:
    proc = subprocess.Popen(
        [PYTHON, "-c", LIVE_WRITER, str(bag), end],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
    )
    assert proc.stdout.readline().strip() == "written"
    return proc


def test_repair_refuses_a_bag_whose_writer_is_alive(tmp_path: Path) -> None:
    bag = tmp_path / "rec"
    proc = live_writer(bag, "exit")  # leaves without close(): a cut-off recording
    try:
        mcap = next(bag.glob("*.mcap"))
        before = mcap.read_bytes()
        with pytest.raises(BagError, match="is still being recorded .* stop the recording"):
            repair(bag)
        r = subprocess.run(
            [sys.executable, "-m", "ballscrew_ros.cli.bag", "repair", str(bag)],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert r.returncode == 2 and "still being recorded" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
        assert mcap.read_bytes() == before and not list(bag.glob("*.orig"))
    finally:
        proc.communicate("", timeout=60)
    # the writer is gone (its lock with it): the same bag repairs
    report = repair(bag)
    assert report.message_count == 200 * len(TOPICS)
    assert len(list(read_messages(bag))) == report.message_count


@pytest.mark.slow  # scans a 1 GB file (~5 s)
def test_repair_streams_a_sparse_gigabyte(tmp_path: Path) -> None:
    """A cut-off bag followed by 1 GB of zeros (a sparse file): the scan used to keep every
    page it had read mapped, so the repair's peak RSS was the file's size."""
    bag = tmp_path / "rec"
    proc = live_writer(bag, "exit")
    proc.communicate("", timeout=60)
    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "r+b") as f:
        f.truncate(mcap.stat().st_size + (1 << 30))
    # the peak of the repairing process itself since its exec (/proc VmHWM): ru_maxrss keeps
    # the forking pytest process' peak, hundreds of MB late in a full run
    code = (
        f"from ballscrew_ros.bag.repair import repair; "
        f"from ballscrew_ros.stress.children import rss_mb; "
        f"r = repair({str(bag)!r}); assert r.message_count > 0, r; "
        "print(rss_mb('self', 'VmHWM'))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], check=True, timeout=600, capture_output=True, text=True
    )
    peak_mb = float(done.stdout.split()[-1])
    assert peak_mb < 600, f"repair of a 1 GB file peaked at {peak_mb:.0f} MB RSS"
    assert len(list(read_messages(bag))) == 200 * len(TOPICS)


def test_compare_refuses_a_bag_whose_metadata_lies(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with BagWriter(bag) as writer:
        for topic, msgtype in TOPICS.items():
            writer.add_topic(topic, msgtype)
        for topic, ns, msg in sample_stream(100):
            writer.write(topic, serialized(msg), ns)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("message_count: 400", "message_count: 9999"))
    assert "9999" in meta.read_text()
    with pytest.raises(LoadError, match="metadata.yaml .* disagrees with"):
        load_signal(bag, "/axis/imu")


@pytest.mark.parametrize(
    ("old", "new", "said"),
    [
        ("type: sensor_msgs/msg/Imu", "type: std_msgs/msg/String", "/axis/imu is std_msgs"),
        ("name: /axis/imu", "name: /axis/imu2", "0 messages on /axis/imu"),
    ],
)
def test_info_and_replay_refuse_a_metadata_yaml_whose_types_or_topics_lie(
    tmp_path: Path, old: str, new: str, said: str
) -> None:
    """Only the total count was checked: info printed a lying topic type as the bag's, and a
    topic's count that disagreed read "(N messages) disagrees with … (N)"."""
    bag = tmp_path / "bag"
    write_sample_bag(bag, 100)
    meta = bag / "metadata.yaml"
    assert meta.read_text().count(old) >= 1
    meta.write_text(meta.read_text().replace(old, new, 1))
    with pytest.raises(BagNeedsRepairError, match=f"metadata.yaml \\(.*{said}.*\\) disagrees"):
        bag_info(bag)
    with pytest.raises(ReplayError, match="disagrees with"):
        describe(bag)


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("nanoseconds_since_epoch: 1000000000", "nanoseconds_since_epoch: 1000"),
        ("nanoseconds: 99750000", "nanoseconds: 7"),
    ],
)
def test_the_bags_times_are_the_mcap_files_whatever_metadata_yaml_says(
    tmp_path: Path, old: str, new: str
) -> None:
    """metadata.yaml's starting_time and duration are not the bag's times: rosbag2 itself
    writes a duration short of the last message when one older than the first is written
    after it. info and replay (which stops at the last message) take them from the MCAP
    summary; a wrong duration was printed as the bag's and stopped replay at 0 periods."""
    bag = tmp_path / "bag"
    write_sample_bag(bag, 100)
    first, last = bag_info(bag).metadata.start_ns, bag_info(bag).metadata.end_ns
    meta = bag / "metadata.yaml"
    assert meta.read_text().count(old) >= 1
    meta.write_text(meta.read_text().replace(old, new, 1))
    times = bag_info(bag).metadata
    assert (times.start_ns, times.end_ns) == (first, last)
    assert (first, last) == (1_000_000_000, 1_099_750_000)  # sample_stream's first and last


def test_a_wav_without_samples_is_a_load_error(tmp_path: Path) -> None:
    for dtype in (np.int16, np.float32):
        path = tmp_path / f"empty_{np.dtype(dtype).name}.wav"
        scipy.io.wavfile.write(path, 48000, np.zeros((0, 2), dtype=dtype))
        with pytest.raises(LoadError, match="a WAV file with no samples"):
            load_signal(path)
