# SPDX-License-Identifier: Apache-2.0
"""The parameter tree: defaults, overrides, and errors that name the field, value and range."""

from __future__ import annotations

import math

import pytest

from ballscrew_ros.params import ParameterError, load_params, parse_overrides, to_dict


def test_defaults_are_table_1(params):
    g = params.geometry
    assert (g.table_mass, g.lead, g.screw_length, g.pitch_radius, g.ball_radius) == (
        58.0,
        0.016,
        1.0,
        0.021,
        0.00357,
    )
    assert math.isclose(g.alpha0, math.pi / 4)
    assert params.preload.axial_preload == 1690.0
    assert params.integrator.dt == 1e-6 and params.integrator.tol_displacement == 1e-9


def test_override_and_roundtrip():
    p = load_params(overrides={"preload.axial_preload": "2000", "shaft.support": "fixed_free"})
    assert p.preload.axial_preload == 2000.0 and p.shaft.support == "fixed_free"
    assert to_dict(p)["preload"]["axial_preload"] == 2000.0


@pytest.mark.parametrize(
    "overrides, words",
    [
        ({"preload.axial_preload": -5}, ["preload.axial_preload", "-5", "out of range", "(0"]),
        ({"geometry.contact_angle_deg": 95}, ["geometry.contact_angle_deg", "95", "[5, 85]"]),
        ({"shaft.support": "clamped"}, ["shaft.support", "clamped", "fixed_pinned"]),
        ({"preload.axial_preloud": 1}, ["preload.axial_preloud", "unknown parameter"]),
        ({"nonsense.key": 1}, ["nonsense", "unknown parameter group"]),
        ({"integrator.dt": "fast"}, ["integrator.dt", "expected a number", "fast"]),
        ({"integrator.max_iterations": 2.5}, ["integrator.max_iterations", "whole number"]),
        ({"shaft.deformable": "perhaps"}, ["shaft.deformable", "true or false"]),
        ({"integrator.dt": float("nan")}, ["integrator.dt", "not finite"]),
    ],
)
def test_bad_values_name_field_value_and_range(overrides, words):
    with pytest.raises(ParameterError) as err:
        load_params(overrides=overrides)
    for w in words:
        assert w in str(err.value)


def test_bad_files(tmp_path):
    with pytest.raises(ParameterError, match="cannot read"):
        load_params(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("preload: [1, 2\n")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_params(bad)
    partial = tmp_path / "partial.yaml"
    partial.write_text("ballscrew:\n  damping:\n    zeta: 0.02\n")
    assert load_params(partial).damping.zeta == 0.02
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("damping:\n  zeta_typo: 0.02\n")
    with pytest.raises(ParameterError, match="damping.zeta_typo"):
        load_params(wrong)


def test_consistency_check():
    with pytest.raises(ParameterError, match="ball_radius"):
        load_params(overrides={"geometry.screw_groove_radius": 0.003})


def test_parse_overrides():
    assert parse_overrides(["a.b=1", " c.d = x "]) == {"a.b": "1", "c.d": "x"}
    with pytest.raises(ParameterError, match="dotted.key=value"):
        parse_overrides(["novalue"])


def test_preload_as_force_or_interference(tmp_path):
    """One of the two forms: a layer (file, overrides) giving one replaces the shipped force;
    one layer giving both, or a tree with neither, is an error naming both keys."""
    p = load_params(overrides={"preload.interference": "3.0e-6"})
    assert p.preload.interference == 3e-6 and p.preload.axial_preload is None
    f = tmp_path / "interference.yaml"
    f.write_text("ballscrew:\n  preload:\n    interference: 4.0e-6\n")
    assert load_params(f).preload.interference == 4e-6
    back = load_params(f, {"preload.axial_preload": 2000})  # the override's form wins
    assert back.preload.axial_preload == 2000.0 and back.preload.interference is None
    assert p.replace({"preload.axial_preload": 1500}).preload.interference is None
    both = {"preload.axial_preload": 2000, "preload.interference": 3e-6}
    with pytest.raises(ParameterError, match="axial_preload.*interference.*not both"):
        load_params(overrides=both)
    f.write_text("preload:\n  axial_preload: 2000\n  interference: 3.0e-6\n")
    with pytest.raises(ParameterError, match="not both"):
        load_params(f)
    with pytest.raises(ParameterError, match="one of them"):
        load_params(overrides={"preload.axial_preload": None})
    with pytest.raises(ParameterError, match="preload.interference.*out of range"):
        load_params(overrides={"preload.interference": -1e-6})
    with pytest.raises(ParameterError, match="contact.stiffness_scale.*out of range"):
        load_params(overrides={"contact.stiffness_scale": 0})
    assert to_dict(p)["preload"] == {"axial_preload": None, "interference": 3e-6}
