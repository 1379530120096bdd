# SPDX-License-Identifier: Apache-2.0
"""Defaults written once: ξ = 0.5 is operating_point.DEFAULT_POSITION, the backend "auto" is
solvers/backend.DEFAULT_BACKEND (with the choices in BACKENDS), a study's and a dataset's
optional keys are config/study_defaults.yaml's, and a CLI's defaults are its inputs
dataclass's (``default=D.x``), checked on the package's source (ast) and on the parsers."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
from pathlib import Path

from ballscrew_ros.analysis.measured_run import RunChannels
from ballscrew_ros.analysis.twin import TwinSettings
from ballscrew_ros.analysis.twin_run import TwinInputs
from ballscrew_ros.cli import twin as twin_cli
from ballscrew_ros.schema import SPEC
from ballscrew_ros.study import dataset_spec, spec
from ballscrew_ros.study.defaults import SECTIONS, file_defaults

PACKAGE = Path(__file__).resolve().parents[1] / "ballscrew_ros"
#: where each default is written, the one place
HOMES = {"position": PACKAGE / "operating_point.py", "backend": PACKAGE / "solvers" / "backend.py"}


@functools.cache
def _sources() -> list[tuple[Path, ast.AST]]:
    return [(p, ast.parse(p.read_text(), str(p))) for p in sorted(PACKAGE.rglob("*.py"))]


def _is(node: ast.AST | None, value: object) -> bool:
    return (
        isinstance(node, ast.Constant) and type(node.value) is type(value) and node.value == value
    )


def _position_defaults(tree: ast.AST) -> list[int]:
    """Lines where a ξ (a name with position or xi) gets the literal 0.5 as its default."""
    lines = []
    for node in ast.walk(tree):
        pairs: list[tuple[str, ast.AST | None]] = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            args = node.args
            positional = args.posonlyargs + args.args
            pairs += list(
                zip(
                    [a.arg for a in positional[len(positional) - len(args.defaults) :]],
                    args.defaults,
                )
            )
            pairs += [(a.arg, d) for a, d in zip(args.kwonlyargs, args.kw_defaults)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            pairs.append((node.target.id, node.value))
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument":
            first = node.args[0] if node.args else None
            flag = first.value if isinstance(first, ast.Constant) else ""
            pairs += [(str(flag), k.value) for k in node.keywords if k.arg == "default"]
        lines += [
            node.lineno
            for name, value in pairs
            if ("position" in name or "xi" in name) and _is(value, 0.5)
        ]
    return lines


def test_the_start_position_default_is_written_once():
    found = [
        f"{path.relative_to(PACKAGE)}:{line}"
        for path, tree in _sources()
        if path != HOMES["position"]
        for line in _position_defaults(tree)
    ]
    assert not found, f"ξ = 0.5 written again (use operating_point.DEFAULT_POSITION): {found}"


def _auto_literals(tree: ast.AST) -> list[int]:
    """Lines of the text "auto" in code (docstrings and matplotlib's shading= aside)."""
    docstrings = {
        id(n.body[0].value)
        for n in ast.walk(tree)
        if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef))
        and n.body
        and isinstance(n.body[0], ast.Expr)
    }
    shading = {
        id(k.value)
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        for k in n.keywords
        if k.arg == "shading"
    }
    return [
        n.lineno
        for n in ast.walk(tree)
        if _is(n, "auto") and id(n) not in docstrings and id(n) not in shading
    ]


def test_the_backend_default_and_choices_are_written_once():
    found = [
        f"{path.relative_to(PACKAGE)}:{line}"
        for path, tree in _sources()
        if path != HOMES["backend"]
        for line in _auto_literals(tree)
    ]
    assert not found, f'"auto" written again (use solvers.backend.DEFAULT_BACKEND): {found}'
    home = _auto_literals(ast.parse(HOMES["backend"].read_text()))
    assert len(home) == 2  # BACKENDS and DEFAULT_BACKEND


def test_a_scan_finds_what_it_looks_for():
    """The scans above can fail: they find a written-again default."""
    tree = ast.parse(
        'def f(position: float = 0.5, backend: str = "auto"): pass\n'
        "class C:\n    xi: float = 0.5\n"
        'p.add_argument("--position", default=0.5)\n'
    )
    assert _position_defaults(tree) == [1, 3, 4] and _auto_literals(tree) == [1]


def _defaults(parser: argparse.ArgumentParser) -> dict[str, object]:
    return {a.dest: a.default for a in parser._actions}


