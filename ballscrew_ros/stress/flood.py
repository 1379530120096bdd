# SPDX-License-Identifier: Apache-2.0
"""Flood: cmd_vel, valid or NaN, as fast as one publisher can or at a set rate, measured against
a quiet window of the same run (:func:`flood`). The experiment (:func:`run`) floods valid
commands for 20 s and judges the node's output rate (its model RTF × the output rate), its tick
interval p99 (from /diagnostics) and the growth of its resident memory; ``ballscrew-bench
flood`` floods NaN commands at a rate and prints the same figures.

The experiment's node runs with a real-time simulation thread (``thread_priority`` 50,
SCHED_FIFO, as a ros2_control controller manager runs its loop): the flooding publisher and the
node's DDS threads keep both cores of a small machine busy, and a thread with normal scheduling
is then woken late. Where the priority is refused (no CAP_SYS_NICE or rtprio limit), the rate and
tick criteria depend on the machine's load and are tagged so."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ballscrew_ros.stress.commands import FRAME
from ballscrew_ros.stress.outputs import DIAG, IMU, watch_diagnostics
from ballscrew_ros.stress.rig import AxisNode, Probe, diag_values
from ballscrew_ros.stress.runner import Config, Outcome

#: S1 (found by this suite, not in issue 16): under a flood of valid commands the executor
#: thread's per-message work starved the simulation thread (one GIL); then, with the commands
#: polled, the saturated cores woke it late
QUIET_S = 3.0
THREAD_PRIORITY = 50
RATE_SHARE = 0.9  # output rate under the flood at least this share of the quiet one
TICK_P99_MS = 5.0  # tick p99 under the flood within max(this, 2 × the quiet p99)
RSS_GROWTH_MB = 20.0
OUTPUT_HZ = 1000.0  # the node's imu rate at RTF 1
#: s from the start of a window to its first /diagnostics (each one reports the period before
#: it; diagnostics_period is 1 s)
DIAG_LAG = 1.0
BURST = 0.01  # s between the bursts of a flood at a set rate


def valid_command(msg: Any, k: int) -> None:
    """A stamped velocity command, its sign alternating (the table goes nowhere)."""
    msg.header.frame_id = FRAME
    msg.twist.linear.z = 0.2 if k % 2 else -0.2
    t = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = t // 10**9, t % 10**9


def nan_command(msg: Any, k: int) -> None:
    """A command the node must reject (and count in rejected_messages)."""
    msg.twist.linear.z = math.nan


COMMANDS: dict[str, Callable[[Any, int], None]] = {"valid": valid_command, "nan": nan_command}


@dataclass
class Window:
    """What the node reported, and this probe received, over a window of the run."""

    rtf: float  # mean model RTF of the window's /diagnostics
    tick_p99_ms: float  # their worst tick-interval p99
    rejected: int  # commands the node refused in the window
    lost: int  # and those it counted lost (gaps in the sequence numbers)
    received_imu_hz: float

    @property
    def node_imu_hz(self) -> float:
        """The node's own output rate: one imu per output period of model time."""
        return OUTPUT_HZ * self.rtf


@dataclass
class Flood:
    quiet: Window
    flooded: Window
    sent: int
    send_rate_hz: float
    rss_mb: tuple[float, float]  # the node's, before and after the flood
    scheduling: str  # its simulation thread's, as /diagnostics reports it

    @property
    def rtf_ratio(self) -> float:
        return self.flooded.rtf / self.quiet.rtf if self.quiet.rtf > 0 else math.nan


def window(probe: Probe, since: float, until: float) -> Window:
    """The figures of [since, until): the /diagnostics that report only periods inside it, and
    the rejected and lost commands they counted past the one before them."""
    diags = [(t, diag_values(m)) for t, m in probe.got(DIAG)]
    before = [v for t, v in diags if t < since + DIAG_LAG]
    inside = [v for t, v in diags if since + DIAG_LAG <= t <= until]
    first = before[-1] if before else {}
    last = inside[-1] if inside else first

    def counted(key: str) -> int:
        return int(last.get(key, 0)) - int(first.get(key, 0))

    rtf = [float(v.get("rtf", "nan")) for v in inside]
    return Window(
        rtf=sum(rtf) / len(rtf) if rtf else math.nan,
        tick_p99_ms=max(
            (float(v.get("tick_interval_p99_ms", "nan")) for v in inside), default=math.nan
        ),
        rejected=counted("rejected_messages"),
        lost=counted("lost_commands"),
        received_imu_hz=probe.count(IMU, since, until) / (until - since),
    )


