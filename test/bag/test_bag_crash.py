# SPDX-License-Identifier: Apache-2.0
"""Crash safety: kill -9 during a recording, a full disk, SIGINT/SIGTERM of ballscrew-record,
and clear errors for cut-off files, wrong topic types and a missing metadata.yaml."""

from __future__ import annotations

import json
import resource
import shutil
import signal
import subprocess
import textwrap
import time
from pathlib import Path

import pytest
from bag_support import (
    PYTHON,
    TOPICS,
    anyreader_messages,
    child_env,
    normalize,
    publisher_command,
    sample_message,
)
from domains import domain
from mcap.reader import make_reader

from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.reader import bag_info, read_messages, require_topic_types
from ballscrew_ros.bag.repair import repair, salvage

FLUSH_PERIOD = 0.2  # s
DOMAIN_ID = domain(44)

# A child that records sample messages with wall-clock log times. argv: bag, mode, count.
# mode "stream": write until killed, pausing 1 ms (`count` 0) or 100 ms after every 20 messages;
# "pause": write `count` messages, then idle until killed;
# "fill": write until the writer fails (the parent limits the file size), report, close.
WRITER_CHILD = textwrap.dedent("""
    import json, signal, sys, time
    import bag_support
    from ballscrew_ros.bag import BagWriter, BagError
    path, mode, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a file size limit gives EFBIG, not death
    try:
        bag = BagWriter(path, flush_period=FLUSH_PERIOD_S, custom_data={"mode": mode}).open()
    except BagError as exc:
        print(json.dumps({"open_error": str(exc), "kind": type(exc).__name__}), flush=True)
        sys.exit(3)
    bag.add_topic("/axis/state", "std_msgs/msg/Float64MultiArray")
    print("open", flush=True)
    i = 0
    while mode != "pause" or i < count:
        data = bag_support.serialized(bag_support.sample_message("/axis/state", i))
        try:
            bag.write("/axis/state", data, time.time_ns())
        except BagError as exc:
            print(json.dumps({"error": str(exc), "kind": type(exc).__name__, "accepted": i}),
                  flush=True)
            bag.close()  # must not raise the reported failure again
            sys.exit(0)
        i += 1
        if mode == "stream" and i % 20 == 0:
            time.sleep(0.1 if count else 0.001)
    print("written", i, flush=True)
    while True:
        time.sleep(1)
""").replace("FLUSH_PERIOD_S", repr(FLUSH_PERIOD))


