# SPDX-License-Identifier: Apache-2.0
"""Issue 26 item 4 in the model: the lead-error table's parameters and the screw thread it
displaces axially under each ball (docs/model.md "Lead error")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.imperfections import thread_offset
from ballscrew_ros.params import ParameterError, from_dict, load_params, to_dict

TABLE = {"lead_error_position": [0.1, 0.5, 0.9], "lead_error": [0.0, 4e-6, -2e-6]}


def model_with(**imperfections):
    return build_model(from_dict({"imperfections": imperfections}))


@pytest.mark.parametrize(
    "group, message",
    [
        ({"lead_error_position": [0.0, 1.0]}, "give both lists"),
        ({"lead_error": [0.0, 1e-6]}, "give both lists"),
        ({"lead_error_position": [0.0, 1.0], "lead_error": [0.0]}, "one error per position"),
        ({"lead_error_position": [0.5, 0.2], "lead_error": [0.0, 1e-6]}, "must increase"),
        ({"lead_error_position": [0.0, 0.0], "lead_error": [0.0, 1e-6]}, "must increase"),
        (
            {"lead_error_position": [0.0, 1.0], "lead_error": [0.0, 0.01]},
            r"lead_error\[1\] = 0.01 m",
        ),
        (
            {"lead_error_position": [-0.1, 1.0], "lead_error": [0.0, 1e-6]},
            r"lead_error_position\[0\] = -0.1 m",
        ),
        ({"lead_error_position": [], "lead_error": []}, "expected a list of numbers"),
    ],
    ids=[
        "positions_only",
        "errors_only",
        "lengths",
        "order",
        "repeated",
        "huge",
        "negative",
        "empty",
    ],
)
def test_bad_lead_error_tables_are_named(group, message):
    with pytest.raises(ParameterError, match=message):
        model_with(**group)


def test_table_is_linear_between_points_and_held_beyond():
    tables = model_with(**TABLE).imperfections
    assert tables.lead_error
    z = np.array([0.0, 0.1, 0.3, 0.5, 0.8, 0.9, 1.0])
    np.testing.assert_allclose(
        thread_offset(tables.lead, z), [0.0, 0.0, 2e-6, 4e-6, -0.5e-6, -2e-6, -2e-6], atol=1e-18
    )
    assert not build_model(load_params()).imperfections.lead_error
    tree = to_dict(from_dict({"imperfections": TABLE}))
    assert tree["imperfections"]["lead_error"] == [0.0, 4e-6, -2e-6]  # a list, for YAML


def test_each_ball_sees_the_thread_displaced_by_e_at_its_own_position():
    """d0_i gains (0, e(z_nut + z_i) cos λ): the axial displacement e e_z of the screw groove
    less its part along the helix tangent (docs/model.md "Lead error")."""
    perfect, model = build_model(load_params()), model_with(**TABLE)
    g = model.params.geometry
    for phase, nut in ((0.0, 0.3), (0.123, 0.5), (0.3, 0.87)):
        a, b = ball_frames(perfect, phase), ball_frames(model, phase, 0.0, nut)
        z = nut + model.section_start + g.lead * a.psi / (2 * math.pi)
        expected = np.interp(z, TABLE["lead_error_position"], TABLE["lead_error"])
        np.testing.assert_allclose(b.d0[:, 0], a.d0[:, 0], rtol=0, atol=0)
        np.testing.assert_allclose(
            (b.d0[:, 1] - a.d0[:, 1]) / math.cos(model.lead_angle), expected, rtol=0, atol=1e-15
        )


def test_uniform_lead_error_moves_the_equilibrium_rigidly():
    """A constant e over the nut is a rigid axial shift of the thread: the contact forces at
    q + e on z_w (the worktable follows the thread) are the perfect screw's at q."""
    shift = 3e-6
    model = model_with(lead_error_position=[0.0, 1.0], lead_error=[shift, shift])
    perfect = build_model(load_params())
    q = np.array([1e-7, -2e-7, 4e-7, 0.0, 1e-7, -1e-7, 2e-6, -1e-6])
    moved = q.copy()
    moved[2] += shift
    a = contact_state(perfect, ball_frames(perfect, 0.2), q)
    b = contact_state(model, ball_frames(model, 0.2, 0.0, 0.5), moved)
    np.testing.assert_allclose(b.force, a.force, rtol=1e-9, atol=1e-9 * np.abs(a.force).max())
    assert np.abs(b.tangent - a.tangent).max() <= 1e-9 * np.abs(a.tangent).max()
