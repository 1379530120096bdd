# SPDX-License-Identifier: Apache-2.0
"""Every ROS_DOMAIN_ID of the suite comes from test/domains.py: the base moves the whole suite
and no test file writes a domain number of its own (read from the test files' syntax trees)."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest
from domains import BASE_VARIABLE, MAX_DOMAIN, base, domain

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "test"
#: parameter names that hold a ROS_DOMAIN_ID (or the first of a range of them)
DOMAIN_PARAMETERS = ("domain_id", "domain", "domain_base")
#: command-line options that take a ROS_DOMAIN_ID
DOMAIN_OPTIONS = ("--domain", "--domain-id", "--domain-base")
ENV_NAME = "ROS_DOMAIN_ID"


def _is_number(node: ast.AST) -> bool:
    """An int literal, or a string literal of digits (an environment value)."""
    return isinstance(node, ast.Constant) and (
        (isinstance(node.value, int) and not isinstance(node.value, bool))
        or (isinstance(node.value, str) and node.value.strip().isdigit())
    )


def _domain_index(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int | None:
    names = [a.arg for a in (*fn.args.posonlyargs, *fn.args.args)]
    if names and names[0] in ("self", "cls"):
        names = names[1:]
    return next((i for i, n in enumerate(names) if n in DOMAIN_PARAMETERS), None)


def domain_callables(trees: list[ast.Module]) -> dict[str, tuple[int, str]]:
    """name -> (position, keyword) of the domain argument of every function or class defined in
    ``trees`` that takes one; a fixture that returns such a function counts under its own name
    (``axis(domain(10), ...)``)."""
    found: dict[str, tuple[int, str]] = {}
    for tree in trees:
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                init = next(
                    (
                        f
                        for f in node.body
                        if isinstance(f, ast.FunctionDef) and f.name == "__init__"
                    ),
                    None,
                )
                if init is not None and (i := _domain_index(init)) is not None:
                    found[node.name] = (i, _arg_name(init, i))
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if (i := _domain_index(node)) is not None:
                    found[node.name] = (i, _arg_name(node, i))
                inner = {f.name: f for f in node.body if isinstance(f, ast.FunctionDef)}
                for stmt in node.body:  # return start / yield start
                    value = getattr(stmt, "value", None)
                    if isinstance(value, ast.Yield):
                        value = value.value
                    if (
                        isinstance(value, ast.Name)
                        and value.id in inner
                        and (i := _domain_index(inner[value.id])) is not None
                    ):
                        found[node.name] = (i, _arg_name(inner[value.id], i))
    return found


def _arg_name(fn: ast.FunctionDef | ast.AsyncFunctionDef, index: int) -> str:
    names = [a.arg for a in (*fn.args.posonlyargs, *fn.args.args)]
    return names[index + (names[:1] in (["self"], ["cls"]))]


def _callee(call: ast.Call) -> str:
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def hard_coded_domains(tree: ast.Module, callables: dict[str, tuple[int, str]]) -> list[str]:
    """Where ``tree`` writes a ROS_DOMAIN_ID as a number instead of taking it from domain()."""
    found: list[str] = []

    def say(node: ast.AST, what: str) -> None:
        found.append(f"line {node.lineno}: {what}")

    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and _is_number(node.value):
            for target in node.targets:
                if isinstance(target, ast.Name) and "DOMAIN" in target.id.upper():
                    say(node, f"{target.id} = {node.value.value!r}")
                if (
                    isinstance(target, ast.Subscript)
                    and isinstance(target.slice, ast.Constant)
                    and target.slice.value == ENV_NAME
                ):
                    say(node, f"[{ENV_NAME!r}] = {node.value.value!r}")
        elif isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == ENV_NAME and _is_number(value):
                    say(node, f"{{{ENV_NAME!r}: {value.value!r}}}")
        elif isinstance(node, (ast.List, ast.Tuple)):
            items = node.elts
            for option, value in zip(items, items[1:]):
                if (
                    isinstance(option, ast.Constant)
                    and option.value in DOMAIN_OPTIONS
                    and _is_number(value)
                ):
                    say(node, f"{option.value} {value.value!r}")
        elif isinstance(node, ast.Call):
            name = _callee(node)
            args = node.args
            if (
                name in ("setenv", "putenv", "setdefault")
                and len(args) >= 2
                and isinstance(args[0], ast.Constant)
                and args[0].value == ENV_NAME
                and _is_number(args[1])
            ):
                say(node, f"{name}({ENV_NAME!r}, {args[1].value!r})")
            if name in callables:
                index, keyword = callables[name]
                if len(args) > index and _is_number(args[index]):
                    say(node, f"{name}(... {args[index].value!r} ...)")
            for kw in node.keywords:
                if kw.arg in DOMAIN_PARAMETERS and _is_number(kw.value):
                    say(node, f"{name}({kw.arg}={kw.value.value!r})")
            if name == "parametrize" and args and isinstance(args[0], (ast.Constant, ast.Tuple)):
                names = (
                    args[0].value.replace(" ", "").split(",")
                    if isinstance(args[0], ast.Constant)
                    else [getattr(e, "value", "") for e in args[0].elts]
                )
                slots = [i for i, n in enumerate(names) if n in DOMAIN_PARAMETERS]
                for case in args[1].elts if len(args) > 1 and hasattr(args[1], "elts") else []:
                    values = case.elts if isinstance(case, ast.Tuple) else [case]
                    for i in slots:
                        if i < len(values) and _is_number(values[i]):
                            say(case, f"parametrize {names[i]}={values[i].value!r}")
    return sorted(set(found), key=lambda s: int(s.split()[1].rstrip(":")))


def _trees(paths: list[Path]) -> list[ast.Module]:
    return [ast.parse(p.read_text(), str(p)) for p in paths]


def _suite_callables() -> dict[str, tuple[int, str]]:
    """The domain-taking callables of the tests and of the package they call."""
    sources = sorted(TESTS.rglob("*.py")) + sorted((ROOT / "ballscrew_ros").rglob("*.py"))
    return domain_callables(_trees(sources))


def test_no_test_file_hard_codes_a_domain():
    callables = _suite_callables()
    assert {"AxisProcess", "Probe", "local_ros_env", "child_env", "axis"} <= callables.keys()
    found = {
        str(p.relative_to(ROOT)): hits
        for p in sorted(TESTS.rglob("*.py"))
        if p.name != "domains.py"
        if (hits := hard_coded_domains(ast.parse(p.read_text()), callables))
    }
    listed = "\n".join(f"{path} {hit}" for path, hits in found.items() for hit in hits)
    assert not found, f"ROS_DOMAIN_IDs written as numbers (use domains.domain(offset)):\n{listed}"


HARD_CODED = """
DOMAIN_ID = 44
env["ROS_DOMAIN_ID"] = "7"
monkeypatch.setenv("ROS_DOMAIN_ID", "12")
child = {"ROS_DOMAIN_ID": "13", "X": "1"}
argv = ["ballscrew-bench", "node", "--domain", 101]
proc = AxisProcess(20, log)
probe = Probe(domain_id=21)
proc, probe = axis(10, record=True)
proc, probe = start_axis(axis, 60, "command_timeout:=0.0")
@pytest.mark.parametrize(("domain", "mode"), [(32, []), (33, ["--one-process"])])
def test_x(domain, mode): ...
"""
DERIVED = """
DOMAIN_ID = domain(44)
env["ROS_DOMAIN_ID"] = str(domain(7))
proc = AxisProcess(domain(20), log, "pose_rate:=1000")
proc, probe = axis(domain(10), record=True)
argv = ["ballscrew-bench", "node", "--domain", str(domain(29))]
@pytest.mark.parametrize(("domain_id", "mode"), [(domain(32), []), (domain(33), ["-x"])])
def test_x(domain_id, mode): ...
"""
HARNESS = """
class AxisProcess:
    def __init__(self, domain_id, log, *params): ...