def start_writer(bag: Path, mode: str, count: int = 0, file_limit: int | None = None):
    def limit() -> None:
        if file_limit is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_limit, file_limit))

    return subprocess.Popen(
        [PYTHON, "-c", WRITER_CHILD, str(bag), mode, str(count)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=child_env(DOMAIN_ID),
        preexec_fn=limit,
    )


def seqs(bag: Path) -> list[int]:
    return [int(m[2]["data"][0]) for m in anyreader_messages(bag)]


@pytest.mark.parametrize("slow", [False, True], ids=["chunks-fill", "flusher-only"])
def test_sigkill_while_writing_keeps_a_gap_free_prefix(tmp_path: Path, slow: bool) -> None:
    """Fast: full chunks are written as they fill. Slow (200 msg/s, no chunk fills in the
    run): only the periodic flush puts messages on disk. Killed once something is on disk (a
    wait, not a sleep); how much time was lost is printed, and judged by the stress suite's
    crash experiment (a flusher held up by a loaded machine loses more, nothing is wrong)."""
    bag = tmp_path / "killed"
    child = start_writer(bag, "stream", count=int(slow))
    assert child.stdout.readline().strip() == "open", child.stderr.read()
    deadline = time.monotonic() + 60
    while not any(hasattr(r, "log_time") for r in salvage(bag / "killed_0.mcap").records):
        assert time.monotonic() < deadline, "nothing reached the disk in 60 s"
        time.sleep(FLUSH_PERIOD / 4)
    time.sleep(FLUSH_PERIOD)  # a kill in the middle of writing, not right after a flush
    kill_ns = time.time_ns()
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    with pytest.raises(BagError, match="metadata.yaml is missing"):
        bag_info(bag)
    with pytest.raises(BagError, match="cut off"):
        list(read_messages(bag / "killed_0.mcap"))

    report = repair(bag)
    assert report.message_count > 0 and report.backup is not None and report.backup.exists()
    got = seqs(bag)
    assert got == list(range(len(got)))  # a gap-free prefix of what was written
    with open(bag / "killed_0.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(got)
        assert all(c.message_index_offsets for c in summary.chunk_indexes)
        last_ns = max(m.log_time for _, _, m in reader.iter_messages())
        assert {m.name: m.metadata for m in reader.iter_metadata()}["custom_data"] == {
            "mode": "stream"
        }
    assert bag_info(bag).metadata.message_count == len(got)
    lost_s = (kill_ns - last_ns) / 1e9
    print(
        f"SIGKILL ({'slow' if slow else 'fast'}) after {len(got)} recovered messages: the "
        f"last {lost_s:.3f} s were lost (flush period {FLUSH_PERIOD} s)"
    )


def test_sigkill_after_a_pause_loses_nothing(tmp_path: Path) -> None:
    bag = tmp_path / "paused"
    child = start_writer(bag, "pause", count=500)
    assert child.stdout.readline().strip() == "open", child.stderr.read()
    assert child.stdout.readline().split() == ["written", "500"]
    # No chunk is full: only the periodic flush can put these messages on disk.
    deadline = time.monotonic() + 30
    while sum(1 for r in salvage(bag / "paused_0.mcap").records if hasattr(r, "log_time")) < 500:
        assert time.monotonic() < deadline, "the flusher never wrote the open chunk"
        time.sleep(FLUSH_PERIOD / 4)
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    out = tmp_path / "repaired"
    assert repair(bag / "paused_0.mcap", out).message_count == 500
    got = anyreader_messages(out)
    assert [m[2] for m in got] == [normalize(sample_message("/axis/state", i)) for i in range(500)]


def test_full_disk_keeps_what_was_written(tmp_path: Path) -> None:
    bag = tmp_path / "full"
    child = start_writer(bag, "fill", file_limit=3 * 1024 * 1024 + 12345)
    out, err = child.communicate(timeout=120)
    lines = out.splitlines()
    assert lines[0] == "open", err
    report = json.loads(lines[1])
    assert "disk full" in report["error"] and "ballscrew-bag repair" in report["error"]
    assert report["kind"] == "BagWriteDiskFullError"  # told apart by type, not by the text
    assert "Traceback" not in err
    mcap = bag / "full_0.mcap"
    found = salvage(mcap)
    assert found.good_bytes == found.file_bytes  # cut back to the last complete chunk
    repaired = repair(mcap, tmp_path / "repaired")
    got = seqs(tmp_path / "repaired")
    assert got == list(range(len(got))) and 0 < len(got) <= report["accepted"]
    assert repaired.message_count == len(got)


def test_full_disk_at_open_is_an_error_at_once(tmp_path: Path) -> None:
    child = start_writer(tmp_path / "tiny", "pause", count=1, file_limit=16)
    out, _ = child.communicate(timeout=120)
    assert child.returncode == 3
    assert "cannot create bag" in json.loads(out)["open_error"]
    assert "disk full" in json.loads(out)["open_error"]
    assert json.loads(out)["kind"] == "BagDiskFullError"
    assert not (tmp_path / "tiny").exists()


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [PYTHON, "-m", *args], capture_output=True, text=True, timeout=120, env=child_env(DOMAIN_ID)
    )


def test_cli_errors_are_clear(tmp_path: Path) -> None:
    from ballscrew_ros.bag import BagWriter

    with BagWriter(tmp_path / "good") as bag:
        bag.add_topic("/axis/state", TOPICS["/axis/state"])
        for i in range(100):
            bag.write("/axis/state", bytes(20), 1000 + i)
    shutil.copytree(tmp_path / "good", tmp_path / "cut")
    mcap = tmp_path / "cut" / "good_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-100])
    result = run_cli("ballscrew_ros.cli.bag", "info", str(tmp_path / "cut"))
    assert result.returncode == 2 and "cut off" in result.stderr
    assert "Traceback" not in result.stderr

    shutil.copytree(tmp_path / "good", tmp_path / "nometa")
    (tmp_path / "nometa" / "metadata.yaml").unlink()
    result = run_cli("ballscrew_ros.cli.bag", "info", str(tmp_path / "nometa"))
    assert result.returncode == 2 and "metadata.yaml is missing" in result.stderr
    result = run_cli("ballscrew_ros.cli.bag", "repair", str(tmp_path / "nometa"))
    assert result.returncode == 0, result.stderr
    assert "100 messages" in result.stdout
    result = run_cli("ballscrew_ros.cli.bag", "info", str(tmp_path / "nometa"))
    assert result.returncode == 0 and "Count: 100 |" in result.stdout

    (tmp_path / "garbage").mkdir()
    (tmp_path / "garbage" / "x.mcap").write_bytes(b"not an mcap file at all")
    result = run_cli("ballscrew_ros.cli.bag", "repair", str(tmp_path / "garbage"))
    assert result.returncode == 2 and "not an MCAP file" in result.stderr
    result = run_cli("ballscrew_ros.cli.bag", "info", str(tmp_path / "absent"))
    assert result.returncode == 2 and "does not exist" in result.stderr
    result = run_cli("ballscrew_ros.cli.play", str(tmp_path / "cut"))
    assert result.returncode == 2 and "cut off" in result.stderr
    assert "Traceback" not in result.stderr

    require_topic_types(tmp_path / "good", {"/axis/state": TOPICS["/axis/state"]})
    with pytest.raises(BagError, match="has type std_msgs/msg/Float64MultiArray, expected"):
        require_topic_types(tmp_path / "good", {"/axis/state": "sensor_msgs/msg/Imu"})
    with pytest.raises(BagError, match="has no topic '/axis/imu'"):
        require_topic_types(tmp_path / "good", {"/axis/imu": "sensor_msgs/msg/Imu"})


def record_command(bag: Path, *extra: str) -> list[str]:
    return [
        PYTHON,
        "-m",
        "ballscrew_ros.cli.record",
        "-o",
        str(bag),
        *TOPICS,
        "--wait",
        "10",
        "--flush-period",
        str(FLUSH_PERIOD),
        *extra,
    ]


def wait_for_line(stream, text: str, timeout: float = 60.0) -> str:
    """Read lines until one contains `text` (the child's own pace; a timeout means it hung)."""
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = stream.readline()
        if not line:
            break
        seen.append(line)
        if text in line:
            return line
    raise AssertionError(f"no line with {text!r} in: {''.join(seen)[-2000:]}")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_record_finalizes_on_signal(tmp_path: Path, sig: signal.Signals) -> None:
    bag = tmp_path / "rec"
    env = child_env(domain(44 + (sig == signal.SIGTERM)))
    recorder = subprocess.Popen(record_command(bag), stderr=subprocess.PIPE, text=True, env=env)
    publisher = subprocess.Popen(
        publisher_command(0, 0.005), stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert publisher.stdout.readline().strip() == "publishing"
        time.sleep(1.0)
        recorder.send_signal(sig)
        _, err = recorder.communicate(timeout=60)
    finally:
        publisher.kill()
        publisher.wait()
        recorder.kill()
    assert recorder.returncode == 0, err
    assert "wrote" in err and "Traceback" not in err
    info = bag_info(bag)  # complete: summary present, metadata.yaml agrees
    assert {t.name for t in info.metadata.topics} == set(TOPICS)
    for topic in TOPICS:
        got = [m for m in anyreader_messages(bag) if m[0] == topic]
        assert got, topic
        first = int(got[0][2]["data"][0]) if topic == "/axis/state" else None
        if first is not None:  # reliable QoS: no gaps once subscribed
            assert [int(m[2]["data"][0]) for m in got] == list(range(first, first + len(got)))


def test_record_rejects_a_wrong_type(tmp_path: Path) -> None:
    env = child_env(domain(46))
    publisher = subprocess.Popen(
        publisher_command(0, 0.05, wait=0), stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert publisher.stdout.readline().strip() == "publishing"
        result = subprocess.run(
            record_command(tmp_path / "wrong", "--type", "/axis/state:=sensor_msgs/msg/Imu"),
            capture_output=True,
            text=True,
            timeout=120,
            env=env,
        )
        assert result.returncode == 2
        assert "'/axis/state' has type std_msgs/msg/Float64MultiArray" in result.stderr
        assert "Traceback" not in result.stderr and not (tmp_path / "wrong").exists()
        result = subprocess.run(
            record_command(tmp_path / "bad", "--type", "/axis/state=Imu"),
            capture_output=True,
            text=True,
            timeout=120,
            env=env,
        )
        assert result.returncode == 2 and "TOPIC:=pkg/msg/Type" in result.stderr
        (tmp_path / "taken").mkdir()
        result = subprocess.run(
            record_command(tmp_path / "taken"), capture_output=True, text=True, timeout=120, env=env
        )
        assert result.returncode == 2 and "already exists" in result.stderr
    finally:
        publisher.kill()
        publisher.wait()
