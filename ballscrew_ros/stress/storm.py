# SPDX-License-Identifier: Apache-2.0
"""Service and parameter storms: a burst of parallel ``~/reset`` calls, record start/stop
cycles, and rapid valid and invalid parameter sets. Every call must be answered (each is timed),
valid sets accepted and invalid ones refused, and the node's log must show no exception."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

from ballscrew_ros.stress.bagcheck import log_times
from ballscrew_ros.stress.commands import travel
from ballscrew_ros.stress.fuzz import TRAVEL_TOL
from ballscrew_ros.stress.outputs import IMU, joint_positions, watch_outputs
from ballscrew_ros.stress.rig import AxisNode, Probe, wait_until
from ballscrew_ros.stress.runner import Config, Outcome

#: S2 (found by this suite, not in issue 16): a stop shortly after a start can answer "bag ... is
#: not open" (1 in 30 cycles on the pre-fix code)
ANSWER_S = 15.0  # s a call may take before it counts as unanswered
#: (name, value, accepted?) of the parameter storm, cycled
PARAMETER_SETS: list[tuple[str, float | str, bool]] = [
    ("speed_factor", 1.0, True),
    ("speed_factor", -1.0, False),  # outside its range
    ("limits.max_speed", 0.4, True),
    ("speed_factor", "banana", False),  # wrong type
    ("limits.max_speed", math.nan, False),
    ("limits.max_speed", 0.5, True),
    ("publish_rate", 500, False),  # read-only
    ("limits.max_acceleration", 1e9, False),  # outside its range
    ("excitation.frequency", 50.0, True),
    ("excitation.frequency", math.inf, False),
    ("excitation.frequency", 0.0, True),
]


def timed_burst(probe: Probe, srv_type: type, name: str, requests: list[Any]) -> list[float | None]:
    """Send every request at once; the seconds to each answer (None: none within ANSWER_S),
    to within the 10 ms the futures are polled at. Polled, not timed by a done callback: rclpy
    runs the callback of a future answered before the callback was added later, as an executor
    task, so an answer could count as missing (1 of 50 under load)."""
    client = probe.client(srv_type, name)
    t0 = time.monotonic()
    futures = [client.call_async(req) for req in requests]
    answered: dict[int, float] = {}

    def all_answered() -> bool:
        now = time.monotonic() - t0
        answered.update({i: now for i, f in enumerate(futures) if i not in answered and f.done()})
        return len(answered) == len(futures)

    wait_until(all_answered, ANSWER_S)
    return [answered.get(i) for i in range(len(requests))]


def latency(values: list[float | None]) -> dict[str, float | int]:
    got = [v for v in values if v is not None]
    return {
        "answered": len(got),
        "calls": len(values),
        "p50_ms": float(np.percentile(got, 50)) * 1e3 if got else float("nan"),
        "max_ms": max(got) * 1e3 if got else float("nan"),
    }


def set_parameter(probe: Probe, name: str, value: float | str) -> tuple[bool | None, float]:
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    kind = Parameter.Type.from_parameter_value(value)
    req = SetParameters.Request(parameters=[Parameter(name, kind, value).to_parameter_msg()])
    res, dt = probe.call(SetParameters, "/feed_axis/set_parameters", req, ANSWER_S)
    return (None if res is None else bool(res.results[0].successful)), dt


class LimitChange(TypedDict):
    """:func:`limit_change_at_speed`'s figures."""

    changed_at_m: float  # where the limit was set (NaN: never got that far)
    change_accepted: bool | None  # None: no answer
    highest_m: float


def limit_change_at_speed(probe: Probe) -> LimitChange:
    """Drive at full speed towards the far end and, past 0.8 m, set an acceleration limit that
    cannot stop in the travel left (inside its declared range); the highest joint position."""
    from geometry_msgs.msg import TwistStamped

    pub = probe.publisher(TwistStamped, "cmd_vel")
    m = TwistStamped()
    m.twist.linear.z = 0.5
    changed = None
    end = time.monotonic() + 15.0
    while time.monotonic() < end:
        pub.publish(m)
        z = joint_positions(probe)
        if changed is None and z and z[-1] > 0.8:
            changed = (z[-1], set_parameter(probe, "limits.max_acceleration", 1e-6)[0])
            end = time.monotonic() + 3.0
        time.sleep(0.01)
    z = joint_positions(probe)
    return {
        "changed_at_m": changed[0] if changed else float("nan"),
        "change_accepted": changed[1] if changed else None,
        "highest_m": max(z, default=float("nan")),
    }


