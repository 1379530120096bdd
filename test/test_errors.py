# SPDX-License-Identifier: Apache-2.0
"""Issue 21 item 6: one error base. Every exception type the package defines is a
BallscrewError and keeps the built-in base it had (so `except ValueError` callers still work);
the command-line tools catch the package's errors, not a bare ValueError that would hide a
programming error; the parameter checks the tools rely on raise ParameterError."""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import ballscrew_ros
from ballscrew_ros.analysis.loaders import LoadError
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.axis.cascade import CascadeSettings
from ballscrew_ros.axis.commands import CommandRejected
from ballscrew_ros.bag import BagError
from ballscrew_ros.errors import BallscrewError, CommandError
from ballscrew_ros.motion.gcode import ProgramError
from ballscrew_ros.motion.program import EnvelopeError
from ballscrew_ros.node_settings import check_parameter, default_cascade
from ballscrew_ros.params import ParameterError
from ballscrew_ros.replay import ReplayError
from ballscrew_ros.ros.live_view import LiveViewError
from ballscrew_ros.ros.machine import machine_axes
from ballscrew_ros.ros.parameters import check_overrides
from ballscrew_ros.ros.program_client import LiveError, LiveInterrupted
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.study.runner import StudyRunError
from ballscrew_ros.study.spec import StudyError
from ballscrew_ros.yaml_io import YamlInputError

PACKAGE = Path(ballscrew_ros.__file__).parent
#: the built-in base each error type had before the package base: callers catch these
BUILTIN_BASES = {
    ParameterError: ValueError,
    ReplayError: ValueError,
    YamlInputError: ValueError,
    ProgramError: ValueError,
    LoadError: ValueError,
    AnalysisError: ValueError,
    StudyError: ValueError,
    CommandRejected: ValueError,
    CommandError: ValueError,
    ConvergenceError: RuntimeError,
    EnvelopeError: RuntimeError,
    StudyRunError: RuntimeError,
    LiveError: RuntimeError,
    LiveInterrupted: RuntimeError,
    LiveViewError: RuntimeError,
    BagError: Exception,
}
#: main() functions that still catch a bare ValueError, and why
BARE_VALUE_ERROR: dict[str, str] = {}


def package_exceptions() -> dict[str, type[BaseException]]:
    """Every public exception class defined in a module of the package, by qualified name."""
    found = {}
    for info in pkgutil.walk_packages([str(PACKAGE)], "ballscrew_ros."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if (
                inspect.isclass(obj)
                and issubclass(obj, BaseException)
                and obj.__module__ == module.__name__
                and not name.startswith("_")
            ):
                found[f"{module.__name__}.{name}"] = obj
    return found


def test_every_package_exception_is_a_ballscrew_error() -> None:
    found = package_exceptions()
    assert len(found) >= len(BUILTIN_BASES) + 10  # the bag errors too: the walk saw them
    outside = sorted(name for name, cls in found.items() if not issubclass(cls, BallscrewError))
    assert not outside, f"not under BallscrewError: {outside}"


@pytest.mark.parametrize("cls", list(BUILTIN_BASES), ids=lambda c: c.__name__)
def test_each_error_keeps_its_builtin_base(cls: type[BaseException]) -> None:
    assert issubclass(cls, BallscrewError) and issubclass(cls, BUILTIN_BASES[cls])


def _caught_names(handler: ast.ExceptHandler) -> set[str]:
    if handler.type is None:
        return {"<bare except>"}
    nodes = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return {n.id for n in nodes if isinstance(n, ast.Name)}


def test_the_tools_do_not_catch_a_bare_value_error() -> None:
    offenders = []
    for path in sorted((PACKAGE / "cli").glob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        mains = [f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == "main"]
        for main in mains:
            for node in ast.walk(main):
                if isinstance(node, ast.ExceptHandler) and "ValueError" in _caught_names(node):
                    offenders.append(f"{path.name}:{node.lineno}")
    unexplained = [o for o in offenders if o.split(":")[0] not in BARE_VALUE_ERROR]
    assert not unexplained, f"main() catches a bare ValueError: {unexplained}"
    # the exceptions listed still exist: remove an entry once its main() is fixed
    assert {o.split(":")[0] for o in offenders} == set(BARE_VALUE_ERROR)


def test_parameter_checks_raise_parameter_error(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="-p speed_factor:=banana: expected"):
        check_overrides(["-p", "speed_factor:=banana"])
    with pytest.raises(ParameterError, match="speed_factor"):
        check_parameter("speed_factor", -1.0)
    with pytest.raises(ParameterError, match="servo.nonsense: not a cascade servo setting"):
        default_cascade({"servo.nonsense": 1})
    with pytest.raises(ParameterError, match="axis 'q': no parameter file"):
        machine_axes(["q"], tmp_path)
    good = default_cascade()
    with pytest.raises(ParameterError, match="servo.kv = -1.0 must be a finite number > 0"):
        CascadeSettings(**{**vars(good), "kv": -1.0}).check()


def test_the_machine_tool_reports_a_missing_axis_file_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ballscrew_ros.cli.machine import main

    assert main(["--axes", "x", "--config-dir", str(tmp_path)]) == 2
    assert "ballscrew-machine: axis 'x': no parameter file" in capsys.readouterr().err
