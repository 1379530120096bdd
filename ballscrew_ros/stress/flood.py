# SPDX-License-Identifier: Apache-2.0
"""Flood: valid cmd_vel as fast as one publisher can for 20 s. Judged against a quiet window of
the same run: the node's output rate (its model RTF × the output rate), its tick interval p99
(from /diagnostics) and the growth of its resident memory.

The node runs with a real-time simulation thread (``thread_priority`` 50, SCHED_FIFO, as a
ros2_control controller manager runs its loop): the flooding publisher and the node's DDS
threads keep both cores of a small machine busy, and a thread with normal scheduling is then
woken late. Where the priority is refused (no CAP_SYS_NICE or rtprio limit), the rate and tick
criteria depend on the machine's load and are tagged so."""

from __future__ import annotations

import time

from ballscrew_ros.stress.commands import FRAME
from ballscrew_ros.stress.outputs import DIAG, IMU, node_rate_hz, watch_diagnostics
from ballscrew_ros.stress.rig import AxisNode, Probe, diag_values
from ballscrew_ros.stress.runner import Config, Outcome

#: S1 (found by this suite, not in issue 16): under a flood of valid commands the executor
#: thread's per-message work starved the simulation thread (one GIL); then, with the commands
#: polled, the saturated cores woke it late
QUIET_S = 3.0
THREAD_PRIORITY = 50
RATE_SHARE = 0.9       # output rate under the flood at least this share of the quiet one
TICK_P99_MS = 5.0      # tick p99 under the flood within max(this, 2 × the quiet p99)
RSS_GROWTH_MB = 20.0


def tick_p99(probe: Probe, since: float, until: float) -> float:
    """The worst tick-interval p99 [ms] of the /diagnostics windows in [since, until)."""
    values = [float(diag_values(m).get("tick_interval_p99_ms", "nan"))
              for t, m in probe.got(DIAG, since) if t < until]
    return max(values, default=float("nan"))


def run(config: Config) -> Outcome:
    from geometry_msgs.msg import TwistStamped
    out = Outcome("flood")
    seconds = 3.0 if config.quick else 20.0
    axis = AxisNode(config.domain_id, config.workdir / "flood_node.log",
                    {"thread_priority": THREAD_PRIORITY})
    probe = Probe(config.domain_id, "stress_flood")
    try:
        # the flooder's process watches only what the figures need (imu as bytes, unparsed,
        # and /diagnostics): the fuzz checks every output; here a subscriber to all of them at
        # 1 kHz would take from the flood the core it shares with the node
        from sensor_msgs.msg import Imu
        probe.subscribe(Imu, IMU, keep=False, raw=True)
        watch_diagnostics(probe)
        probe.wait_started(axis, IMU)
        pub = probe.publisher(TwistStamped, "cmd_vel")
        t0 = time.monotonic()
        time.sleep(QUIET_S)
        quiet = (node_rate_hz(probe, t0 + 1.0, time.monotonic()),
                 tick_p99(probe, t0 + 1.0, time.monotonic()))
        rss0 = axis.rss_mb()
        sent, start = 0, time.monotonic()
        msg = TwistStamped()
        msg.header.frame_id = FRAME
        while time.monotonic() < start + seconds:
            msg.twist.linear.z = 0.2 if sent % 2 else -0.2
            t = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = t // 10**9, t % 10**9
            pub.publish(msg)
            sent += 1
        end = time.monotonic()
        rss1 = axis.rss_mb()
        time.sleep(1.5)   # the diagnostics window that closes the flood
        flood = (node_rate_hz(probe, start + 1.0, end + 1.0),
                 tick_p99(probe, start + 1.0, end + 1.0))
        probe.healthy()
        diag = probe.got(DIAG)
        scheduling = diag_values(diag[-1][1]).get("scheduling", "?") if diag else "?"
        # at SCHED_FIFO a late tick is issue 15's S1; at normal priority the machine's load
        tag = ("S1",) if scheduling.startswith("SCHED_FIFO") else ()
        out.figures.update({
            "scheduling": scheduling,
            "sent": sent, "send_rate_hz": sent / (end - start),
            "node_imu_rate_hz": {"quiet": quiet[0], "flood": flood[0]},
            "tick_p99_ms": {"quiet": quiet[1], "flood": flood[1]},
            "imu_received_hz_flood": probe.count(IMU, start, end) / (end - start),
            "rss_mb": {"before": rss0, "after": rss1, "growth": rss1 - rss0}})
        out.check("node alive", axis.alive, f"running: {axis.alive}")
        out.check("output rate kept", flood[0] >= RATE_SHARE * quiet[0],
                  f"{flood[0]:.0f} Hz under the flood vs {quiet[0]:.0f} Hz quiet "
                  f"(≥ {RATE_SHARE:.0%}; {scheduling})", tag, timing=True)
        limit = max(TICK_P99_MS, 2.0 * quiet[1])
        out.check("tick p99 bounded", flood[1] <= limit,
                  f"{flood[1]:.2f} ms under the flood (≤ {limit:.2f} ms; quiet {quiet[1]:.2f}; "
                  f"{scheduling})", tag, timing=True)
        out.check("memory bounded", rss1 - rss0 <= RSS_GROWTH_MB,
                  f"RSS {rss0:.0f} → {rss1:.0f} MB (≤ +{RSS_GROWTH_MB:g} MB)")
    finally:
        probe.close()
        axis.stop()
    return out
