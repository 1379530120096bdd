# SPDX-License-Identifier: Apache-2.0
"""Static equilibrium and linearised modes against MODEL.md §8."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.model.build import build_model
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.simulate import static_summary
from ballscrew_ros.solvers.modal import linear_modes


def static(params, position, fz):
    s = Session(
        params,
        position=position,
        output_period=params.integrator.dt,
        backend="reference",
        command=AxisCommand(load=Load.axial(fz)),
    )
    return s, s.state.q, s.backend.contact(s.state.q, 0.0)


def test_zero_load_symmetric_preload(params):
    s, q, contact = static(params, 0.5, 0.0)
    assert abs(contact.force[2]) < 1e-6  # no net axial force
    assert contact.axial_load[0] == pytest.approx(contact.axial_load[1], rel=1e-9)
    assert abs(q[2]) < 1e-9
    at_zero = s.backend.contact(np.zeros(8), 0.0)  # MODEL.md §4: 1733 N at q = 0
    assert at_zero.axial_load[0] == pytest.approx(1733.0, rel=1e-3)


def test_l4_step_is_4_83_um(params):
    """MODEL.md §8 (a): z_w grows by F L/(4EA) = 4.829 µm per L/4 of travel, ±1 %."""
    z = [static(params, xi, 5000.0)[1][2] for xi in (0.25, 0.5, 0.75)]
    steps = np.diff(z) * 1e6
    assert steps == pytest.approx([4.83, 4.83], rel=0.01)
    assert steps[0] == pytest.approx(steps[1], rel=0.01)  # equal steps


@pytest.mark.slow
def test_left_section_lifts_off_near_2_to_1_5_preload(params):
    """Under +F_z the left section unloads near 2^{3/2} F_p ≈ 4.78 kN (MODEL.md §8).

    Exactly so for uniform axial approach (the single-DOF model); in the 8-DOF model the nut's
    tilt keeps a few balls lightly loaded past it, carrying under 3 % of F_p."""
    axial = load_params(overrides={"shaft.deformable": False})

    def left_loaded(fz):
        return static(axial, 0.5, fz)[2].loaded_balls[0]

    lo, hi = 3000.0, 7000.0
    assert left_loaded(lo) > 0 and left_loaded(hi) == 0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if left_loaded(mid) > 0 else (lo, mid)
    assert 0.5 * (lo + hi) == pytest.approx(2**1.5 * 1690.0, rel=0.05)
    left_8dof = static(params, 0.5, 2**1.5 * 1690.0)[2].axial_load[0]
    assert left_8dof < 0.03 * 1690.0


@pytest.mark.parametrize("xi, expected", [(0.25, 2990.0), (0.5, 2400.0), (0.75, 2070.0)])
def test_axial_mode_against_position(params, xi, expected):
    s, q, _ = static(params, xi, 0.0)
    assert linear_modes(s.model, s.matrices, q).dominant(2) == pytest.approx(expected, rel=0.03)


def test_rigid_shaft_axial_mode_and_lateral_mode(params):
    rigid = load_params(overrides={"shaft.deformable": False})
    s, q, _ = static(rigid, 0.5, 0.0)
    assert linear_modes(s.model, s.matrices, q).dominant(2) == pytest.approx(4370.0, rel=0.03)
    s, q, _ = static(params, 0.5, 0.0)
    assert linear_modes(s.model, s.matrices, q).dominant(0) == pytest.approx(213.0, rel=0.05)


def test_deformation_softens_and_contact_angle_stiffens(params):
    """With the shaft: larger displacement; larger α0 or preload: smaller displacement."""
    rigid = load_params(overrides={"shaft.deformable": False})
    z_rigid = static(rigid, 0.5, 3000.0)[1][2]
    z_flex = static(params, 0.5, 3000.0)[1][2]
    assert z_flex > z_rigid > 0
    z_alpha = static(load_params(overrides={"geometry.contact_angle_deg": 50}), 0.5, 3000.0)[1][2]
    z_pre = static(load_params(overrides={"preload.axial_preload": 2500}), 0.5, 3000.0)[1][2]
    assert z_alpha < z_flex and z_pre < z_flex


def test_static_summary_fields(params):
    out = static_summary(params, 0.5, (0.0, 0.0, 5000.0))
    for key in (
        "z_um",
        "x_w_um",
        "theta_y_urad",
        "loaded_balls",
        "axial_load_n",
        "mean_contact_angle_deg",
    ):
        assert key in out
    assert out["axial_load_n"]["right"] > out["axial_load_n"]["left"]
    difference = out["axial_load_n"]["right"] - out["axial_load_n"]["left"]
    assert difference == pytest.approx(5000, rel=0.01)


# -- contact.stiffness_scale and the two preload forms (issue 13) ------------------------------


def test_scale_1_and_1690_n_reproduce_todays_numbers():
    """Written out explicitly, stiffness_scale 1 and axial_preload 1690 N give the numbers of the
    code before the scale existed (values printed by that code, on one machine): the closed-form
    constants to 1e-12 relative (rounding of another CPU or libm), the static equilibrium to its
    own convergence test (|Δq| of the last correction, residual ≤ tol_residual·(F_p + |F_e|))."""
    p = load_params(overrides={"contact.stiffness_scale": 1.0, "preload.axial_preload": 1690.0})
    m = build_model(p)
    assert (m.k_hertz, m.q0, m.delta0) == pytest.approx(
        (8814133962.96283, 52.33757563073631, 3.27910987986421e-06), rel=1e-12, abs=0
    )
    step_um = p.integrator.tol_displacement * 1e-3 * 1e6  # the solver's |Δq| bound, in µm
    for fz, z_um, left, right in (
        (5000.0, 14.546965229163742, 28.91360752345814, 5028.91360752346),
        (-3000.0, -8.568741221328517, 3431.968493182148, 431.9684931821454),
    ):
        out = static_summary(p, 0.5, (0.0, 0.0, fz))
        residual_n = p.integrator.tol_residual * (m.preload_force + abs(fz))
        assert out["z_um"] == pytest.approx(z_um, rel=1e-12, abs=step_um)
        assert (out["axial_load_n"]["left"], out["axial_load_n"]["right"]) == pytest.approx(
            (left, right), rel=1e-12, abs=residual_n
        )


def test_scale_with_force_or_interference():
    """Given as force, F_p stays and δ0 = δ0_nom s^(−2/3); given as interference, δ0 stays and
    F_p = s F_nom (Q0 = s K δ0^{3/2}). The interference form at the nominal δ0 is the same
    model as the force form."""
    nominal = build_model(load_params())
    s = 0.85
    force = build_model(load_params(overrides={"contact.stiffness_scale": s}))
    assert force.k_hertz == pytest.approx(s * nominal.k_hertz, rel=1e-15)
    assert force.preload_force == 1690.0
    assert force.delta0 == pytest.approx(nominal.delta0 * s ** (-2 / 3), rel=1e-12)
    fixed = build_model(
        load_params(
            overrides={"contact.stiffness_scale": s, "preload.interference": nominal.delta0}
        )
    )
    assert fixed.delta0 == nominal.delta0
    assert fixed.preload_force == pytest.approx(s * 1690.0, rel=1e-12)
    same = load_params(overrides={"preload.interference": nominal.delta0})
    assert build_model(same).preload_force == pytest.approx(1690.0, rel=1e-12)
    z_force = static_summary(load_params(), 0.5, (0.0, 0.0, 3000.0))["z_um"]
    assert static_summary(same, 0.5, (0.0, 0.0, 3000.0))["z_um"] == pytest.approx(z_force, rel=1e-9)
    softer = static_summary(
        load_params(overrides={"contact.stiffness_scale": s}), 0.5, (0.0, 0.0, 3000.0)
    )
    assert softer["z_um"] > z_force


def test_static_summary_reports_both_preload_forms():
    out = static_summary(
        load_params(overrides={"contact.stiffness_scale": 0.85, "preload.interference": 3e-6}),
        0.5,
        (0.0, 0.0, 0.0),
    )
    assert out["preload"]["interference_um"] == pytest.approx(3.0, rel=1e-12)
    assert out["preload"]["given"] == "interference"
    assert (
        static_summary(load_params(), 0.5, (0.0, 0.0, 0.0))["preload"]["given"] == "axial_preload"
    )
    expected = build_model(load_params(overrides={"preload.interference": 3e-6})).preload_force
    assert out["preload"]["axial_preload_n"] == pytest.approx(0.85 * expected, rel=1e-12)
    assert out["preload"]["stiffness_scale"] == 0.85


def test_diagnostics_values_carry_both_preload_forms():
    """What the node adds to /diagnostics (ros/report.preload_values; no ROS needed)."""
    from ballscrew_ros.ros.report import preload_values

    values = preload_values(build_model(load_params(overrides={"contact.stiffness_scale": 0.9})))
    assert values["preload_given"] == "axial_preload"
    assert values["preload_axial_N"] == "1690.000"
    nominal = build_model(load_params()).delta0
    assert float(values["preload_interference_um"]) == pytest.approx(
        nominal * 0.9 ** (-2 / 3) * 1e6, abs=1e-6
    )
    assert values["contact_stiffness_scale"] == "0.9"