def imu_per_bag(bags: list[Path]) -> list[int | None]:
    """The imu messages in each bag, read back with the mcap package (None: unreadable)."""
    counts: list[int | None] = []
    for bag in bags:
        try:
            counts.append(len(log_times(bag, "/" + IMU)))
        except Exception:  # any failure to read a bag back is what this counts
            counts.append(None)
    return counts


def run(config: Config) -> Outcome:
    from std_srvs.srv import Trigger

    out = Outcome("storm")
    resets, cycles, sets = (50, 10, 44) if config.quick else (50, 30, 220)
    axis = AxisNode(config.domain_id, config.workdir / "storm_node.log")
    probe = Probe(config.domain_id, "stress_storm")
    bags = [config.workdir / f"bag_{i}" for i in range(cycles)]
    try:
        watch_outputs(probe)
        probe.wait_started(axis, IMU)
        reset = timed_burst(
            probe, Trigger, "/feed_axis/reset", [Trigger.Request() for _ in range(resets)]
        )
        record: list[float | None] = []
        record_failed = []
        for i, bag in enumerate(bags):
            ok, dt = set_parameter(probe, "record.path", str(bag))
            record.append(dt if ok is not None else None)
            for srv in ("start", "stop"):
                res, dt = probe.call(
                    Trigger, f"/feed_axis/record/{srv}", Trigger.Request(), ANSWER_S
                )
                record.append(dt if res is not None else None)
                if res is not None and not res.success:
                    record_failed.append(f"{srv} {i}: {res.message}")
        params: list[float | None] = []
        wrong = []
        for i in range(sets):
            name, value, accept = PARAMETER_SETS[i % len(PARAMETER_SETS)]
            ok, dt = set_parameter(probe, name, value)
            params.append(dt if ok is not None else None)
            if ok is not None and ok != accept:
                wrong.append(f"{name}={value!r} {'accepted' if ok else 'refused'}")
        after = probe.count(IMU, time.monotonic() - 1.0)
        overrun = limit_change_at_speed(probe)
        alive = axis.alive
        probe.healthy()
    finally:
        probe.close()
        axis.stop()
    log = axis.log()
    imu = imu_per_bag(bags)  # finalized: the node's stop waits for its bags
    readable = [n for n in imu if n is not None]
    exceptions = [
        line
        for line in log.splitlines()
        if "Traceback" in line or "Exception" in line or "Error:" in line
    ]
    out.figures.update(
        {
            "reset_burst": latency(reset),
            "record_start_stop": latency(record),
            "parameter_sets": latency(params),
            "imu_after_1s": after,
            # the model runs on through the cycles (a bag of the label alone: it stood still)
            "imu_per_cycle_bag": {
                "min": min(readable, default=0),
                "median": float(np.median(readable)) if readable else 0.0,
            },
            "log_exceptions": len(exceptions),
        }
    )
    lr, lc, lp = latency(reset), latency(record), latency(params)
    out.check(
        "every ~/reset of the burst answered",
        lr["answered"] == resets,
        f"{lr['answered']} of {resets} within {ANSWER_S:g} s (max {lr['max_ms']:.0f} ms)",
        ("D10",),
    )
    out.check(
        "every record start/stop answered and done",
        lc["answered"] == 3 * cycles and not record_failed,
        f"{lc['answered']} of {3 * cycles} answered (max {lc['max_ms']:.0f} ms); "
        f"failed: {record_failed[:2] or 'none'}",
        ("S2",),
    )
    out.check(
        "every record cycle's bag reads back (mcap, CRCs checked)",
        len(readable) == cycles,
        f"{len(readable)} of {cycles}; imu per bag {readable}",
    )
    out.check(
        "every parameter set answered as it should",
        lp["answered"] == sets and not wrong,
        f"{lp['answered']} of {sets} answered (max {lp['max_ms']:.0f} ms); "
        f"wrong: {wrong[:3] or 'none'}",
    )
    out.figures["limit_change_at_speed"] = overrun
    hi = travel()[1]
    out.check(
        "soft travel kept after a limit change at speed",
        overrun["highest_m"] <= hi + TRAVEL_TOL,
        f"max_acceleration := 1e-6 at {overrun['changed_at_m']:.3f} m while at 0.5 m/s "
        f"({'accepted' if overrun['change_accepted'] else 'refused'}): highest "
        f"{overrun['highest_m']:.4f} m, soft limit {hi:.4f} m",
        ("D3",),
    )
    out.check(
        "no exception in the node log",
        not exceptions,
        exceptions[0][:160] if exceptions else "none",
    )
    out.check("node alive and publishing", alive and after > 0, f"imu in the last second: {after}")
    return out
