# SPDX-License-Identifier: Apache-2.0
"""drive.model = servo (issue 20), offline: the two backends agree; the Kv law; the torque at
constant feed (F·P_h/2π, and the friction terms as their formulas); standstill under 4 kN with
either feedback; the first axial–torsional resonance against the two-mass model; torque mode.

A coarse Newmark step (5e-5 s) wherever the check is about the drive's slow motion (the
torsional mode, ~600 Hz, is 0.19 rad per step: period error (ωΔt)²/12 = 0.3 %)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from ballscrew_ros.model.drive import (
    NUT,
    forward_efficiency,
    preload_drag_torque,
)
from ballscrew_ros.model.dynamics import drive_external_force
from ballscrew_ros.motion.trajectory import TrajectoryPoint
from ballscrew_ros.node_settings import default_cascade
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import (
    POSITION,
    TORQUE,
    TRAJECTORY,
    VELOCITY,
    AxisCommand,
    Samples,
    Session,
    default_limits,
)
from ballscrew_ros.solvers.backend import ReferenceBackend
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import BlockLoad
from ballscrew_ros.solvers.static import static_equilibrium

COARSE = 5e-5
FRICTIONLESS = {
    "drive.friction_preload_scale": 0.0,
    "drive.friction_rolling": 0.0,
    "drive.friction_viscous": 0.0,
    "drive.friction_coulomb": 0.0,
}


def servo_params(dt: float = COARSE, **overrides):
    return load_params(overrides={"integrator.dt": dt, "drive.model": "servo", **overrides})


def ramp(session: Session, feed: float) -> None:
    """A positions-only trajectory at constant feed from where the axis is."""
    end = session.joint_position + 2.0 * feed
    session.set_command(
        AxisCommand(
            mode=TRAJECTORY,
            trajectory=(TrajectoryPoint(2.0, end),),
            trajectory_start=session.t,
            load=session.command.load,
        )
    )


def test_backends_agree_in_servo_mode():
    """Per-block states of the numpy reference and the compiled path to 1e-9 relative, with a
    changing motor torque, a harmonic load and friction (every drive term on)."""
    params = servo_params(dt=1e-5)
    s = Session(params, backend="reference", command=AxisCommand(load=Load.axial(-3000.0)))
    ref, fast = ReferenceBackend(s.model), FastBackend(s.model)
    a = b = s.state
    refs, fasts = [], []
    for k in range(60):
        load = BlockLoad(
            force=np.array([0.0, 0.0, -3000.0]),
            amplitude=np.array([0.0, 0.0, 2000.0]),
            omega=300.0,
            feed_acceleration=0.0,
            motor_torque=4.0 * math.sin(0.3 * k),
        )
        a, _ = ref.advance(s.matrices, a, load, 10, 1e-5)
        b, _ = fast.advance(s.matrices, b, load, 10, 1e-5)
        refs.append(np.concatenate([a.q, a.v, a.a]))
        fasts.append(np.concatenate([b.q, b.v, b.a]))
    assert abs(a.angle_offset) > 1e-3 and abs(a.v[NUT]) > 0.1  # the drive turned
    r, f = np.array(refs), np.array(fasts)
    scale = np.abs(r).max(axis=0)  # per DOF (and rate), as test/solvers/test_fast.py
    moving = scale > 0
    assert float(np.max(np.abs(f - r)[:, moving].max(axis=0) / scale[moving])) < 1e-9
    assert b.travel == pytest.approx(a.travel, rel=1e-9, abs=1e-15)
    assert b.angle_offset == pytest.approx(a.angle_offset, rel=1e-9)
    assert b.axial_force == pytest.approx(a.axial_force, rel=1e-9)


@pytest.mark.parametrize("feedback", ["motor_encoder", "linear_scale"])
def test_backends_agree_on_whole_servo_periods(feedback):
    """The compiled loop over a period's drive cycles (cascade and steps in one call) against
    the reference's cycle-by-cycle loop: the same samples to 1e-9 relative and the same cascade
    state, through a move, torque mode and a velocity command (every loop of the cascade)."""
    runs = []
    for backend in ("reference", "fast"):
        cascade = default_cascade(
            {"servo.feedback": feedback, "servo.acceleration_feedforward": 0.5}
        )
        s = Session(
            servo_params(),
            backend=backend,
            cascade=cascade,
            command=AxisCommand(load=Load.axial(-2000.0)),
        )
        z = s.joint_position
        s.set_command(
            AxisCommand(
                mode=TRAJECTORY,
                trajectory=(TrajectoryPoint(0.05, z + 1e-3),),
                trajectory_start=s.t,
                load=Load.axial(-2000.0),
            )
        )
        parts = [s.advance(6)]
        s.set_command(AxisCommand(mode=TORQUE, torque=3.0))
        parts.append(s.advance(2))
        s.set_command(AxisCommand(feed_velocity=0.01))
        parts.append(s.advance(2))
        out = Samples.concat(parts)
        runs.append(
            (
                np.column_stack(
                    [
                        out.nut_position,
                        out.q,
                        out.motor_angle,
                        out.motor_velocity,
                        out.motor_torque,
                        out.velocity_error,
                    ]
                ),
                s.cascade.loop.copy(),
            )
        )
    (ref, ref_loop), (fast, fast_loop) = runs
    assert np.abs(ref[:, -2]).max() > 1.0  # the motor pushed
    scale = np.abs(ref).max(axis=0)
    assert float(np.max(np.abs(fast - ref).max(axis=0) / scale)) < 1e-9
    np.testing.assert_allclose(fast_loop, ref_loop, rtol=1e-9)


@pytest.mark.parametrize("kv", [16.67, 30.0])
def test_kv_law(kv):
    """F1000 mm/min, feedforward 0: the steady following error is v/Kv within 2 %; with
    velocity feedforward 1 below 1 % of that."""
    feed = 1.0 / 60.0
    for vff, check in (
        (0.0, lambda e: e == pytest.approx(feed / kv, rel=0.02)),
        (1.0, lambda e: abs(e) < 0.01 * feed / kv),
    ):
        s = Session(
            servo_params(),
            backend="fast",
            cascade=default_cascade({"servo.kv": kv, "servo.velocity_feedforward": vff}),
        )
        ramp(s, feed)
        out = s.advance(500)
        assert check(float(out.following_error()[-100:].mean())), (kv, vff)


def steady_torque(overrides: dict, load: float, feed: float = 0.05) -> tuple[float, Session]:
    """Mean motor torque over the last 100 ms of a 0.5 s ramp against an axial load."""
    s = Session(
        servo_params(**overrides), backend="fast", command=AxisCommand(load=Load.axial(-load))
    )
    ramp(s, feed)
    out = s.advance(500)
    return float(out.motor_torque[-100:].mean()), s


def test_torque_is_load_times_lead_over_two_pi_frictionless():
    load = 3000.0
    torque, s = steady_torque(FRICTIONLESS, load)
    assert torque == pytest.approx(load * s.params.geometry.lead / (2 * math.pi), rel=0.01)


def test_friction_terms_add_what_their_formulas_say():
    load, feed = 3000.0, 0.05
    torque, s = steady_torque({}, load, feed)
    d = s.model.drive
    p = d.lead_per_rad
    eta = forward_efficiency(s.model.lead_angle, s.params.drive.friction_rolling)
    # the contact carries the load (F_c,z = F) and the preload drag, efficiency, Coulomb and
    # viscous torques at the steady motor speed v/p
    expected = (
        load * p + d.preload_drag + load * p * (1 / eta - 1) + d.coulomb + d.viscous * feed / p
    )
    assert torque == pytest.approx(expected, rel=0.01)
    assert expected - load * p > 0.05 * load * p  # the friction terms are not negligible


def test_friction_formulas():
    lam = math.atan(0.016 / (2 * math.pi * 0.021))
    assert forward_efficiency(lam, 0.0) == 1.0
    # THK: η = (1 − μ tanβ)/(1 + μ/tanβ); λ = 6.914°, μ = 0.005 → 0.9598
    assert forward_efficiency(lam, 0.005) == pytest.approx(0.9598, abs=1e-4)
    # T_p = 0.05 tan(λ)^-1/2 F_p P_h/2π = 0.1436 · 1690 N · 2.546 mm
    assert preload_drag_torque(lam, 1690.0, 0.016, 1.0) == pytest.approx(0.6178, rel=1e-3)
    assert preload_drag_torque(lam, 1690.0, 0.016, 0.0) == 0.0


def static_offset(session: Session, load: float) -> float:
    """Worktable offset p θ_n + z_w of the static equilibrium under F_z with θ_m held at 0."""
    m = session.model
    f_e = drive_external_force(np.array([0.0, 0.0, load]), m.drive.lead_per_rad, 0.0, (0, 0))
    q = static_equilibrium(m, session.matrices, f_e).q
    return m.drive.lead_per_rad * q[NUT] + q[2]


@pytest.mark.parametrize("feedback", ["linear_scale", "motor_encoder"])
@pytest.mark.parametrize("mode", [POSITION, VELOCITY])
def test_standstill_under_4kN(feedback, mode):
    """The load comes on at rest; after 1.2 s (the friction torques' smoothing makes the last
    micrometre settle slowly) the full-closed loop has the table at the commanded position
    within 0.1 µm, the semi-closed loop leaves it at the static deflection of screw, nut and
    torsion (the static solution with the motor held). Held by a position command or by a
    velocity command of 0 (an idle axis): a drive at rest holds with its position loop."""
    s = Session(
        servo_params(), backend="fast", cascade=default_cascade({"servo.feedback": feedback})
    )
    start = s.joint_position
    s.set_command(AxisCommand(mode=mode, position=start, load=Load.axial(4000.0)))
    out = s.advance(1200)
    offset = float(out.nut_position[-1] + out.q[-1, 2]) - start
    if feedback == "linear_scale":
        assert abs(offset) < 0.1e-6
    else:
        expected = static_offset(s, 4000.0)
        assert expected > 10e-6  # the deflection the encoder cannot see
        assert offset == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("feedback", ["linear_scale", "motor_encoder"])
def test_a_timed_out_velocity_command_holds_at_rest(feedback):
    """A cmd_vel that timed out ramps the set-point to rest while the command stays non-zero:
    the drive holds there with its position loop too, so a load that comes on then meets the
    servo's stiffness (the table within 0.1 µm of the held set-point on the scale, at the
    static deflection on the encoder), not the velocity loop's creep of ~0.1 mm."""
    params = servo_params()
    s = Session(
        params,
        backend="fast",
        cascade=default_cascade({"servo.feedback": feedback}),
        limits=default_limits(params, command_timeout=0.02),
    )
    s.set_command(AxisCommand(feed_velocity=0.002))
    s.advance(100)  # moved, timed out, ramped to rest
    s.set_command(
        AxisCommand(feed_velocity=0.002, load=Load.axial(4000.0)), velocity_fresh=False
    )  # still timed out
    s.advance(1200)
    offset = s.joint_position - s.reference_position
    expected = 0.0 if feedback == "linear_scale" else static_offset(s, 4000.0)
    assert offset == pytest.approx(expected, abs=0.1e-6 if expected == 0.0 else 0.01 * expected)


