# SPDX-License-Identifier: Apache-2.0
"""package.xml (what rosdep installs in a ROS install) and requirements*.txt (what pip installs
without ROS) name the same dependencies, and together they cover every module the package, the
launch file and the tests import; setup.py declares the pytest extra that `colcon test` needs."""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: rosdep key (package.xml) → pip distribution (requirements*.txt). The ROS wheels carry the
#: ROS package name with "ros-" in front and "-" for "_". ``mcap-ros2-support`` is the rosdep key
#: that brings the mcap reader/writer (it depends on ``mcap``, which the bag code imports).
ROSDEP_TO_PIP = {
    "rclpy": "ros-rclpy",
    "std_msgs": "ros-std-msgs",
    "geometry_msgs": "ros-geometry-msgs",
    "sensor_msgs": "ros-sensor-msgs",
    "diagnostic_msgs": "ros-diagnostic-msgs",
    "rosgraph_msgs": "ros-rosgraph-msgs",
    "std_srvs": "ros-std-srvs",
    "trajectory_msgs": "ros-trajectory-msgs",
    "rcl_interfaces": "ros-rcl-interfaces",
    "builtin_interfaces": "ros-builtin-interfaces",
    "python3-numpy": "numpy",
    "python3-scipy": "scipy",
    "python3-yaml": "PyYAML",
    "python3-matplotlib": "matplotlib",
    "python3-numba": "numba",
    "python3-tqdm": "tqdm",
    "python3-markdown": "Markdown",
    "mcap-ros2-support": "mcap",
    "python3-rosbags-pip": "rosbags",
    # test_depend
    "python3-pytest": "pytest",
    "python3-pytest-timeout": "pytest-timeout",
    "python3-hypothesis": "hypothesis",
    "python3-websockets": "websockets",
    "python3-ruff-pip": "ruff",
    "python3-mypy": "mypy",
}
#: used only by launch/feed_axis.launch.py, which runs in a ROS install: no pip-only counterpart
LAUNCH_ONLY = {"launch", "launch_ros", "ament_index_python", "robot_state_publisher"}
#: no rosdep key in rosdistro (the rosdistro "ruckig" and "foxglove-sdk" entries are the C++
#: library and the bridge, not these Python packages): requirements-ros.txt installs them
PIP_ONLY = {"dask", "distributed", "ruckig", "foxglove-sdk"}
#: pinned in requirements.txt for a reproducible pip-only install, brought in a ROS install by the
#: package named here
TRANSITIVE: dict[str, str] = {"zstandard": "mcap"}  # mcap requires zstandard
#: the pip-only install's DDS layer; a ROS install brings its own RMW
PIP_ONLY_INSTALL = {"ros-rmw-fastrtps-cpp"}

#: top-level module → the rosdep key or pip-only distribution that provides it
MODULE_TO_DEP = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "numba": "python3-numba",
    "tqdm": "python3-tqdm",
    "markdown": "python3-markdown",
    "mcap": "mcap-ros2-support",
    "rosbags": "python3-rosbags-pip",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "websockets": "python3-websockets",
    "ruff": "python3-ruff-pip",
    "mypy": "python3-mypy",
    "distributed": "distributed",
    "dask": "dask",
    "zstandard": "mcap-ros2-support",
    "ruckig": "ruckig",
    "foxglove": "foxglove-sdk",
    "setuptools": "python3-setuptools",
}


def package_xml_deps() -> dict[str, set[str]]:
    root = ET.parse(ROOT / "package.xml").getroot()
    deps: dict[str, set[str]] = {"build": set(), "exec": set(), "test": set()}
    for tag, kind in (
        ("buildtool_depend", "build"),
        ("exec_depend", "exec"),
        ("depend", "exec"),
        ("test_depend", "test"),
    ):
        deps[kind] |= {(e.text or "").strip() for e in root.findall(tag)}
    return deps


def requirements(name: str) -> dict[str, str]:
    """``{distribution: version}`` of one file, without the files it includes (``-r``)."""
    out = {}
    for line in (ROOT / name).read_text().splitlines():
        line = line.split("#")[0].strip()
        if line and not line.startswith("-"):
            dist, _, version = line.partition("==")
            out[dist.strip()] = version.strip()
    return out


def _imported_modules(paths: list[Path]) -> set[str]:
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def _third_party(names: set[str]) -> set[str]:
    local = {"ballscrew_ros"} | {p.stem for p in (ROOT / "test").rglob("*.py")}  # test helpers
    return {n for n in names if n not in sys.stdlib_module_names and n not in local}


