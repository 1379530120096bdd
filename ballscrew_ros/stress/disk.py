# SPDX-License-Identifier: Apache-2.0
"""Disk full and read-only: the node recording into a small tmpfs that fills up, and asked to
record into a read-only folder. The simulation must go on, the error must be said once (in the
log, and /diagnostics must leave OK), and what was written before the disk filled must be
readable after `ballscrew-bag repair`. Needs mount(2) (root, or a user namespace); the parts that
cannot mount are skipped with the reason."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.stress import bagcheck
from ballscrew_ros.stress.children import module_argv, run_bounded
from ballscrew_ros.stress.commands import FRAME
from ballscrew_ros.stress.outputs import IMU, diagnostics, node_rate_hz, watch_outputs
from ballscrew_ros.stress.rig import AxisNode, Probe, wait_until
from ballscrew_ros.stress.runner import Config, Outcome

#: the bag writer refuses to start with less than 4 MiB free, so the tmpfs is larger and a filler
#: file written once the recording runs leaves it LEAVE_FREE: the disk fills during the recording
TMPFS_SIZE = "8m"
LEAVE_FREE = 256 * 1024
FILL_TIMEOUT = 30.0
AFTER_FULL_S = 4.0
RECORD_PROBLEM = re.compile(r"\[(WARN|ERROR)\].*(record|bag|space)", re.IGNORECASE)


def mount_tmpfs(where: Path, options: str) -> str:
    """Mount a tmpfs at ``where``; '' or why it could not."""
    where.mkdir(parents=True, exist_ok=True)
    try:
        r = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)],
            capture_output=True,
            text=True,
            timeout=20,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"mount failed: {exc}"
    return "" if r.returncode == 0 else f"mount -t tmpfs not allowed here: {r.stderr.strip()}"


def umount(where: Path) -> None:
    subprocess.run(["umount", "-l", str(where)], capture_output=True, timeout=20, check=False)


def free_bytes(where: Path) -> int:
    st = os.statvfs(where)
    return st.f_bavail * st.f_frsize


def problem_lines(log: str) -> list[str]:
    return [line for line in log.splitlines() if RECORD_PROBLEM.search(line)]


def record_failed(probe: Probe) -> bool:
    """The node's last /diagnostics reports a recording error (the disk is full for it)."""
    d = diagnostics(probe)
    return bool(d) and d[-1][2].get("record_error", "none") != "none"


def drive(probe: Probe) -> Callable[[], None]:
    from geometry_msgs.msg import TwistStamped

    pub = probe.publisher(TwistStamped, "cmd_vel")
    m = TwistStamped()
    m.header.frame_id = FRAME
    m.twist.linear.z = 0.05
    return lambda: pub.publish(m)


