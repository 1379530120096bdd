# SPDX-License-Identifier: Apache-2.0
"""Derived constants against MODEL.md §1 and §8 ('Derived values of this spec')."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import damping_coefficients, nut_axial_stiffness, shaft_masses
from ballscrew_ros.model.shaft import SUPPORTS, rayleigh_mass_table, shaft_stiffness
from ballscrew_ros.params import load_params


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def test_geometry_constants(model):
    assert math.degrees(model.lead_angle) == pytest.approx(6.914, abs=5e-4)
    assert model.a0 == pytest.approx(0.2800e-3, rel=1e-4)
    assert model.spacing == pytest.approx(0.33913, abs=5e-6)
    assert model.n_int == 46
    assert model.remaining_angle == pytest.approx(0.1081, abs=5e-5)
    assert model.transition_angle == pytest.approx(0.3375, abs=5e-5)
    assert model.remaining_angle + model.transition_angle > model.spacing  # exit Case 1


def test_hertz_constants(model):
    assert model.k_screw == pytest.approx(2.451e10, rel=5e-4)
    assert model.k_nut == pytest.approx(2.536e10, rel=5e-4)
    assert model.kappa_screw == pytest.approx(8.90, abs=5e-3)
    assert model.kappa_nut == pytest.approx(7.68, abs=5e-3)
    assert model.k_hertz == pytest.approx(8.814e9, rel=5e-4)
    assert model.q0 == pytest.approx(52.34, rel=2e-4)
    assert model.delta0 == pytest.approx(3.279e-6, rel=5e-4)


def test_hamrock_brewe_is_selectable():
    hb = build_model(load_params(overrides={"contact.hertz_method": "hamrock_brewe"}))
    assert hb.k_screw == pytest.approx(2.487e10, rel=1e-3)
    assert hb.k_nut == pytest.approx(2.556e10, rel=1e-3)
    assert hb.kappa_screw == pytest.approx(9.02, abs=1e-2)
    assert hb.kappa_nut == pytest.approx(7.73, abs=1e-2)


def test_stiffness_at_preload(model):
    st = contact_state(model, ball_frames(model, 0.0), np.zeros(8))
    working = (st.load > 0) & np.isclose(st.effective, model.delta0)
    k_ball = 1.5 * model.k_hertz * model.delta0**0.5
    assert k_ball == pytest.approx(2.39e7, rel=2e-3)
    assert working.sum() >= 2 * model.n_int
    assert nut_axial_stiffness(model) == pytest.approx(1.1e9, rel=0.05)


def test_ball_passage_frequency(model):
    f = model.ball_passage_hz(200e-3 / 60)  # 200 mm/min
    assert f == pytest.approx(1.6980, abs=5e-4)
    assert rel(f, 1.6967) < 0.005  # the paper's value, ±0.5 %


def test_shaft_stiffness_closed_forms_and_fe(model):
    sec = model.section
    assert sec.axial_rigidity / sec.length == pytest.approx(2.589e8, rel=5e-4)
    assert sec.bending_rigidity == pytest.approx(2.589e4, rel=5e-4)
    expected = {
        0.25: (1.036e9, 9.43e6, 2.43e5),
        0.5: (5.177e8, 2.84e6, 3.31e5),
        0.75: (3.452e8, 3.63e6, 2.85e5),
    }
    for xi, (kz, kx, kt) in expected.items():
        got = shaft_stiffness(xi, sec, "fixed_pinned")
        assert got == pytest.approx((kz, kx, kt), rel=2e-3)
    for support in SUPPORTS:  # the closed forms agree with the FE model
        table = rayleigh_mass_table(sec, support)
        for xi in (0.25, 0.5, 0.75):
            kz, kx, kt = shaft_stiffness(xi, sec, support)
            assert np.interp(xi, table.xi, table.stiffness_lateral) == pytest.approx(kx, rel=1e-5)
            assert np.interp(xi, table.xi, table.stiffness_tilt) == pytest.approx(kt, rel=1e-5)


def test_rayleigh_masses_and_damping(model):
    m_sz, m_sx, j_s = shaft_masses(model, 0.5)
    assert m_sz == pytest.approx(6.58, rel=2e-3)
    assert m_sx == pytest.approx(4.40, rel=5e-3)
    assert j_s == pytest.approx(0.0942, rel=5e-3)
    assert shaft_masses(model, 0.25)[1] == pytest.approx(10.2, rel=5e-3)
    c = damping_coefficients(model, 0.5)
    assert c.axial == pytest.approx(14.3e3, rel=5e-3)
    assert c.radial == c.axial and c.rotational == pytest.approx(0.01 * c.axial)
    rigid = build_model(load_params(overrides={"shaft.deformable": False}))
    assert damping_coefficients(rigid, 0.5).axial == pytest.approx(c.axial)  # same dampers
