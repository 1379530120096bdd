# SPDX-License-Identifier: Apache-2.0
"""Defaults written once: ξ = 0.5 is operating_point.DEFAULT_POSITION, the backend "auto" is
solvers/backend.DEFAULT_BACKEND (with the choices in BACKENDS), and a CLI's defaults are its
inputs dataclass's (``default=D.x``), checked on the package's source (ast) and on the parsers."""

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