def disk_full(config: Config, out: Outcome) -> None:
    where = config.workdir / "full"
    why = mount_tmpfs(where, f"size={TMPFS_SIZE}")
    if why:
        out.skipped += f"disk full: {why}. "
        return
    try:
        bag = where / "bag"
        axis = AxisNode(
            config.domain_id, config.workdir / "full_node.log", {"record.path": str(bag)}
        )
        probe = Probe(config.domain_id, "stress_disk_full")
        try:
            watch_outputs(probe)
            probe.wait_started(axis, IMU)
            send = drive(probe)
            time.sleep(3.0)  # a quiet rate before the fill
            (where / "filler").write_bytes(bytes(max(0, free_bytes(where) - LEAVE_FREE)))
            t0 = time.monotonic()

            def filled() -> bool:  # sending all the while
                send()
                return free_bytes(where) < 8192 or record_failed(probe)

            def sending() -> bool:
                send()
                return False

            full = wait_until(filled, FILL_TIMEOUT)
            t_full = time.monotonic()
            before_rate = node_rate_hz(probe, t0 - 3.0, t_full)
            log_at_full = len(problem_lines(axis.log()))
            wait_until(sending, AFTER_FULL_S)
            after_rate = node_rate_hz(probe, t_full + 1.5, time.monotonic())
            said = problem_lines(axis.log())
            late = diagnostics(probe, t_full + 1.5)
            alive = axis.alive
            probe.healthy()
        finally:
            probe.close()
            code = axis.stop()
        copy = config.workdir / "full_bag_copy"
        if bag.is_dir():
            shutil.copytree(bag, copy)
    finally:
        umount(where)
    if not copy.is_dir():
        out.check(
            "recording started",
            False,
            f"no bag at {bag.name}: {(problem_lines(axis.log()) or ['no log line'])[0][:160]}",
        )
        return
    rep = run_bounded(
        module_argv("ballscrew_ros.cli.bag", "repair", str(copy)),
        60.0,
        env=local_ros_env(config.domain_id),
    )
    kept: int | str
    try:
        kept = len(bagcheck.log_times(copy, "/worktable/imu"))
    except Exception as exc:  # noqa: BLE001 - what the reader says about the result is the figure
        kept = f"unreadable: {exc!r}"[:120]
    out.figures["disk_full"] = {
        "filled": full,
        "imu_rate_before_hz": before_rate,
        "imu_rate_after_hz": after_rate,
        "problem_log_lines": len(said),
        "problem_log_lines_at_full": log_at_full,
        "diagnostics_after": [
            (lvl, msg[:80], v.get("record_error", "")[:80]) for lvl, msg, v in late[-1:]
        ],
        "node_exit": code,
        "repair_exit": rep.returncode,
        "imu_kept": kept,
    }
    out.check("disk filled", full, f"{TMPFS_SIZE} tmpfs full: {full}")
    out.check(
        "simulation goes on with the disk full",
        alive and after_rate > 0,
        f"running: {alive}, node rate {after_rate:.0f} Hz after the disk filled",
    )
    out.check(
        "node rate kept with the disk full",
        after_rate > 0.5 * before_rate,
        f"node rate {before_rate:.0f} Hz before, {after_rate:.0f} Hz after the disk filled "
        "(≥ 50 %)",
        timing=True,
    )
    out.check(
        "the error said once while running",
        len(said) == 1,
        f"{len(said)} warning/error lines about the recording before stop: "
        f"{said[0][:100] if said else 'none'}",
        ("D9",),
    )
    said_there = [
        (lvl, msg)
        for lvl, msg, _ in late
        if lvl >= 1 and re.search(r"record|bag|disk", msg, re.IGNORECASE)
    ]
    out.check(
        "/diagnostics warns about the recording",
        bool(late) and len(said_there) == len(late),
        f"after the fill: {[(lvl, msg[:60]) for lvl, msg, _ in late[-2:]]}",
        ("D9",),
    )
    out.check(
        "what was written is readable after repair",
        rep.returncode == 0 and isinstance(kept, int) and kept > 0,
        f"repair exit {rep.returncode}, {kept} imu messages read back",
    )


def read_only(config: Config, out: Outcome) -> None:
    from std_srvs.srv import Trigger

    where = config.workdir / "ro"
    why = mount_tmpfs(where, "ro,size=16m")
    if why:
        out.skipped += f"read-only: {why}. "
        return
    try:
        axis = AxisNode(
            config.domain_id, config.workdir / "ro_node.log", {"record.path": str(where / "bag")}
        )
        probe = Probe(config.domain_id, "stress_disk_ro")
        try:
            watch_outputs(probe)
            probe.wait_started(axis, IMU)
            res, _ = probe.call(Trigger, "/feed_axis/record/start", Trigger.Request())
            t0 = time.monotonic()
            time.sleep(2.0)
            rate = probe.count(IMU, t0) / (time.monotonic() - t0)
            said = problem_lines(axis.log())
            alive = axis.alive
            probe.healthy()
        finally:
            probe.close()
            axis.stop()
    finally:
        umount(where)
    out.figures["read_only"] = {
        "imu_rate_hz": rate,
        "problem_log_lines": len(said),
        "record_start": [res.success, res.message[:120]] if res else None,
    }
    out.check(
        "simulation runs with a read-only record.path", alive and rate > 0, f"imu {rate:.0f} Hz"
    )
    out.check(
        "the read-only error said once",
        len(said) == 1,
        f"{len(said)} lines: {said[0][:120] if said else 'none'}",
    )
    out.check(
        "~/record/start refuses with a reason",
        res is not None and not res.success and bool(res.message),
        f"{res.message[:120] if res else 'no answer'}",
    )
    named = res is not None and re.search(r"read-only|permission", res.message, re.IGNORECASE)
    out.check(
        "the reason names the read-only folder",
        bool(named),
        f"{res.message[:120] if res else 'no answer'}",
    )


def run(config: Config) -> Outcome:
    out = Outcome("disk")
    disk_full(config, out)
    read_only(config, out)
    out.skipped = out.skipped.strip()
    return out