def test_the_twin_cli_takes_its_defaults_from_its_inputs_dataclasses():
    got = _defaults(twin_cli.build_parser())
    run, channels = TwinSettings(), RunChannels(accel="a")
    expected = {
        "position": run.position,
        "backend": run.backend,
        "max_lag": run.max_lag,
        "resolution": run.options.resolution,
        "units": channels.accel_units,
        "axis": channels.axis,
        "position_units": channels.position_units,
        "velocity_units": channels.velocity_units,
        "motion_cutoff": channels.cutoff_hz,
    }
    assert {k: got[k] for k in expected} == expected
    assert {f.name for f in dataclasses.fields(TwinSettings)} >= {"position", "backend"}
    # every option is a field of the run's inputs, with the field's default: an option the
    # parser has but TwinInputs lacks would be parsed and then dropped
    fields = {f.name: f for f in dataclasses.fields(TwinInputs)}
    assert set(got) - {"help"} == set(fields)
    for name, f in fields.items():
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        assert got[name] == (None if default is dataclasses.MISSING else default), name


#: the defaults of a study's and a dataset's keys that other files share, by key: each is
#: read from its one home in Python, by name
SHARED_HOMES = {
    "position": "DEFAULT_POSITION",
    "backend": "DEFAULT_BACKEND",
    "output_period": "DEFAULT_OUTPUT_PERIOD",
}


def _study_default_keys() -> set[str]:
    """Every key config/study_defaults.yaml gives a default (its sections' and steady_state's)."""
    keys = {k for section in SECTIONS for k in file_defaults(section)}
    return keys | set(file_defaults("sweep")["steady_state"])


def _gets_with_a_default(tree: ast.AST, keys: set[str]) -> list[int]:
    """Lines of ``x.get("key", default)`` for one of ``keys``, the default anything but the
    name of its home (SHARED_HOMES): a default written again beside the file that holds it."""
    return [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and getattr(node.func, "attr", "") == "get"
        and len(node.args) == 2
        and isinstance(node.args[0], ast.Constant)
        and node.args[0].value in keys
        and not (
            isinstance(node.args[1], ast.Name)
            and node.args[1].id == SHARED_HOMES.get(node.args[0].value)
        )
    ]


def test_the_study_and_dataset_defaults_are_written_once():
    keys = _study_default_keys() | set(SHARED_HOMES)
    found = [
        f"{path.relative_to(PACKAGE)}:{line}"
        for path, tree in _sources()
        if path.parent.name == "study"
        for line in _gets_with_a_default(tree, keys)
    ]
    assert not found, f"a study default written again (config/study_defaults.yaml): {found}"
    # the settings' dataclasses hold none: a field without a default is filled by the parser
    for cls in (spec.Axis, spec.SteadyState, spec.Sweep, spec.TimeHistory, spec.Study):
        assert all(f.default is dataclasses.MISSING for f in dataclasses.fields(cls)), cls
    assert all(f.default is dataclasses.MISSING for f in dataclasses.fields(dataset_spec.Dataset))


def test_the_study_defaults_file_holds_the_optional_keys_and_no_other():
    """Each section holds a default of each optional key of its part of the file format."""
    sweep = file_defaults("sweep")
    assert set(sweep) == set(spec.SWEEP_KEYS) - {"start", "stop", "step"}
    assert set(sweep["steady_state"]) == set(spec.STEADY_KEYS)
    assert set(file_defaults("time_history")) == {
        f.name for f in dataclasses.fields(spec.TimeHistory)
    } - {"duration"}
    settings = {f.name for f in dataclasses.fields(dataset_spec.Dataset) if SPEC in f.metadata}
    # a dataset's backend is its own ("fast": many runs), not the runs' DEFAULT_BACKEND
    assert set(file_defaults("dataset")) == settings - {"duration", "position", "output_period"}
    assert list(file_defaults("axis")) == ["rpm"]  # one feed key, that follows the lead


def test_the_study_defaults_scan_finds_a_default_written_again():
    tree = ast.parse(
        'a = d.get("min_step", 5.0)\n'
        'b = d.get("backend", "auto")\n'
        'c = d.get("backend", DEFAULT_BACKEND)\n'
        'e = d.get("label", "x")\n'
        'f = d.get("tolerance", TOLERANCE)\n'
    )
    assert _gets_with_a_default(tree, _study_default_keys() | set(SHARED_HOMES)) == [1, 2, 5]
