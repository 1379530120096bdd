# SPDX-License-Identifier: Apache-2.0
"""Soak: the node recording for ``--soak-minutes`` (10 by default) at 1 kHz, driven with a
triangular feed (±0.1 m/s, reversing every 2 s) under a 5 kN axial load. Figures: the slope of
the node's resident memory (least squares after the first fifth), the worst model RTF of a
/diagnostics window, the imu messages in the bag (read back with the mcap reader) against the
recorded model time, and the share of imu log times on the 1 ms grid."""

from __future__ import annotations

import time

import numpy as np

from ballscrew_ros.stress import bagcheck
from ballscrew_ros.stress.commands import FRAME
from ballscrew_ros.stress.outputs import DIAG, IMU, watch_outputs
from ballscrew_ros.stress.rig import AxisNode, Probe, diag_values
from ballscrew_ros.stress.runner import Config, Outcome

FEED = 0.1  # m/s
HALF_PERIOD = 2.0  # s between reversals
LOAD = 5000.0  # N axial
SLOPE_MB_MIN = 0.05  # resident memory slope limit (a 1 h soak stays within 3 MB)
MIN_FIT_S = 120.0  # the slope is judged only over a fit window this long
RTF_MIN = 0.9  # the node's own "behind real time" threshold


def run(config: Config) -> Outcome:
    from geometry_msgs.msg import TwistStamped, WrenchStamped

    out = Outcome("soak")
    seconds = 20.0 if config.quick else 60.0 * config.soak_minutes
    bag = config.workdir / "soak_bag"
    axis = AxisNode(config.domain_id, config.workdir / "soak_node.log", {"record.path": str(bag)})
    probe = Probe(config.domain_id, "stress_soak")
    rss: list[tuple[float, float]] = []
    try:
        watch_outputs(probe)
        probe.wait_started(axis, IMU)
        vel = probe.publisher(TwistStamped, "cmd_vel")
        force = probe.publisher(WrenchStamped, "cmd_force")
        cmd, load = TwistStamped(), WrenchStamped()
        cmd.header.frame_id = load.header.frame_id = FRAME
        load.wrench.force.z = LOAD
        force.publish(load)
        start = next_t = time.monotonic()
        next_rss = start
        while (now := time.monotonic()) < start + seconds:
            phase = int((now - start) / HALF_PERIOD) % 2
            cmd.twist.linear.z = FEED if phase == 0 else -FEED
            vel.publish(cmd)  # zero stamp: "now" for the node
            if now >= next_rss:
                rss.append((now - start, axis.rss_mb()))
                force.publish(load)
                next_rss += 1.0
            next_t += 1e-3
            if next_t > now:
                time.sleep(next_t - now)
        rtf = [
            float(diag_values(m)["rtf"])
            for t, m in probe.got(DIAG, start + 2.0)
            if "rtf" in diag_values(m)
        ]
        probe.healthy()
    finally:
        probe.close()
        code = axis.stop()
    from sensor_msgs.msg import Imu

    times = bagcheck.log_times(bag, "/worktable/imu")
    stamps = bagcheck.log_times(bag, "/worktable/imu", header_stamps=Imu)
    t = np.array([x for x, _ in rss])
    m = np.array([y for _, y in rss])
    fit = t >= 0.2 * seconds
    slope = float(np.polyfit(t[fit] / 60.0, m[fit], 1)[0]) if fit.sum() >= 3 else float("nan")
    span = (times[-1] - times[0]) / 1e6 + 1 if times else 0
    out.figures.update(
        {
            "minutes": seconds / 60.0,
            "rss_mb": {"start": m[0], "end": m[-1]},
            "rss_slope_mb_min": slope,
            "fit_window_s": float(t[fit][-1] - t[fit][0]),
            "rtf_min": min(rtf, default=float("nan")),
            "rtf_mean": float(np.mean(rtf)) if rtf else 0,
            "imu_in_bag": len(times),
            "imu_expected": round(span),
            "imu_log_times_on_1ms_grid": bagcheck.grid_share(times),
            "imu_stamps_on_1ms_grid": bagcheck.grid_share(stamps),
            "node_exit": code,
        }
    )
    window = float(t[fit][-1] - t[fit][0])
    if window >= MIN_FIT_S:
        out.check(
            "memory flat while recording",
            slope <= SLOPE_MB_MIN,
            f"{slope:.3f} MB/min over {window / 60:.1f} min (≤ {SLOPE_MB_MIN})",
            ("D13",),
        )
    else:
        out.figures["rss_slope_note"] = (
            f"not judged: a {window:.0f} s fit window cannot resolve {SLOPE_MB_MIN} MB/min"
        )
    out.check(
        "real time kept",
        bool(rtf) and min(rtf) >= RTF_MIN,
        f"worst RTF {min(rtf, default=0):.3f} (≥ {RTF_MIN}; this depends on the machine's load)",
        timing=True,
    )
    out.check(
        "every imu period in the bag",
        bool(times) and len(times) == round(span),
        f"{len(times)} imu messages for {round(span)} output periods recorded",
    )
    on_grid = min(bagcheck.grid_share(times), bagcheck.grid_share(stamps))
    out.check(
        "imu stamps on the 1 ms grid",
        on_grid == 1.0,
        f"{bagcheck.grid_share(stamps):.1%} of the header stamps, "
        f"{bagcheck.grid_share(times):.1%} of the log times on the grid",
        ("D12",),
    )
    out.check("bag finalized on SIGINT", code == 0, f"node exit {code}")
    return out
