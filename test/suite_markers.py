# SPDX-License-Identifier: Apache-2.0
"""Which tests need ROS: read from a test module's syntax tree, so that a new test that takes a
ROS_DOMAIN_ID is in the ``ros`` layer without anyone remembering to mark it.

A test needs ROS when it calls ``domain()`` (the suite's only source of ROS_DOMAIN_IDs), or
uses a module-level name that does: a constant (``DOMAIN_ID = domain(44)``), a helper function,
or a fixture it takes as an argument — followed through the module until nothing changes."""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

#: the names that stand for a ROS domain in a test module (domains.domain)
SEEDS = frozenset({"domain"})


def _names(node: ast.AST) -> set[str]:
    """Every name ``node`` reads (with decorators), and the arguments of a function (fixtures)."""
    found = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        found |= {a.arg for a in (*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs)}
    return found


@cache
def ros_names(path: Path) -> frozenset[str]:
    """The module-level names of ``path`` (tests, fixtures, helpers, constants) that need ROS."""
    uses: dict[str, set[str]] = {}
    for node in ast.parse(path.read_text(), str(path)).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            uses[node.name] = _names(node)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                for name in _names(target):
                    uses[name] = _names(node.value)
    ros = set(SEEDS)
    changed = True
    while changed:
        changed = False
        for name, read in uses.items():
            if name not in ros and read & ros:
                ros.add(name)
                changed = True
    return frozenset(ros - SEEDS)
