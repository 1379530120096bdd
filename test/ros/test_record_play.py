# SPDX-License-Identifier: Apache-2.0
"""Real processes: a publisher recorded by `ballscrew-record`, that bag played by `ballscrew-play`
into a second `ballscrew-record`; counts and values match. Type hashes equal rclpy's."""

from __future__ import annotations

import json
import signal
import subprocess
import textwrap
from pathlib import Path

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
from scripts_support import console_script

from ballscrew_ros.bag.reader import bag_info
from ballscrew_ros.bag.types import message_type

COUNT = 150  # messages per topic

HASHES_CHILD = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from ballscrew_ros.bag.rosmsg import message_class
    types = json.loads(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("hash_probe")
    pubs = [node.create_publisher(message_class(t), f"/probe{i}", 1) for i, t in enumerate(types)]
    hashes = {}
    deadline = time.monotonic() + 30
    while len(hashes) < len(types) and time.monotonic() < deadline:
        for i, t in enumerate(types):
            info = node.get_publishers_info_by_topic(f"/probe{i}")
            if info:
                hashes[t] = str(info[0].topic_type_hash)
        time.sleep(0.05)
    print(json.dumps(hashes))
    rclpy.shutdown()
""")


def test_type_hashes_equal_what_rclpy_reports() -> None:
    types = [*TOPICS.values(), "rosgraph_msgs/msg/Clock"]
    out = subprocess.run(
        [PYTHON, "-c", HASHES_CHILD, json.dumps(types)],
        capture_output=True,
        text=True,
        timeout=120,
        env=child_env(domain(48)),
        check=True,
    ).stdout
    reported = json.loads(out)
    assert reported == {t: message_type(t).type_hash for t in types}


def start_recorder(bag: Path, topics: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        [*console_script("ballscrew-record"), "-o", str(bag), *topics, "--wait", "10"],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def stop(recorder: subprocess.Popen) -> str:
    recorder.send_signal(signal.SIGINT)
    _, err = recorder.communicate(timeout=60)
    assert recorder.returncode == 0, err
    return err


def by_topic(bag: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for topic, _, msg in anyreader_messages(bag):
        out.setdefault(topic, []).append(msg)
    return out


def test_record_play_record(tmp_path: Path) -> None:
    env = child_env(domain(46))
    first, second = tmp_path / "first", tmp_path / "second"

    recorder = start_recorder(first, list(TOPICS), env)
    try:
        publisher = subprocess.run(
            publisher_command(COUNT, 0.004), capture_output=True, text=True, timeout=180, env=env
        )
        assert publisher.stdout.split()[-2:] == ["done", str(COUNT)], publisher.stderr
    finally:
        err = stop(recorder)
    assert "Traceback" not in err
    recorded = by_topic(first)
    expected = {t: [normalize(sample_message(t, i)) for i in range(COUNT)] for t in TOPICS}
    assert recorded == expected  # every message, values exact (reliable QoS, waited for)

    recorder = start_recorder(second, [*TOPICS, "/clock"], env)
    try:
        play = subprocess.run(
            [
                *console_script("ballscrew-play"),
                str(first),
                "--rate",
                "2",
                "--clock",
                "--wait-for-subscribers",
                "30",
            ],
            capture_output=True,
            text=True,
            timeout=180,
            env=env,
        )
        assert play.returncode == 0, play.stderr
        assert f"published {COUNT * len(TOPICS)} messages" in play.stderr
    finally:
        stop(recorder)
    replayed = by_topic(second)
    clock = replayed.pop("/clock", [])
    assert replayed == recorded

    first_meta = bag_info(first).metadata
    ticks = [c["clock"]["sec"] * 1_000_000_000 + c["clock"]["nanosec"] for c in clock]
    assert ticks and ticks == sorted(ticks)
    assert first_meta.start_ns <= ticks[0] and ticks[-1] <= first_meta.end_ns
    second_meta = bag_info(second).metadata
    print(
        f"recorded {first_meta.duration_ns / 1e9:.3f} s; played at rate 2 in "
        f"{second_meta.duration_ns / 1e9:.3f} s with {len(ticks)} /clock ticks"
    )
