# SPDX-License-Identifier: Apache-2.0
"""Time integration: ball-passage fluctuations, step-size convergence, energy, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import find_peaks

from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import external_force
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.solvers.newmark import (
    BlockLoad,
    IntegratorState,
    initial_acceleration,
    newmark_step,
)
from ballscrew_ros.solvers.static import static_equilibrium

LOAD = (0.0, 0.0, 5000.0)
FEED_600_RPM = 600 * 0.016 / 60  # m/s


def maxima_per_cycle(values: np.ndarray) -> int:
    """Local maxima of one period of a periodic sequence (wrap-around, plateaus once)."""
    v = np.asarray(values)
    return int(np.sum((v > np.roll(v, 1)) & (v >= np.roll(v, -1))))


def test_two_fluctuations_per_ball_period_quasi_static(params):
    """Quasi-static z_w over one ball period under 5 kN: two rises and two falls (two
    fluctuations, sections in phase), about 11 nm peak to peak for the linear ramp (§8, §9.3)."""
    s = Session(
        params,
        backend="reference",
        output_period=params.integrator.dt,
        command=AxisCommand(load=Load(force=LOAD)),
    )
    f_e = external_force(np.array(LOAD), np.zeros(3), 0.0, 0.0, params.geometry.table_mass)
    q, z = s.state.q, []
    for phase in np.linspace(0.0, s.model.spacing, 60, endpoint=False):
        q = static_equilibrium(s.model, s.matrices, f_e, phase, q_start=q).q
        z.append(q[2])
    z = np.array(z)
    assert maxima_per_cycle(z) == 2
    assert np.ptp(z) == pytest.approx(11e-9, rel=0.3)
    abrupt = load_params(overrides={"recirculation.transition_length": 0.0})
    s0 = Session(
        abrupt,
        backend="reference",
        output_period=abrupt.integrator.dt,
        command=AxisCommand(load=Load(force=LOAD)),
    )
    z0 = [
        static_equilibrium(s0.model, s0.matrices, f_e, ph, q_start=s0.state.q).q[2]
        for ph in np.linspace(0.0, s0.model.spacing, 60, endpoint=False)
    ]
    assert np.ptp(z0) > 5 * np.ptp(z)  # abrupt loading fluctuates far more (§9.3)


def run(params, duration, backend="auto", **command):
    period = max(params.integrator.dt, 1e-5)
    s = Session(
        params,
        output_period=period,
        backend=backend,
        command=AxisCommand(**command),
        fixed_position=True,
    )
    return s, s.advance(int(round(duration / s.output_period)))


def test_two_fluctuations_per_ball_period_dynamic():
    """The same in a time history at 600 rpm: after smoothing the axial ringing (one 2400 rad/s
    period), z_w peaks every half ball period."""
    p = load_params(overrides={"integrator.dt": 1e-5})
    s, out = run(p, 4.2 / s_bp(p), load=Load(force=LOAD), feed_velocity=FEED_600_RPM)
    period = 1.0 / s.model.ball_passage_hz(FEED_600_RPM)
    kernel = np.ones(int(round(2 * math.pi / 2400 / s.output_period)))
    smooth = np.convolve(out.q[:, 2], kernel / kernel.size, mode="valid")
    tail = smooth[int(1.2 * period / s.output_period) :]  # past the start-up transient
    peaks, _ = find_peaks(tail, prominence=0.15 * np.ptp(tail))
    assert len(peaks) >= 4
    assert np.diff(peaks).mean() * s.output_period / period == pytest.approx(0.5, abs=0.05)


def s_bp(p) -> float:
    from ballscrew_ros.model.build import build_model

    return build_model(p).ball_passage_hz(FEED_600_RPM)


@pytest.mark.slow
def test_halving_dt_changes_response_little():
    """0.1 s of 600 rpm, 5 kN + 5 kN sin(100 t): dt = 2e-5 vs 1e-5 differ by under 1 % of the
    z_w range (Newmark period error (ωΔt)²/12 at the 2400 rad/s mode is 0.02 %)."""
    outs = []
    for dt in (2e-5, 1e-5):
        p = load_params(overrides={"integrator.dt": dt})
        s = Session(
            p,
            output_period=2e-5,
            backend="auto",
            fixed_position=True,
            command=AxisCommand(
                feed_velocity=FEED_600_RPM,
                load=Load(force=LOAD, amplitude=(0, 0, 5000.0), omega=100.0),
            ),
        )
        outs.append(s.advance(5000).q[:, 2])
    diff = np.abs(outs[0] - outs[1]).max()
    assert diff < 0.01 * np.ptp(outs[1])
    assert diff < 50e-9


def potential_energy(model, matrices, frames, q) -> float:
    """½ qᵀK_s q + Σ (2/5) K w^{3/2} δ_+^{5/2} (own release; the contact force's potential)."""
    st = contact_state(model, frames, q, False)
    w = frames.weight
    contact = np.sum(
        0.4 * model.k_hertz * np.where(w > 0, w**1.5, 0.0) * np.maximum(st.approach, 0.0) ** 2.5
    )
    return 0.5 * float(q @ (matrices.stiffness * q)) + float(contact)


@pytest.mark.slow
def test_undamped_free_vibration_keeps_energy(params):
    """ζ = 0, balls at rest, no external load: from a 1 µm push the total energy stays within
    the trapezoidal rule's accuracy."""
    p = load_params(overrides={"damping.zeta": 0.0, "integrator.dt": 1e-6})
    s = Session(p, backend="reference", output_period=1e-6)
    model, mats = s.model, s.matrices
    frames = ball_frames(model, 0.0)
    q = s.state.q.copy()
    q[2] += 1e-6
    f_e = np.zeros(8)
    a0 = initial_acceleration(model, mats, q, np.zeros(8), 0.0, f_e)
    state = IntegratorState(0.0, q, np.zeros(8), a0, 0.0, 0.0, 0.0, 0.0)
    load = BlockLoad(np.zeros(3), np.zeros(3), 0.0, 0.0)
    e0 = potential_energy(model, mats, frames, q)
    energies = []
    for _ in range(600):  # about 2 periods of the 2400 rad/s mode
        state, _ = newmark_step(model, mats, state, load, 1e-6)
        kinetic = 0.5 * float(state.v @ (mats.mass * state.v))
        energies.append(kinetic + potential_energy(model, mats, frames, state.q))
    drift = np.abs(np.array(energies) - e0).max() / (
        e0 - potential_energy(model, mats, frames, s.state.q)
    )
    assert drift < 1e-3


def test_failure_names_time_and_state(params):
    p = load_params(
        overrides={
            "integrator.max_iterations": 1,
            "integrator.max_halvings": 0,
            "integrator.tol_residual": 1e-15,
            "integrator.dt": 1e-4,
        }
    )
    s = Session(p, backend="reference", output_period=1e-4)
    s.set_command(AxisCommand(load=Load.axial(2e5)))
    with pytest.raises(ConvergenceError) as err:
        s.advance(3)
    msg = str(err.value)
    assert "t = " in msg and "z_w=" in msg and "residual" in msg


def test_substeps_rescue_a_hard_step(params):
    """A step that needs more iterations than allowed is retried in halves and converges."""
    p = load_params(overrides={"integrator.max_iterations": 2, "integrator.dt": 1e-4})
    s = Session(p, backend="reference", output_period=1e-4)
    s.set_command(AxisCommand(load=Load.axial(2e4)))
    out = s.advance(5)
    assert np.all(np.isfinite(out.q)) and out.q[-1, 2] > 0
