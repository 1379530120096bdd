# SPDX-License-Identifier: Apache-2.0
"""Issue 21 item 4: one Load for scenarios, studies, G-code and the node. It is the only load
dataclass of the package (beside the integrator's array form newmark.BlockLoad and the command
AxisCommand, which holds a Load's fields), and its Specs are the ranges the scenario checker,
the study reader and the G-code parser enforce, each message naming the key and the unit."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

import ballscrew_ros
from ballscrew_ros.motion.gcode import ProgramError, parse
from ballscrew_ros.operating_point import LOAD_KEYS, TWO_PI, ZERO3, Load
from ballscrew_ros.params import ParameterError
from ballscrew_ros.schema import spec_of
from ballscrew_ros.session import AxisCommand
from ballscrew_ros.simulate import build_scenario, scenario_from_mapping
from ballscrew_ros.study.spec import StudyError, study_from_mapping

PACKAGE = Path(ballscrew_ros.__file__).resolve().parent
#: the classes that may hold a load's force and amplitude: the Load and the integrator's
#: per-block arrays (the session's command holds a Load: AxisCommand.load)
LOAD_HOLDERS = {
    ("operating_point.py", "Load"),
    ("solvers/newmark.py", "BlockLoad"),
}


def _classes_with_fields() -> dict[tuple[str, str], set[str]]:
    """(module path, class name) → the names of its annotated class attributes."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                out[(path.relative_to(PACKAGE).as_posix(), node.name)] = {
                    s.target.id
                    for s in node.body
                    if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)
                }
    return out


def test_the_one_load_is_the_only_load_dataclass():
    classes = _classes_with_fields()
    loads = {
        key
        for key, names in classes.items()
        if key[1].endswith("Load") and names & {"force", "amplitude"}
    }
    assert loads == LOAD_HOLDERS
    holders = {key for key, names in classes.items() if {"force", "amplitude"} <= names}
    assert holders == LOAD_HOLDERS
    assert [key for key in classes if key[1] == "Load"] == [("operating_point.py", "Load")]


def _range(key: str, unit: str | None = None, scale: float = 1.0) -> str:
    """The range text of a Load field's Spec (in ``unit`` with ``scale`` applied: ω in Hz)."""
    spec = spec_of(Load, key)
    return f"[{spec.lo * scale:g}, {spec.hi * scale:g}] {unit or spec.unit}"


def test_the_scenario_checker_enforces_the_load_spec():
    with pytest.raises(ParameterError) as err:
        build_scenario(scenario_from_mapping({"force": [0.0, 0.0, 2e6]}, "s.yaml"), {})
    assert str(err.value) == f"s.yaml: force[z] = 2e+06 N is out of range {_range('force')}"
    with pytest.raises(ParameterError) as err:
        scenario_from_mapping({"excitation": {"amplitude": [0.0, 0.0, 1.0], "omega": -5}}, "s.yaml")
    assert str(err.value) == (
        f"s.yaml: excitation.omega = -5 rad/s is out of range {_range('omega')}"
    )


def test_the_study_reader_enforces_the_load_spec():
    base = {"name": "s", "kind": "time_history", "time_history": {"duration": 0.01}}
    with pytest.raises(StudyError) as err:
        study_from_mapping({**base, "load": {"amplitude": -2e6, "omega": 50.0}})
    assert str(err.value) == (f"load.amplitude = -2e+06 N is out of range {_range('amplitude')}")
    study = study_from_mapping({**base, "load": {"force": 100.0, "amplitude": 5.0, "omega": 50.0}})
    assert study.cases[0].load == Load.axial(100.0, 5.0, 50.0)  # the file's axial numbers


def test_the_gcode_parser_enforces_the_load_spec():
    with pytest.raises(ProgramError) as err:
        parse("G0 Z1 (LOAD AZ=2e6)")
    assert str(err.value) == f"line 1: LOAD AZ = 2e+06 N is out of range {_range('amplitude')}"
    with pytest.raises(ProgramError) as err:  # FREQ in Hz: ω's range over 2π
        parse("G0 Z1 (LOAD FREQ=2e5)")
    assert str(err.value) == (
        f"line 1: LOAD FREQ = 200000 Hz is out of range "
        f"{_range('omega', 'Hz', 1.0 / (2 * math.pi))}"
    )
    (block,) = parse("G0 Z1 (LOAD Z=-300 FREQ=50)").blocks
    assert block.load == Load.axial(force=-300.0, omega=2 * math.pi * 50.0)


def test_the_load_helpers():
    assert LOAD_KEYS == ("force", "amplitude", "omega")
    load = Load.from_hz((1.0, 2.0, 3.0), (0.0, 0.0, 4.0), 200.0)
    assert load.omega == TWO_PI * 200.0 and load.frequency_hz == pytest.approx(200.0, rel=1e-15)
    assert load.harmonic and not Load.axial(force=5.0, omega=10.0).harmonic
    assert load.with_axial("force", 7.0).force == (1.0, 2.0, 7.0)
    assert load.with_axial("omega", 9.0).omega == 9.0
    assert AxisCommand(feed_velocity=0.1, load=load).load is load
    assert AxisCommand().load == Load()  # no load by default
    assert Load() == Load.axial() == Load.from_hz(ZERO3, ZERO3, 0.0)  # no load


def test_excite_freq_is_checked_in_hz(capsys):
    """ballscrew-sim's --excite-freq is f [Hz] as FREQ= is: refused in Hz, before any run."""
    from ballscrew_ros.cli.sim import main

    assert main(["run", "--excite-freq", "-5"]) == 2
    assert (
        f"--excite-freq = -5 Hz is out of range {_range('omega', 'Hz', 1 / (2 * math.pi))}"
        in capsys.readouterr().err
    )
