# SPDX-License-Identifier: Apache-2.0
"""Command fuzz: a random mix of valid and invalid commands on every input the node offers
(cmd_vel and cmd_force; cmd_position, joint_commands, joint_trajectory when it subscribes to them)
at about 2 kHz. Judged: the node stays alive and keeps its imu rate (against a quiet baseline of
the same run), every invalid message sent is counted as rejected in /diagnostics, no output
carries NaN or inf, the model never stops, the nut stays inside the soft travel limits."""

from __future__ import annotations

import random
import time
from collections import Counter
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ballscrew_ros.ros.report import LATE_STAMPS
from ballscrew_ros.stress import commands
from ballscrew_ros.stress.outputs import (
    IMU,
    diagnostics,
    joint_positions,
    last_diag,
    node_inputs,
    node_rate_hz,
    non_finite_outputs,
    watch_outputs,
)
from ballscrew_ros.stress.rig import AxisNode, Probe, wait_until
from ballscrew_ros.stress.runner import Config, Outcome

if TYPE_CHECKING:  # rclpy is imported where a probe starts
    from rclpy.publisher import Publisher

#: what fuzz counts a message by: (topic, variant name, invalid: True, False or None unjudged)
Sent = tuple[str, str, bool | None]

RATE_HZ = 2000.0
BASELINE_S = 3.0
RATE_SHARE = 0.9  # imu rate under fuzz at least this share of the quiet baseline
#: m: joint_states carries the worktable position, the nut position plus the deflection, which
#: reaches ~0.2 mm under the 20 kN the fuzz may apply; an overrun of the servo is far larger
TRAVEL_TOL = 1e-3
#: share of the messages per input (renormalised over the inputs the node offers)
WEIGHTS = {
    "cmd_vel": 0.5,
    "cmd_force": 0.3,
    "cmd_position": 0.1,
    "joint_commands": 0.05,
    "joint_trajectory": 0.05,
}


def run(config: Config) -> Outcome:
    out = Outcome("fuzz")
    seconds = 5.0 if config.quick else 60.0
    axis = AxisNode(config.domain_id, config.workdir / "fuzz_node.log")
    probe = Probe(config.domain_id, "stress_fuzz")
    try:
        watch_outputs(probe)
        probe.wait_started(axis, IMU)
        offered = node_inputs(probe)
        inputs = {
            t: (ty, make) for t, (ty, make) in commands.INPUTS.items() if offered.get(t) == ty
        }
        out.figures["inputs_fuzzed"] = sorted(inputs)
        out.figures["inputs_offered"] = offered
        pubs = {t: probe.publisher(commands.message_class(ty), t) for t, (ty, _) in inputs.items()}
        variants = {t: make() for t, (_, make) in inputs.items()}
        t0 = time.monotonic()
        time.sleep(BASELINE_S)
        base_rate = node_rate_hz(probe, t0, time.monotonic())
        received_base = probe.count(IMU, t0, time.monotonic()) / (time.monotonic() - t0)
        before = last_diag(probe)
        rejected0 = int(before.get("rejected_messages", 0))
        sent, t_start, t_end = fuzz(pubs, variants, seconds, random.Random(15))
        # the diagnostics windows that end inside the fuzz (1 s each), and what arrived here
        fuzz_rate = node_rate_hz(probe, t_start + 1.0, t_end + 0.5)
        received = probe.count(IMU, t_start, t_end) / (t_end - t_start)
        out.figures["imu_received_hz"] = {"quiet": received_base, "fuzz": received}
        # two diagnostics periods for the last rejections to be counted and published
        n_diag = len(diagnostics(probe))
        wait_until(lambda: len(diagnostics(probe)) >= n_diag + 2, 10.0)
        after = last_diag(probe)
        alive_rate = probe.count(IMU, time.monotonic() - 1.0) / 1.0
        probe.healthy()
        judge(
            out,
            axis,
            probe,
            sent,
            t_end - t_start,
            (base_rate, fuzz_rate, alive_rate),
            rejected0,
            after,
            t_start,
        )
    finally:
        probe.close()
        axis.stop()
    return out


