# SPDX-License-Identifier: Apache-2.0
"""Contact kinematics, recirculation weights and the analytic tangent (MODEL.md §3–6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.kinematics import ball_angles
from ballscrew_ros.model.recirculation import transition_weights
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session


def test_ball_angles_follow_integrated_phase(model):
    i = model.ball_index
    psi = ball_angles(0.25 * model.spacing, model.spacing, i)
    assert np.allclose(np.diff(psi), model.spacing)
    # a whole ball spacing later the pattern repeats; a reversal (negative phase) wraps too
    assert np.allclose(ball_angles(1.25 * model.spacing, model.spacing, i), psi)
    assert np.allclose(ball_angles(-0.75 * model.spacing, model.spacing, i), psi)


def test_index_range_covers_transitions(model):
    psi = ball_angles(0.0, model.spacing, model.ball_index)
    assert psi[0] < -model.transition_angle
    assert psi[-1] > model.loaded_angle + model.transition_angle


def test_transition_weights_ramp_and_abrupt(model):
    phi, phit = model.loaded_angle, model.transition_angle
    psi = np.array([-2 * phit, -phit, -0.5 * phit, 0.0, phi, phi + 0.5 * phit, phi + phit, 1e3])
    assert transition_weights(psi, phi, phit) == pytest.approx([0, 0, 0.5, 1, 1, 0.5, 0, 0])
    assert transition_weights(psi, phi, 0.0) == pytest.approx([0, 0, 0, 1, 1, 0, 0, 0])


def test_entry_weight_is_papers_eq_21(model):
    """Ball 0 of the paper ('approaching the inlet', our i = −1) carries δ (1 − Δ/δ): zero
    until t_r = t_Δφ − t_l, then a linear ramp to full load at t_r = t_Δφ (Eq. 21)."""
    omega_m = 1.0  # any speed: the law is in t_r ω_m
    t_dphi, t_l = model.spacing / omega_m, model.transition_angle / omega_m
    for t_r in np.linspace(0, t_dphi, 23, endpoint=False):
        psi = -model.spacing + omega_m * t_r
        w = transition_weights(np.array([psi]), model.loaded_angle, model.transition_angle)[0]
        expected = 0.0 if t_r < t_dphi - t_l else (t_r - (t_dphi - t_l)) / t_l
        assert w == pytest.approx(expected, abs=1e-12)


def test_two_sections_in_phase_and_opposite_flanks(model):
    st = contact_state(model, ball_frames(model, 0.3), np.zeros(8))
    n = model.n_slots
    assert np.allclose(st.load[:n], st.load[n:])
    assert np.all(np.sign(st.normal[:n, 1][st.load[:n] > 0]) == 1)
    assert np.all(np.sign(st.normal[n:, 1][st.load[n:] > 0]) == -1)


def test_contact_loss_is_exact_zero(model):
    q = np.zeros(8)
    q[2] = 30e-6  # pull the nut far along +z: left section opens
    st = contact_state(model, ball_frames(model, 0.1), q)
    assert np.all(st.load[: model.n_slots] == 0.0)
    assert np.all(st.load[model.n_slots :][st.effective[model.n_slots :] > 0] > 0)


def finite_difference_jacobian(model, frames, q, h=1e-10):
    jac = np.zeros((8, 8))
    for j in range(8):
        dq = np.zeros(8)
        dq[j] = h
        jac[:, j] = -(
            contact_state(model, frames, q + dq, False).force
            - contact_state(model, frames, q - dq, False).force
        ) / (2 * h)
    return jac


@pytest.mark.parametrize("release", ["own", "neighbour"])
def test_tangent_matches_finite_differences(release):
    model = build_model(load_params(overrides={"recirculation.release": release}))
    rng = np.random.default_rng(3)
    for phase in (0.05, 0.2, 0.31):
        frames = ball_frames(model, phase)
        q = np.concatenate([rng.normal(0, 1e-6, 6), rng.normal(0, 2e-5, 2)])
        q[2] += 4e-6  # partly unloaded left section
        st = contact_state(model, frames, q)
        fd = finite_difference_jacobian(model, frames, q)
        scale = np.abs(st.tangent).max()
        assert np.abs(st.tangent - fd).max() < 2e-5 * scale
        if release == "own":
            assert np.allclose(st.tangent, st.tangent.T, atol=1e-9 * scale)


def test_neighbour_release_equals_own_under_axial_load():
    """The paper's neighbour scaling equals the own-δ form under axisymmetric axial load."""
    own = build_model(load_params(overrides={"geometry.phase_right": 0.0}))
    nb = build_model(load_params(overrides={"recirculation.release": "neighbour"}))
    q = np.zeros(8)
    q[2] = 1e-6
    for phase in (0.0, 0.17):
        a = contact_state(own, ball_frames(own, phase), q, False)
        b = contact_state(nb, ball_frames(nb, phase), q, False)
        assert abs(a.force[2] - b.force[2]) < 1e-6 * abs(a.force[2]) + 1e-6


