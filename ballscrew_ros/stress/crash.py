# SPDX-License-Identifier: Apache-2.0
"""Crash and corruption: the node killed with SIGKILL while recording, the bag repaired
(`ballscrew-bag repair`), the model seconds lost measured; then damaged copies of that repaired
(good) bag — truncated, a flipped chunk, a zeroed page, an absurd record length, random bytes
after the magic — through `ballscrew-bag info`, `ballscrew-bag repair`, `ballscrew-replay` and
`ballscrew-compare`: each must end with a clear message and exit 2 (or, for repair, a readable
bag that keeps messages), never a traceback or a hang."""

from __future__ import annotations

import random
import shutil
import time
from collections.abc import Callable
from pathlib import Path

from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.stress import bagcheck
from ballscrew_ros.stress.children import ChildRun, module_argv, run_bounded
from ballscrew_ros.stress.commands import FRAME
from ballscrew_ros.stress.rig import AxisNode, Probe, stamp_s
from ballscrew_ros.stress.runner import Config, Outcome

FLUSH_PERIOD = 1.0  # s, the node's default record.flush_period
LOST_LIMIT = 1.5 * FLUSH_PERIOD  # README: "at most about one flush period"
IMU_TOPIC = "/worktable/imu"

#: tool → (command line for a bag and a fresh output path, timeout [s])
TOOLS: dict[str, tuple[Callable[[Path, Path], list[str]], float]] = {
    "info": (lambda b, o: module_argv("ballscrew_ros.cli.bag", "info", str(b)), 30.0),
    "repair": (
        lambda b, o: module_argv("ballscrew_ros.cli.bag", "repair", str(b), "-o", str(o)),
        60.0,
    ),
    "replay": (lambda b, o: module_argv("ballscrew_ros.cli.replay", str(b), "-o", str(o)), 120.0),
    "compare": (
        lambda b, o: module_argv(
            "ballscrew_ros.cli.compare",
            "--measured",
            str(b),
            "--channel",
            IMU_TOPIC,
            "--out",
            str(o),
        ),
        120.0,
    ),
}


def _chunk(mcap: Path) -> tuple[int, int]:
    """(offset, length) of the first chunk record, from the summary of a good file."""
    from mcap.reader import make_reader

    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None:
        raise RuntimeError(f"{mcap}: no summary (a good file has one)")
    index = summary.chunk_indexes[0]
    return index.chunk_start_offset, index.chunk_length