def fuzz(
    pubs: Mapping[str, Publisher[Any]],
    variants: Mapping[str, list[commands.Variant]],
    seconds: float,
    rng: random.Random,
) -> tuple[Counter[Sent], float, float]:
    """Publish for ``seconds`` at RATE_HZ; sent counts by (topic, variant), and the window's
    wall start and end."""
    topics = list(pubs)
    weights = [WEIGHTS[t] for t in topics]
    sent: Counter[Sent] = Counter()
    period = 1.0 / RATE_HZ
    start = next_t = time.monotonic()
    end = start + seconds
    while (now := time.monotonic()) < end:
        topic = rng.choices(topics, weights)[0]
        v = rng.choice(variants[topic])
        pubs[topic].publish(v.make(rng))
        sent[(topic, v.name, v.invalid)] += 1
        next_t += period
        if next_t > now:
            time.sleep(next_t - now)
    return sent, start, time.monotonic()


def judge(
    out: Outcome,
    axis: AxisNode,
    probe: Probe,
    sent: Mapping[Sent, int],
    window_s: float,
    rates: tuple[float, float, float],
    rejected0: int,
    after: dict[str, str],
    t_start: float,
) -> None:
    base_rate, fuzz_rate, alive_rate = rates
    total = sum(sent.values())
    invalid = sum(n for (_, _, bad), n in sent.items() if bad)
    unjudged = sum(n for (_, _, bad), n in sent.items() if bad is None)
    rejected = int(after.get("rejected_messages", -1)) - rejected0
    dropped = int(after.get("dropped_commands", 0))
    nan = non_finite_outputs(probe)
    # an ERROR for stamps far behind ROS time is the machine's load (a timing criterion of its
    # own below), not a model error
    errors: list[tuple[int, str]] = []
    late: list[tuple[int, str]] = []
    for lvl, msg, _ in diagnostics(probe, t_start):
        if lvl >= 2:
            (late if LATE_STAMPS in msg else errors).append((lvl, msg))
    log = axis.log()
    lo, hi = commands.travel()
    z = joint_positions(probe)
    out.figures.update(
        {
            "sent": total,
            "send_rate_hz": total / window_s,
            "invalid_sent": invalid,
            "sent_policy_dependent": unjudged,
            "rejected_counted": rejected,
            "dropped_counted": dropped,
            "node_imu_rate_quiet_hz": base_rate,
            "node_imu_rate_fuzz_hz": fuzz_rate,
            "imu_rate_after_hz": alive_rate,
            "non_finite_messages": nan,
            "model_errors": len(errors),
            "travel_m": [min(z, default=float("nan")), max(z, default=float("nan"))],
            "soft_limits_m": [lo, hi],
            "sent_by_variant": {f"{t} {name}": n for (t, name, _), n in sorted(sent.items())},
        }
    )
    out.check(
        "node alive",
        axis.alive and alive_rate > 0,
        f"running: {axis.alive}, imu {alive_rate:.0f} Hz after the fuzz",
    )
    out.check(
        "imu rate kept",
        fuzz_rate >= RATE_SHARE * base_rate,
        f"{fuzz_rate:.0f} Hz under fuzz vs {base_rate:.0f} Hz quiet (≥ {RATE_SHARE:.0%})",
        ("D1",),
        timing=True,
    )
    # every invalid one rejected and counted; of the policy-dependent ones (the node's choice,
    # e.g. a target past the travel) any number may be, and no valid one
    out.check(
        "every invalid message counted",
        invalid <= rejected <= invalid + unjudged,
        f"{invalid} invalid sent, {rejected} rejected in /diagnostics "
        f"(+ up to {unjudged} policy-dependent; {dropped} dropped counted)",
        ("D1", "D10"),
    )
    out.check(
        "no NaN/inf in any output",
        sum(nan.values()) == 0,
        ", ".join(f"{t} {n}" for t, n in nan.items() if n) or "none",
        ("D2",),
    )
    out.check(
        "no model error",
        not errors and "model stopped" not in log,
        errors[0][1][:160] if errors else "none",
        ("D21",),
    )
    out.check(
        "stamps kept up with ROS time", not late, late[0][1][:160] if late else "none", timing=True
    )
    out.check(
        "travel inside the soft limits",
        bool(z) and lo - TRAVEL_TOL <= min(z) and max(z) <= hi + TRAVEL_TOL,
        f"joint position {min(z, default=0):.4f}..{max(z, default=0):.4f} m in "
        f"[{lo:.4f}, {hi:.4f}] m",
        ("D21",),
    )