def test_resultant_matches_papers_component_form(model):
    """F_z = Σ Q_i s_η sin α_i cos λ, F_x = Σ Q_i (cos α_i cos ψ_i + s_η sin α_i sin λ sin ψ_i)."""
    frames = ball_frames(model, 0.12)
    q = np.array([1e-7, -2e-7, 3e-6, 0, 0, 1e-6, 1e-6, -1e-6])
    st = contact_state(model, frames, q, False)
    s = model.section_sign
    lam = model.lead_angle
    a, psi, big_q = st.contact_angle, frames.psi, st.load
    fx = np.sum(big_q * (np.cos(a) * np.cos(psi) + s * np.sin(a) * math.sin(lam) * np.sin(psi)))
    fz = np.sum(big_q * s * np.sin(a) * math.cos(lam))
    assert st.force[0] == pytest.approx(fx, rel=1e-9, abs=1e-9)
    assert st.force[2] == pytest.approx(fz, rel=1e-9)
    assert st.force[5] == pytest.approx(-fz, rel=1e-9)


def exit_transition_balls(model, phases):
    """Balls of the left section inside the exit transition (Φ < ψ, 0 < w < 1) per phase."""
    counts = []
    for phase in phases:
        f = ball_frames(model, phase)
        n = model.n_slots
        psi, w = f.psi[:n], f.weight[:n]
        counts.append(int(np.sum((psi > model.loaded_angle) & (w > 0) & (w < 1))))
    return np.array(counts)


def test_exit_cases_1_and_2():
    """Case 1 (Δφ ≤ φ_r + φ_t, the default): a ball is always releasing at the exit (Eq. 22, 24).
    Case 2 (φ_r + φ_t < Δφ, short l_t): part of each period has none — the last ball's three
    stages of Eq. 23."""
    case1 = build_model(load_params())
    phases = np.linspace(0, case1.spacing, 97, endpoint=False)
    assert case1.remaining_angle + case1.transition_angle >= case1.spacing
    assert np.all(exit_transition_balls(case1, phases) >= 1)
    case2 = build_model(load_params(overrides={"recirculation.transition_length": 0.003}))
    assert case2.remaining_angle + case2.transition_angle < case2.spacing
    counts = exit_transition_balls(case2, phases)
    assert np.any(counts == 0) and np.any(counts == 1)


def test_unloaded_section_reports_the_nominal_angle():
    """Issue 16 D2: a section without a loaded ball reports α0, not NaN; an accepted 20 kN axial
    force gives finite contact outputs from the session (reference and fast backends)."""
    params = load_params(overrides={"integrator.dt": 1e-5})
    for backend in ("reference", "fast"):
        session = Session(params, backend=backend, command=AxisCommand(load=Load.axial(20000.0)))
        out = session.advance(3)
        assert np.all(out.loaded_balls[:, 0] == 0), backend  # the left section is off
        assert np.all(np.isfinite(out.mean_contact_angle)), backend
        assert np.all(out.mean_contact_angle[:, 0] == params.geometry.alpha0), backend
        assert np.all(np.isfinite(out.axial_load)) and np.all(np.isfinite(out.contact_force))
