# SPDX-License-Identifier: Apache-2.0
"""Two axes in one domain, namespaced /x_axis and /y_axis, both publishing /clock: each must
follow only its own commands (x driven forward, y backward), each command topic must have only its
own axis as subscriber, the two must not share frames or joint names, and since /clock is
global, both must say (diagnostics WARN) that another axis publishes it too."""

from __future__ import annotations

import time

import numpy as np

from ballscrew_ros.stress.outputs import topic_in
from ballscrew_ros.stress.rig import AxisNode, Probe, wait_for
from ballscrew_ros.stress.runner import Config, Outcome

AXES = {"/x_axis": 0.1, "/y_axis": -0.1}  # namespace → commanded feed [m/s]
DRIVE_S = 3.0
TOLERANCE = 0.01  # m/s on the settled joint velocity


def run(config: Config) -> Outcome:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    out = Outcome("namespaces")
    axes = {
        ns: AxisNode(
            config.domain_id,
            config.workdir / f"{ns.strip('/')}.log",
            {"publish_clock": True},
            namespace=ns,
        )
        for ns in AXES
    }
    probe = Probe(config.domain_id, "stress_namespaces")
    try:
        for ns in AXES:
            probe.subscribe(
                JointState,
                topic_in(ns, "joint_states"),
                keep=lambda m: (m.velocity[0], tuple(m.name)),
            )
            probe.subscribe(
                PoseStamped, topic_in(ns, "worktable/pose"), keep=lambda m: m.header.frame_id
            )
        probe.subscribe(
            DiagnosticArray,
            "/diagnostics",
            keep=lambda m: [
                (s.name, ord(s.level) if isinstance(s.level, bytes) else s.level, s.message)
                for s in m.status
            ],
        )
        for ns, axis in axes.items():
            probe.wait_started(axis, topic_in(ns, "joint_states"))
        clocks = sorted(
            t
            for t, types in probe.node.get_topic_names_and_types()
            if "rosgraph_msgs/msg/Clock" in types
        )
        for topic in clocks:
            probe.subscribe(Clock, topic, keep=lambda m: m.clock.sec * 10**9 + m.clock.nanosec)
        pubs = {ns: probe.publisher(TwistStamped, topic_in(ns, "cmd_vel")) for ns in AXES}
        subscribers = {ns: probe.node.count_subscribers(topic_in(ns, "cmd_vel")) for ns in AXES}
        start = time.monotonic()
        while time.monotonic() < start + DRIVE_S:
            for ns, pub in pubs.items():
                m = TwistStamped()
                m.twist.linear.z = AXES[ns]
                pub.publish(m)
            time.sleep(0.01)
        settled = time.monotonic() - 0.5
        wait_for(
            lambda: all(probe.count(topic_in(ns, "joint_states"), settled) for ns in AXES),
            "joint states of both axes",
            10.0,
        )
        probe.healthy()
        velocity = {
            ns: float(
                np.mean([v for _, (v, _) in probe.got(topic_in(ns, "joint_states"), settled)])
            )
            for ns in AXES
        }
        frames = {
            ns: sorted({f for _, f in probe.got(topic_in(ns, "worktable/pose"))}) for ns in AXES
        }
        joints = {
            ns: sorted(
                {n for _, (_, names) in probe.got(topic_in(ns, "joint_states")) for n in names}
            )
            for ns in AXES
        }
        backward = {}
        for topic in clocks:
            t = np.array([x for _, x in probe.got(topic)], dtype=np.int64)
            backward[topic] = int(np.sum(np.diff(t) < 0)) if t.size > 1 else 0
        said = {
            ns: any(
                ns.strip("/") in name and level >= 1 and "/clock" in text
                for _, statuses in probe.got("/diagnostics")
                for name, level, text in statuses
            )
            for ns in AXES
        }
        alive = all(a.alive for a in axes.values())
    finally:
        probe.close()
        for a in axes.values():
            a.stop()
    out.figures.update(
        {
            "velocity_m_s": velocity,
            "commanded_m_s": AXES,
            "cmd_vel_subscribers": subscribers,
            "frames": frames,
            "joint_names": joints,
            "clock_topics": clocks,
            "clock_backward_steps": backward,
            "second_clock_said": said,
        }
    )
    out.check(
        "each axis follows only its own commands",
        all(abs(velocity[ns] - v) <= TOLERANCE for ns, v in AXES.items()),
        ", ".join(f"{ns} {velocity[ns]:+.4f} m/s (commanded {v:+.2f})" for ns, v in AXES.items()),
    )
    out.check(
        "one subscriber per command topic",
        all(n == 1 for n in subscribers.values()),
        str(subscribers),
    )
    flat = [f for ns in AXES for f in frames[ns] + joints[ns]]
    out.check(
        "no shared frame or joint name",
        len(flat) == len(set(flat)),
        f"frames {frames}, joints {joints}",
        ("D11",),
    )
    # /clock is global by design (every use_sim_time node reads it): two axes that both publish
    # it interleave (the backward steps above); what the node owes is to say so, on both axes
    out.check(
        "a second /clock publisher is said (WARN on both axes)",
        all(said.values()),
        f"{said}; backward steps {backward or 'no clock topic'}",
        ("D11",),
    )
    out.check("both axes alive", alive, f"running: {alive}")
    return out