class Probe:
    def __init__(self, domain_id, name="probe"): ...
def start_axis(axis, domain_id, *params): ...
@pytest.fixture
def axis(tmp_path):
    def start(domain_id, *params, record=False): ...
    yield start
"""


def test_the_scan_finds_each_way_of_writing_a_domain():
    callables = domain_callables([ast.parse(HARNESS)])
    hits = hard_coded_domains(ast.parse(textwrap.dedent(HARD_CODED)), callables)
    lines = {int(h.split()[1].rstrip(":")) for h in hits}
    assert lines == set(range(2, 12)), hits  # every line of HARD_CODED but the def
    assert hard_coded_domains(ast.parse(textwrap.dedent(DERIVED)), callables) == []


def test_domain_adds_the_base_and_wraps_in_the_local_range(monkeypatch):
    monkeypatch.delenv(BASE_VARIABLE, raising=False)
    assert base() == 0 and domain(44) == 44
    monkeypatch.setenv(BASE_VARIABLE, "60")
    assert domain(10) == 70 and domain(44) == (60 + 44) % (MAX_DOMAIN + 1)
    for bad in ("x", "-1", str(MAX_DOMAIN + 1)):
        monkeypatch.setenv(BASE_VARIABLE, bad)
        with pytest.raises(ValueError, match=BASE_VARIABLE):
            base()
    monkeypatch.delenv(BASE_VARIABLE)
    with pytest.raises(ValueError, match="offset"):
        domain(MAX_DOMAIN + 1)
