# SPDX-License-Identifier: Apache-2.0
"""Issue 23 items 6 and 12: model parameter files that describe no real screw, an empty file
and a key given twice are refused with a message naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from ballscrew_ros.params import ParameterError, load_params
from ballscrew_ros.session import Session
from ballscrew_ros.yaml_io import YamlInputError, load_yaml


def session_of(overrides: dict) -> Session:
    return Session(load_params(overrides=overrides), backend="reference")


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"preload.axial_preload": 9e5}, "preload.axial_preload"),
        ({"geometry.balls_per_section": 23, "preload.axial_preload": 1e5}, "preload.axial_preload"),
        ({"preload.interference": 9e-5}, "preload.interference"),
    ],
)
def test_a_preload_beyond_what_the_balls_carry_is_refused(overrides: dict, key: str) -> None:
    with pytest.raises(ParameterError, match=rf"{key}: .*static load rating"):
        session_of(overrides)


@pytest.mark.parametrize("balls", [1, 22, 48])
def test_a_ball_count_the_loaded_turns_do_not_hold(balls: int) -> None:
    with pytest.raises(
        ParameterError,
        match=rf"geometry.balls_per_section = {balls}: the "
        "loaded turns .* hold N_int = 46 balls",
    ):
        session_of({"geometry.balls_per_section": balls})


def test_the_shipped_preload_is_inside_the_rating(params) -> None:
    from ballscrew_ros.model.build import build_model

    model = build_model(params)
    assert model.q0 < 0.1 * model.max_ball_load  # the paper's screw: about 1 % of it


@pytest.mark.parametrize("mass", [1e-30, 1e30])
def test_masses_no_machine_has(mass: float) -> None:
    with pytest.raises(ParameterError, match=r"geometry.table_mass = .* out of range"):
        load_params(overrides={"geometry.table_mass": mass})
    with pytest.raises(ParameterError, match=r"shaft.mass_axial = .* out of range"):
        load_params(overrides={"shaft.mass_axial": 1e-30})


def test_a_screw_shorter_than_the_nut() -> None:
    with pytest.raises(
        ParameterError,
        match=r"geometry.screw_length = 0.05 m is too short "
        "for the nut",
    ):
        load_params(overrides={"geometry.screw_length": 0.05})


@pytest.mark.parametrize("text", ["", "# nothing\n", "{}\n", "ballscrew: {}\n", "ballscrew:\n"])
def test_an_empty_parameter_file_is_no_parameters(tmp_path: Path, text: str) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError, match="no parameters given|expected a mapping"):
        load_params(path)


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("preload:\n  axial_preload: 1000\n  axial_preload: 2000\n", 3),
        ("preload: {axial_preload: 1000, axial_preload: 2000}\n", 1),
        ("geometry:\n  lead: 0.01\ngeometry:\n  pitch_radius: 0.02\n", 3),
        ("- {a: 1, b: 2, a: 3}\n", 1),
    ],
)
def test_a_key_given_twice_is_refused(text: str, line: int) -> None:
    with pytest.raises(YamlInputError, match=rf"line {line}: key .* is given twice"):
        load_yaml(text, "p.yaml")


def test_equal_keys_in_different_mappings_and_typed_keys_pass() -> None:
    assert load_yaml("a: {x: 1}\nb: {x: 2}\n", "s") == {"a": {"x": 1}, "b": {"x": 2}}
    assert load_yaml("1: a\n'1': b\n", "s") == {1: "a", "1": "b"}
    assert load_yaml("- x: 1\n- x: 2\n", "s") == [{"x": 1}, {"x": 2}]
    assert load_yaml("a: [x, x]\n", "s") == {"a": ["x", "x"]}


def test_a_duplicate_key_in_a_parameter_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("preload:\n  axial_preload: 1000\n  axial_preload: 2000\n")
    with pytest.raises(
        ParameterError,
        match=r"p.yaml: line 3: key 'axial_preload' is given "
        r"twice in one mapping \(first at line 2\)",
    ):
        load_params(path)
