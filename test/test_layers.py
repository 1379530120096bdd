# SPDX-License-Identifier: Apache-2.0
"""The pure core stays pure: no module under bag/, model/, solvers/, analysis/ or axis/ imports
rclpy, a ROS message or interface package, or the project's adapters (ros/, cli/, bench/) —
checked on the import statements themselves (ast, every import in the module, also inside
functions), and by importing the whole core in a fresh interpreter; and replay, offline, loads
no ROS either."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ballscrew_ros"
PURE = ("bag", "model", "solvers", "analysis", "axis")
#: ROS client libraries and tools (the message packages are found by their name's suffix)
ROS_MODULES = {
    "rclpy",
    "rosbag2_py",
    "launch",
    "launch_ros",
    "ament_index_python",
    "tf2_ros",
    "message_filters",
    "rosidl_runtime_py",
    "rosidl_parser",
    "rpyutils",
}
ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces")
#: the project's own layers that sit on ROS (the benchmarks start nodes and import ros/)
ADAPTERS = ("ballscrew_ros.ros", "ballscrew_ros.cli", "ballscrew_ros.bench")


def imported_modules(path: Path) -> set[str]:
    """Absolute names of every module an import statement in ``path`` names."""
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def needs_ros(name: str) -> bool:
    """Whether importing the module ``name`` needs ROS or one of the project's adapters."""
    top = name.split(".")[0]
    return (
        top in ROS_MODULES
        or top.endswith(ROS_SUFFIXES)
        or top.startswith("rosidl_")
        or any(name == a or name.startswith(a + ".") for a in ADAPTERS)
    )


def ros_imports(path: Path) -> list[str]:
    """The imports of ``path`` that need ROS."""
    return [name for name in sorted(imported_modules(path)) if needs_ros(name)]


def pure_modules() -> list[Path]:
    return sorted(p for layer in PURE for p in (PACKAGE / layer).rglob("*.py"))


def test_the_check_sees_ros_imports():
    """The checker flags what the ROS adapters import (so a clean result below means something),
    relative imports included."""
    assert "rclpy" in ros_imports(PACKAGE / "ros" / "bag_player.py")
    assert "rosgraph_msgs.msg" in ros_imports(PACKAGE / "ros" / "bag_player.py")
    assert "ballscrew_ros.bag.errors" in imported_modules(PACKAGE / "bag" / "rosmsg.py")
    assert "ballscrew_ros.ros.environment" in ros_imports(PACKAGE / "bench" / "node.py")
    assert needs_ros("ballscrew_ros.bench") and needs_ros("ballscrew_ros.bench.model")
    assert not needs_ros("ballscrew_ros.session") and not needs_ros("ballscrew_ros.benchmarks")


@pytest.mark.parametrize("path", pure_modules(), ids=lambda p: p.relative_to(PACKAGE).as_posix())
def test_pure_module_imports_no_ros(path: Path):
    assert ros_imports(path) == [], (
        f"{path.relative_to(ROOT)} imports {ros_imports(path)}: the pure core imports no ROS; "
        "put ROS-facing code under ballscrew_ros/ros/"
    )


#: a module that only ROS gives: a client library, rosidl, a message or interface package, or
#: a package's generated ``.msg`` module (rosbags' own ``rosbags.typesys.msg`` is its .msg
#: parser, not a message package)
LOADED_ROS = (
    "import sys\n"
    "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rpyutils')"
    " or m.split('.')[0].startswith('rosidl_')"
    " or m.split('.')[0].endswith(('_msgs', '_srvs', '_interfaces'))"
    " or (m.endswith('.msg') and m.split('.')[0] != 'rosbags')))"
)


def ros_modules_loaded_by(*steps: list[str]) -> list[list[str]]:
    """The ROS modules in sys.modules after each step of imports, in one fresh interpreter."""
    code = "".join("".join(f"import {m}\n" for m in step) + LOADED_ROS + "\n" for step in steps)
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return [ast.literal_eval(line) for line in done.stdout.splitlines()]


@pytest.mark.slow
def test_importing_the_core_loads_no_ros():
    """Transitively too: importing every pure module pulls in no rclpy and no message package."""
    modules = [".".join(p.relative_to(ROOT).with_suffix("").parts) for p in pure_modules()]
    modules = [m.removesuffix(".__init__") for m in modules]
    assert ros_modules_loaded_by(modules) == [[]]


def test_replay_and_the_axis_load_no_ros():
    """An offline replay needs no ROS install: ``ballscrew_ros.replay`` (bag in, the driver, bag
    out) and the axis layer load no rclpy and no message package; the check sees what the node's
    message conversion loads, imported next."""
    loaded, seen = ros_modules_loaded_by(
        [
            "ballscrew_ros.replay",
            "ballscrew_ros.axis",
            "ballscrew_ros.axis.driver",
            "ballscrew_ros.recording",
        ],
        ["ballscrew_ros.ros.convert"],
    )
    assert loaded == [], f"importing replay and the axis layer loaded {', '.join(loaded)}"
    assert {"geometry_msgs", "geometry_msgs.msg", "builtin_interfaces.msg"} <= set(seen), seen


#: the offline simulator's modules (ballscrew-sim's runs and their outputs)
OFFLINE_SIMULATOR = ("ballscrew_ros.simulate", "ballscrew_ros.sim_outputs")


@pytest.mark.parametrize(
    "path", sorted((PACKAGE / "ros").glob("*.py")), ids=lambda p: p.relative_to(PACKAGE).as_posix()
)
def test_the_node_adapters_import_no_offline_simulator(path: Path):
    """A model fact the node reports (the preload's two forms in /diagnostics) comes from the
    model layer, which the offline simulator reads as well, not from the simulator."""
    found = sorted(
        n
        for n in imported_modules(path)
        if any(n == m or n.startswith(m + ".") for m in OFFLINE_SIMULATOR)
    )
    assert found == [], (
        f"{path.relative_to(ROOT)} imports {found}: take the model's facts "
        "from ballscrew_ros/model/"
    )


def test_the_simulator_check_sees_an_import_of_it():
    assert "ballscrew_ros.simulate.static_summary" in imported_modules(PACKAGE / "cli" / "sim.py")