def two_mass_hz(session: Session) -> float:
    """The feed drive's classic two-mass model: the rotating parts J_m + J_sc as a mass
    (J_m + J_sc)/p² and the worktable m, joined by k_eq = (1/k_ax + p²/k_θ)⁻¹ (axial: nut in
    series with the shaft's EA/ξL; torsion: coupling in series with the screw's GJ_p/ξL),
    f = √(k_eq (1/m + p²/(J_m + J_sc)))/2π."""
    m = session.model
    d = m.drive
    xi = session.xi
    k_nut = float(FastBackend(m).contact_force(session.state.q[:8], 0.0, True)[1][2, 2])
    k_ax = 1.0 / (1.0 / k_nut + 1.0 / session.matrices.stiffness[5])
    p = d.lead_per_rad
    k_eq = 1.0 / (1.0 / k_ax + p * p / d.torsional_stiffness(xi, m.params.geometry.screw_length))
    rotor = (d.motor_inertia + d.screw_inertia) / (p * p)
    return math.sqrt(k_eq * (1.0 / m.params.geometry.table_mass + 1.0 / rotor)) / (2 * math.pi)


def first_resonance_hz(position: float) -> tuple[float, float]:
    """(FRF peak, two-mass model) [Hz]: 1 s of random torque (torque mode, frictionless),
    table acceleration at 4 kHz, H = S_ta/S_tt (Welch)."""
    params = servo_params(dt=2.5e-5, **FRICTIONLESS)
    cycle = 2.5e-4
    s = Session(params, backend="fast", position=position, output_period=cycle)
    rng = np.random.default_rng(20)
    n = 4000
    torque = rng.normal(0.0, 1.0, n)
    accel = np.zeros(n)
    applied = np.zeros(n)
    for k in range(n):
        s.set_command(AxisCommand(mode=TORQUE, torque=float(torque[k])))
        out = s.advance(1)
        accel[k] = out.feed_acceleration[0] + out.a[0, 2]
        applied[k] = out.motor_torque[0]
    f, s_tt = signal.welch(applied, fs=1 / cycle, nperseg=1024)
    _, s_ta = signal.csd(applied, accel, fs=1 / cycle, nperseg=1024)
    band = (f > 150) & (f < 1500)
    h = np.abs(s_ta / s_tt)
    return float(f[band][np.argmax(h[band])]), two_mass_hz(s)