def _truncate(data: bytearray, chunk: tuple[int, int]) -> bytes:
    return bytes(data[: len(data) // 2])


def _header_only(data: bytearray, chunk: tuple[int, int]) -> bytes:
    return bytes(data[:64])


def _flip(data: bytearray, chunk: tuple[int, int]) -> bytes:
    at = chunk[0] + chunk[1] // 2
    data[at : at + 16] = bytes(b ^ 0xFF for b in data[at : at + 16])
    return bytes(data)


def _zero_page(data: bytearray, chunk: tuple[int, int]) -> bytes:
    at = len(data) // 4
    data[at : at + 4096] = bytes(4096)
    return bytes(data)


def _huge_length(data: bytearray, chunk: tuple[int, int]) -> bytes:
    data[chunk[0] + 1 : chunk[0] + 9] = (0xFFFFFFF0).to_bytes(8, "little")
    return bytes(data)


def _random_after_magic(data: bytearray, chunk: tuple[int, int]) -> bytes:
    rng = random.Random(15)
    return bytes(data[:8]) + bytes(rng.randrange(256) for _ in range(len(data) - 8))


#: damage → (make the copy, the issue-16 defects that hit it)
DAMAGE: dict[str, tuple[Callable[[bytearray, tuple[int, int]], bytes], tuple[str, ...]]] = {
    "truncated": (_truncate, ("minor",)),
    "flipped chunk": (_flip, ("D5", "D6")),
    "header only": (_header_only, ("minor",)),
    "zeroed page": (_zero_page, ("D5", "D6", "D7")),
    "record length 0xFFFFFFF0": (_huge_length, ("D5",)),
    "random after magic": (_random_after_magic, ("minor",)),
}
QUICK_DAMAGE = ("truncated", "flipped chunk")


def record_and_kill(config: Config, seconds: float) -> tuple[Path, float]:
    """Record ``seconds`` while driving, SIGKILL the node; the bag and the model time [s] of the
    last imu message received before the kill."""
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu

    bag = config.workdir / "killed_bag"
    axis = AxisNode(
        config.domain_id,
        config.workdir / "crash_node.log",
        {"record.path": str(bag), "record.flush_period": FLUSH_PERIOD},
    )
    probe = Probe(config.domain_id, "stress_crash")
    try:
        probe.subscribe(Imu, "worktable/imu", keep=stamp_s, depth=2000)
        probe.wait_started(axis, "worktable/imu")
        pub = probe.publisher(TwistStamped, "cmd_vel")
        m = TwistStamped()
        m.header.frame_id = FRAME
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            m.twist.linear.z = 0.05
            pub.publish(m)
            time.sleep(0.01)
        last = probe.got("worktable/imu")[-1][1]
        axis.kill9()
        probe.healthy()
    finally:
        probe.close()
        axis.stop()
    return bag, last


def judge_tool(
    out: Outcome, label: str, tool: str, r: ChildRun, made: Path, defects: tuple[str, ...]
) -> None:
    problem = r.clear_error()
    if tool == "repair" and r.returncode == 0 and not r.traceback:
        try:  # a repair that succeeds must leave a readable bag that keeps something
            kept = len(bagcheck.log_times(made, IMU_TOPIC))
            problem = "" if kept else "exit 0 with no imu message kept"
        except Exception as exc:  # noqa: BLE001 - the mcap reader refusing the result
            problem = f"exit 0 but the result does not read: {exc!r}"[:160]
    out.check(
        label,
        not problem,
        problem or f"exit {r.returncode} in {r.wall_s:.1f} s: {r.message()[:110]}",
        defects,
    )
    out.figures[label] = {
        "exit": r.returncode,
        "wall_s": r.wall_s,
        "killed": r.killed,
        "message": r.message()[:160],
    }


def run(config: Config) -> Outcome:
    out = Outcome("crash")
    bag, last_live = record_and_kill(config, 4.0 if config.quick else 15.0)
    env = local_ros_env(config.domain_id)
    rep = run_bounded(module_argv("ballscrew_ros.cli.bag", "repair", str(bag)), 60.0, env=env)
    out.check(
        "repair after kill -9",
        rep.returncode == 0 and not rep.traceback,
        f"exit {rep.returncode}: {rep.message()[:120]}",
    )
    if rep.returncode != 0:
        return out
    times = bagcheck.log_times(bag, IMU_TOPIC)
    lost = last_live - times[-1] / 1e9
    out.figures.update(
        {
            "model_s_recorded": (times[-1] - times[0]) / 1e9,
            "seconds_lost": lost,
            "repair": rep.message()[:160],
        }
    )
    out.check(
        "at most about one flush period lost",
        lost <= LOST_LIMIT,
        f"{lost:.3f} s of model time lost (≤ {LOST_LIMIT:g} s)",
        timing=True,
    )
    mcap = bagcheck.mcap_file(bag)
    if mcap is None:  # repaired above: log_times read it
        raise FileNotFoundError(f"no .mcap file in {bag}")
    good = bytearray(mcap.read_bytes())
    chunk = _chunk(mcap)
    root = config.workdir / "damaged"
    root.mkdir()
    for tool, (argv, timeout) in TOOLS.items():  # the tools work on the good bag
        made = root / f"good-{tool}"
        r = run_bounded(argv(bag, made), timeout, env=env)
        out.check(
            f"{tool} on the good bag",
            r.returncode == 0,
            f"exit {r.returncode} in {r.wall_s:.1f} s {r.message()[:100]}",
        )
    for n, damage in enumerate(QUICK_DAMAGE if config.quick else DAMAGE):
        make, defects = DAMAGE[damage]
        copy = root / f"copy{n}"
        shutil.copytree(bag, copy, ignore=shutil.ignore_patterns("*.orig"))
        copied = bagcheck.mcap_file(copy)
        assert copied is not None  # a copy of the bag read above
        copied.write_bytes(make(bytearray(good), chunk))
        for tool, (argv, timeout) in TOOLS.items():
            made = root / f"copy{n}-{tool}"
            r = run_bounded(argv(copy, made), timeout, env=env)
            judge_tool(out, f"{tool} {damage}", tool, r, made, defects)
    return out
