# SPDX-License-Identifier: Apache-2.0
"""servo/state and the servo keys of /diagnostics of a real node in drive.model = servo (issue
20 item 4; domain offset 50): a 10 mm positions-only move against a 3 N·m torque limit makes
the velocity loop saturate; the topic's torque is the motor joint's effort, its current the
torque / K_t, its following error worktable/following_error's; the bag is read back with
rosbags (not the project's reader) and ballscrew-replay reproduces the topic exactly. The
saturation's physics and the report's WARN are tested in-process: test/axis/test_driver_servo.py."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from node_harness import AxisProcess, Probe, diag_values, move_and_settle
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from ballscrew_ros.axis.outputs import SERVO_STATE
from ballscrew_ros.params import load_params
from ballscrew_ros.replay import replay

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TORQUE_LIMIT = 3.0  # N·m: below what a 10 mm move in 0.1 s asks at its start
TOPICS = ("/servo/state", "/joint_states", "/worktable/following_error", "/diagnostics")


def _read(bag) -> dict[str, list[tuple[int, object]]]:
    """(log time, message) per topic, deserialized by rosbags."""
    out: dict[str, list[tuple[int, object]]] = {t: [] for t in TOPICS}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, t_ns, raw in reader.messages(connections=conns):
            out[conn.topic].append((t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def test_servo_state_topic_and_diagnostics(tmp_path):
    domain_id = domain(50)
    bag = tmp_path / "bag"
    # servo.cycle 0.5 ms: a multiple of the harness' coarse Newmark step (0.1 ms)
    proc = AxisProcess(
        domain_id,
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        "pose_rate:=1000",
        "command_timeout:=0.0",
        "diagnostics_period:=0.1",
        "model.drive.model:=servo",
        "servo.cycle:=0.0005",
        f"model.drive.torque_limit:={TORQUE_LIMIT}",
        f"record.path:={bag}",
    )
    probe = Probe(domain_id)
    try:
        probe.subscribe(JointState, "/joint_states")
        probe.subscribe(DiagnosticArray, "/diagnostics")
        move_and_settle(probe, proc, 0.01, 0.1)
        live_diag = diag_values(probe.got("/diagnostics")[-1])
    finally:
        probe.close()
        assert proc.stop() == 0, proc.log()
    got = _read(bag)
    states = dict(got["/servo/state"])
    assert len(states) > 500
    first = next(iter(states.values()))
    assert [(d.label, d.size, d.stride) for d in first.layout.dim] == [
        (",".join(SERVO_STATE), len(SERVO_STATE), len(SERVO_STATE))
    ]
    k_t = load_params().drive.torque_constant
    joints = dict(got["/joint_states"])
    errors = dict(got["/worktable/following_error"])
    assert set(states) == set(joints) == set(errors)  # one of each per output period
    rows = np.array([states[t].data for t in sorted(states)])
    torque, current, _, saturated, error = rows.T
    assert np.array_equal(torque, [joints[t].effort[1] for t in sorted(states)])
    np.testing.assert_allclose(current, torque / k_t, rtol=1e-12)
    assert np.array_equal(error, [errors[t].data for t in sorted(states)])
    # the saturation itself (within the limit, the velocity loop's error, settled afterwards):
    # test/axis/test_driver_servo.py, in-process; here it is seen on the topic
    assert 0.0 in saturated and 1.0 in saturated
    # /diagnostics: the same quantities, units in the names, and the saturated periods so far
    for values in (live_diag, diag_values(got["/diagnostics"][-1][1])):
        assert float(values["motor_current_A"]) == pytest.approx(
            float(values["motor_torque_Nm"]) / k_t, rel=1e-6, abs=1e-9
        )
        assert {"velocity_error_rad_s", "torque_saturated", "following_error_m"} <= set(values)
        assert 0 < int(values["torque_saturated_periods"]) <= int(saturated.sum())
    # the saturation is said in the window it fell in, naming the share and T_max (which
    # window that is, the wall clock decides). Its level is not checked here: a loaded machine
    # puts the stamps over 1 s behind ROS time, an ERROR that outranks the WARN (seen); the
    # WARN itself is tested in-process (test/axis/test_driver_servo.py)
    said = [
        m.status[0] for _, m in got["/diagnostics"] if "torque limit reached" in m.status[0].message
    ]
    assert said, [m.status[0].message for _, m in got["/diagnostics"]]
    for status in said:
        assert f"of the last window: T_max = {TORQUE_LIMIT:g} N·m" in status.message, status.message
    r = replay(bag, tmp_path / "replayed")
    assert r.periods > 500
    again = _read(tmp_path / "replayed")["/servo/state"]
    assert [(t, list(m.data)) for t, m in again] == [
        (t, list(m.data)) for t, m in got["/servo/state"]
    ]
