"""The package as colcon and pip see it: package.xml, setup.py entry points, shipped config."""

from __future__ import annotations

import ast
import importlib
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def scripts() -> dict[str, str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "SCRIPTS":
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no SCRIPTS dict")


def test_package_xml_is_format_3_with_ros_dependencies():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "ballscrew_ros"
    deps = {e.text for e in root.findall("exec_depend")}
    for dep in ("rclpy", "std_msgs", "geometry_msgs", "sensor_msgs", "diagnostic_msgs",
                "rosgraph_msgs", "std_srvs", "python3-numpy", "python3-scipy", "python3-yaml"):
        assert dep in deps
    assert root.find("export/build_type").text == "ament_python"
    assert (ROOT / "resource" / "ballscrew_ros").exists()
    assert "lib/ballscrew_ros" in (ROOT / "setup.cfg").read_text()


def test_every_console_script_resolves():
    names = scripts()
    assert "ballscrew-sim" in names
    for name, target in names.items():
        module, func = target.split(":")
        assert callable(getattr(importlib.import_module(module), func)), name


def test_default_config_is_package_data():
    from ballscrew_ros.params import DEFAULT_CONFIG
    assert DEFAULT_CONFIG.is_file()
    assert DEFAULT_CONFIG.read_text() == (ROOT / "config" / "ballscrew.yaml").read_text()


def test_requirements_are_pinned():
    for name in ("requirements.txt", "requirements-test.txt", "requirements-ros.txt"):
        for line in (ROOT / name).read_text().splitlines():
            line = line.split("#")[0].strip()
            if line and not line.startswith("-r"):
                assert "==" in line, f"{name}: {line} is not pinned"


def test_ros_children_keep_discovery_local(monkeypatch):
    """What the project starts itself runs with localhost discovery unless the user chose."""
    from ballscrew_ros.ros.environment import DISCOVERY_RANGE, local_ros_env
    monkeypatch.delenv(DISCOVERY_RANGE, raising=False)
    env = local_ros_env(7)
    assert env[DISCOVERY_RANGE] == "LOCALHOST" and env["ROS_DOMAIN_ID"] == "7"
    monkeypatch.setenv(DISCOVERY_RANGE, "SUBNET")
    assert local_ros_env()[DISCOVERY_RANGE] == "SUBNET"
