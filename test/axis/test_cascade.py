# SPDX-License-Identifier: Apache-2.0
"""The cascade servo (axis/cascade.py) on a synthetic clock: a rigid inertia J_total driven one
drive cycle at a time (exact integration of a constant torque over the cycle), no model, no ROS."""

from __future__ import annotations

import math

import pytest

from ballscrew_ros.axis.cascade import CascadeServo, CascadeSettings

LEAD = 0.016 / (2 * math.pi)  # p [m/rad]
J = 3.85e-3  # J_total [kg m²]
CYCLE = 2.5e-4


def settings(**kw) -> CascadeSettings:
    base = {
        "kv": 30.0,
        "velocity_gain": 2.0,
        "velocity_integral_time": 0.008,
        "current_loop_bandwidth": 1000.0,
        "velocity_feedforward": 0.0,
        "acceleration_feedforward": 0.0,
        "feedback": "motor_encoder",
        "cycle": CYCLE,
    }
    return CascadeSettings(**{**base, **kw})


def follow_ramp(
    servo: CascadeServo, feed: float, seconds: float, load_torque: float = 0.0
) -> list[float]:
    """Following error x_ref − x [m] at every cycle of a ramp x_ref = v t from rest."""
    x = omega = 0.0
    errors = []
    for k in range(round(seconds / CYCLE)):
        x_ref = feed * k * CYCLE
        errors.append(x_ref - x)
        out = servo.position_step(x_ref, feed, 0.0, x, omega)
        alpha = (out.torque - load_torque) / J  # rigid plant: J θ̈ = T − T_load
        x += LEAD * (omega * CYCLE + 0.5 * alpha * CYCLE**2)
        omega += alpha * CYCLE
    return errors


@pytest.mark.parametrize("kv", [10.0, 30.0, 60.0])
def test_following_error_is_v_over_kv(kv):
    feed = 1.0 / 60.0  # F1000 mm/min
    errors = follow_ramp(CascadeServo(settings(kv=kv), LEAD, J, 30.0), feed, 1.5, load_torque=0.5)
    assert errors[-1] == pytest.approx(feed / kv, rel=0.005)


def test_velocity_feedforward_removes_the_following_error():
    feed = 1.0 / 60.0
    errors = follow_ramp(
        CascadeServo(settings(velocity_feedforward=1.0), LEAD, J, 30.0), feed, 1.0, load_torque=0.5
    )
    assert abs(errors[-1]) < 0.01 * feed / 30.0


def test_current_loop_is_a_first_order_lag():
    servo = CascadeServo(settings(), LEAD, J, 30.0)
    torques = [servo.torque_step(10.0).torque for _ in range(4)]
    lag = math.exp(-2 * math.pi * 1000.0 * CYCLE)
    for k, t in enumerate(torques, start=1):
        assert t == pytest.approx(10.0 * (1 - lag**k), rel=1e-12)


def test_torque_limit_and_anti_windup():
    servo = CascadeServo(settings(), LEAD, J, 5.0)
    for _ in range(200):  # a large error, motor held still
        out = servo.velocity_step(100.0, 0.0, 0.0)
    assert out.saturated and out.torque == pytest.approx(5.0, rel=1e-6)
    assert servo.integral == 0.0  # saturated from the first cycle: never integrated
    # the error reverses: the torque leaves the limit at once (no wound-up integral)
    out = servo.velocity_step(-1.0, 0.0, 0.0)
    assert out.torque_command < 5.0 - 1.0


def test_preset_starts_bumpless():
    servo = CascadeServo(settings(), LEAD, J, 30.0)
    servo.preset(3.0)
    out = servo.velocity_step(0.0, 0.0, 0.0)
    assert out.torque == pytest.approx(3.0, rel=1e-12)


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("kv", 0.0, "servo.kv"),
        ("velocity_feedforward", 1.5, "servo.velocity_feedforward"),
        ("feedback", "tacho", "servo.feedback"),
        ("velocity_integral_time", -1.0, "integral_time"),
    ],
)
def test_bad_settings_are_named(name, value, text):
    with pytest.raises(ValueError, match=text):
        CascadeServo(settings(**{name: value}), LEAD, J, 30.0)