def _dep_of_module(module: str) -> str:
    if module in MODULE_TO_DEP:
        return MODULE_TO_DEP[module]
    return module  # ROS packages: module name == ROS package name == rosdep key


def test_every_rosdep_key_has_its_pip_counterpart():
    deps = package_xml_deps()
    run, test = requirements("requirements.txt"), requirements("requirements-test.txt")
    for key in sorted(deps["exec"] - LAUNCH_ONLY):
        assert key in ROSDEP_TO_PIP, f"package.xml exec_depend {key}: add it to ROSDEP_TO_PIP"
        assert ROSDEP_TO_PIP[key] in run, f"{key}: {ROSDEP_TO_PIP[key]} not in requirements.txt"
    for key in sorted(deps["test"]):
        assert ROSDEP_TO_PIP.get(key) in test, f"test_depend {key}: not in requirements-test.txt"


def test_every_requirement_has_its_rosdep_key_or_is_pip_only():
    deps = package_xml_deps()
    pip_of = {ROSDEP_TO_PIP[k]: k for k in deps["exec"] | deps["test"] if k in ROSDEP_TO_PIP}
    ros_only = requirements("requirements-ros.txt")
    for name, kind, allowed in (
        ("requirements.txt", "exec", PIP_ONLY | PIP_ONLY_INSTALL),
        ("requirements-test.txt", "test", set()),
    ):
        for dist in requirements(name):
            if dist in allowed:
                continue
            if dist in TRANSITIVE:
                assert TRANSITIVE[dist] in requirements(name), dist
                continue
            assert dist in pip_of, f"{name}: {dist} has no rosdep key in package.xml"
            assert pip_of[dist] in deps[kind], f"{name}: {dist} is a {kind} dependency"
    # a ROS install takes from pip exactly what rosdep cannot give, at the same versions
    run = requirements("requirements.txt")
    assert set(ros_only) == PIP_ONLY, "requirements-ros.txt must list exactly the pip-only ones"
    for dist, version in ros_only.items():
        assert run.get(dist) == version, f"{dist}: requirements.txt and -ros.txt disagree"


@pytest.mark.slow
def test_every_imported_module_is_declared():
    deps = package_xml_deps()
    declared_run = deps["exec"] | PIP_ONLY
    package = _third_party(
        _imported_modules(
            sorted((ROOT / "ballscrew_ros").rglob("*.py")) + sorted((ROOT / "launch").glob("*.py"))
        )
    )
    for module in sorted(package):
        dep = _dep_of_module(module)
        assert dep in declared_run, f"ballscrew_ros imports {module}: declare {dep}"
    tests = _third_party(_imported_modules(sorted((ROOT / "test").rglob("*.py"))))
    for module in sorted(tests - package):
        dep = _dep_of_module(module)
        assert dep in deps["test"] | deps["build"] | declared_run, (
            f"the tests import {module}: declare {dep}"
        )


def test_pytest_timeout_is_declared_because_setup_cfg_sets_a_timeout():
    assert re.search(r"^timeout\s*=", (ROOT / "setup.cfg").read_text(), re.M)
    assert "python3-pytest-timeout" in package_xml_deps()["test"]


def _setup_kwargs() -> dict:
    for node in ast.walk(ast.parse((ROOT / "setup.py").read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "setup":
            return {k.arg: k.value for k in node.keywords}
    raise AssertionError("setup.py calls no setup()")


def test_setup_py_declares_the_pytest_extra_that_colcon_test_looks_for():
    """colcon-core's pytest step runs only when the "test" extra (or tests_require) names
    pytest; otherwise `colcon test` falls back to unittest, finds nothing and passes."""
    extras = ast.literal_eval(_setup_kwargs()["extras_require"])
    names = {re.split(r"[ <>=!\[;]", d)[0] for d in extras["test"]}
    assert "pytest" in names
    assert names <= set(requirements("requirements-test.txt")), names


def test_docs_requirements_are_pinned_and_installed_with_the_test_ones():
    """requirements-docs.txt (the docs site's tools: pip-only, no rosdep key) pins every line,
    and scripts/setup.sh installs it and rebuilds the venv when it changes."""
    docs = requirements("requirements-docs.txt")
    assert {"mkdocs", "mkdocs-material", "mkdocstrings", "mkdocstrings-python"} <= set(docs)
    assert all(re.fullmatch(r"\d+(\.\d+)+", v) for v in docs.values()), docs
    setup = (ROOT / "scripts" / "setup.sh").read_text()
    assert setup.count('"$ROOT/requirements-docs.txt"') == 2  # the stamp and the install