def test_first_axial_torsional_resonance_matches_two_mass_model_and_moves():
    near, model_near = first_resonance_hz(0.3)
    far, model_far = first_resonance_hz(0.7)
    assert near == pytest.approx(model_near, rel=0.05)
    assert far == pytest.approx(model_far, rel=0.05)
    assert model_near - model_far > 0.05 * model_near  # it moves, and the FRF follows
    assert near > far


def test_torque_mode_accelerates_total_inertia_until_the_guard_stops_it():
    params = servo_params(**FRICTIONLESS)
    s = Session(params, backend="fast")
    torque = 1.0
    s.set_command(AxisCommand(mode=TORQUE, torque=torque))
    out = s.advance(100)
    d = s.model.drive
    expected = torque / d.total_inertia(params.geometry.table_mass) * d.lead_per_rad
    slope = np.polyfit(out.t[20:], out.feed_velocity[20:], 1)[0]
    assert slope == pytest.approx(expected, rel=0.02)
    more = s.advance(1500)  # long enough to reach the soft limit
    lim = s.limits
    assert int(more.limited[-1]) & 2
    position = more.nut_position + more.q[:, 2]
    assert position.max() < lim.travel_max and position.min() > lim.travel_min
    assert abs(more.feed_velocity[-1]) < 1e-3