def send(pub: Any, command: Callable[[Any, int], None], rate: float | None, seconds: float) -> int:
    """Publish ``command`` messages for ``seconds``: at ``rate`` Hz in bursts every BURST s, or
    (None) as fast as this thread can; how many."""
    from geometry_msgs.msg import TwistStamped

    msg = TwistStamped()
    sent, start = 0, time.monotonic()
    while (now := time.monotonic()) < start + seconds:
        due = sent + 1 if rate is None else int((now - start) * rate)
        while sent < due:
            command(msg, sent)
            pub.publish(msg)
            sent += 1
        if rate is not None:
            time.sleep(BURST)
    return sent


def flood(
    axis: AxisNode,
    probe: Probe,
    command: str,
    rate: float | None,
    seconds: float,
    quiet_s: float = QUIET_S,
) -> Flood:
    """Once the node runs, ``quiet_s`` quietly (its first second skipped: discovery settling),
    then ``seconds`` of ``command`` (a key of COMMANDS) at ``rate`` Hz (None: as fast as one
    publisher can)."""
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu

    # the flooder's process watches only what the figures need (imu as bytes, unparsed, and
    # /diagnostics): a subscriber to every output at 1 kHz would take from the flood the core
    # it shares with the node
    probe.subscribe(Imu, IMU, keep=False, raw=True)
    watch_diagnostics(probe)
    probe.wait_started(axis, IMU)
    pub = probe.publisher(TwistStamped, "cmd_vel")
    t0 = time.monotonic()
    time.sleep(quiet_s)
    rss0 = axis.rss_mb()
    start = time.monotonic()
    sent = send(pub, COMMANDS[command], rate, seconds)
    end = time.monotonic()
    rss1 = axis.rss_mb()
    probe.healthy()
    diag = probe.got(DIAG)
    return Flood(
        quiet=window(probe, t0 + 1.0, start),
        flooded=window(probe, start, end),
        sent=sent,
        send_rate_hz=sent / (end - start),
        rss_mb=(rss0, rss1),
        scheduling=diag_values(diag[-1][1]).get("scheduling", "?") if diag else "?",
    )


def run(config: Config) -> Outcome:
    out = Outcome("flood")
    axis = AxisNode(
        config.domain_id, config.workdir / "flood_node.log", {"thread_priority": THREAD_PRIORITY}
    )
    probe = Probe(config.domain_id, "stress_flood")
    try:
        f = flood(axis, probe, "valid", None, 3.0 if config.quick else 20.0)
        quiet, flooded = f.quiet, f.flooded
        rss0, rss1 = f.rss_mb
        # at SCHED_FIFO a late tick is issue 15's S1; at normal priority the machine's load
        tag = ("S1",) if f.scheduling.startswith("SCHED_FIFO") else ()
        out.figures.update(
            {
                "scheduling": f.scheduling,
                "sent": f.sent,
                "send_rate_hz": f.send_rate_hz,
                "node_imu_rate_hz": {"quiet": quiet.node_imu_hz, "flood": flooded.node_imu_hz},
                "tick_p99_ms": {"quiet": quiet.tick_p99_ms, "flood": flooded.tick_p99_ms},
                "imu_received_hz_flood": flooded.received_imu_hz,
                "rss_mb": {"before": rss0, "after": rss1, "growth": rss1 - rss0},
            }
        )
        out.check("node alive", axis.alive, f"running: {axis.alive}")
        out.check(
            "output rate kept",
            flooded.node_imu_hz >= RATE_SHARE * quiet.node_imu_hz,
            f"{flooded.node_imu_hz:.0f} Hz under the flood vs {quiet.node_imu_hz:.0f} Hz "
            f"quiet (≥ {RATE_SHARE:.0%}; {f.scheduling})",
            tag,
            timing=True,
        )
        limit = max(TICK_P99_MS, 2.0 * quiet.tick_p99_ms)
        out.check(
            "tick p99 bounded",
            flooded.tick_p99_ms <= limit,
            f"{flooded.tick_p99_ms:.2f} ms under the flood (≤ {limit:.2f} ms; quiet "
            f"{quiet.tick_p99_ms:.2f}; {f.scheduling})",
            tag,
            timing=True,
        )
        out.check(
            "memory bounded",
            rss1 - rss0 <= RSS_GROWTH_MB,
            f"RSS {rss0:.0f} → {rss1:.0f} MB (≤ +{RSS_GROWTH_MB:g} MB)",
        )
    finally:
        probe.close()
        axis.stop()
    return out
