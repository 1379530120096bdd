# SPDX-License-Identifier: Apache-2.0
"""Every dependency package.xml names is something `rosdep install` can resolve: a rosdep key of
ros/rosdistro (rosdep/base.yaml, rosdep/python.yaml) with a rule for the distro's Ubuntu, or a
ROS package released in the distro. The lists are test/data/rosdistro_keys.txt, taken from one
rosdistro commit by scripts/rosdistro_keys.py (its first line names the commit)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEYS = ROOT / "test" / "data" / "rosdistro_keys.txt"
#: every dependency tag of package format 3 (REP 149)
DEPEND_TAGS = (
    "depend",
    "build_depend",
    "build_export_depend",
    "buildtool_depend",
    "buildtool_export_depend",
    "exec_depend",
    "test_depend",
    "doc_depend",
)


def rosdistro_names(path: Path = KEYS) -> tuple[str, dict[str, set[str]]]:
    """(the rosdistro commit, {section: names}) of the key file."""
    lines = path.read_text().splitlines()
    commit = re.match(r"# ros/rosdistro commit ([0-9a-f]{40}) ", lines[0])
    assert commit, f"{path.name}: the first line names no rosdistro commit"
    sections: dict[str, set[str]] = {}
    current = None
    for line in lines[1:]:
        line = line.split("#")[0].strip()
        if line.startswith("["):
            current = sections.setdefault(line.strip("[]").split()[0], set())
        elif line:
            assert current is not None, f"{path.name}: {line!r} before any section"
            current.add(line)
    return commit.group(1), sections


def package_xml_keys(path: Path = ROOT / "package.xml") -> list[tuple[str, str]]:
    root = ET.parse(path).getroot()
    return [(tag, (e.text or "").strip()) for tag in DEPEND_TAGS for e in root.findall(tag)]


def unresolvable(keys: list[tuple[str, str]], sections: dict[str, set[str]]) -> list[str]:
    known = sections["rosdep"] | sections["ros"]
    return [f"<{tag}>{key}</{tag}>" for tag, key in keys if key not in known]


def test_the_key_file_holds_both_lists_from_one_commit():
    _, sections = rosdistro_names()
    assert set(sections) == {"rosdep", "ros"}
    # spot checks that the lists are the real ones (keys and packages that are in every distro)
    assert {"python3-numpy", "python3-yaml", "python3-pytest"} <= sections["rosdep"]
    assert {"rclpy", "std_msgs", "robot_state_publisher"} <= sections["ros"]
    assert len(sections["rosdep"]) > 1000 and len(sections["ros"]) > 500


def test_every_package_xml_dependency_is_a_rosdep_key_or_a_ros_package():
    _, sections = rosdistro_names()
    keys = package_xml_keys()
    assert len(keys) > 10
    missing = unresolvable(keys, sections)
    assert not missing, (
        f"package.xml names {', '.join(missing)}: no rosdep key or ROS package "
        "of that name in test/data/rosdistro_keys.txt, so `rosdep install` "
        "would stop there (a pip-only module goes into requirements-ros.txt)"
    )


def test_a_missing_key_is_named(tmp_path):
    """The check can fail: a package.xml with a key rosdistro does not have (the zstandard key
    this package once named) is reported by tag and key."""
    xml = tmp_path / "package.xml"
    xml.write_text(
        '<package format="3"><exec_depend>rclpy</exec_depend>'
        "<exec_depend>python3-zstandard</exec_depend></package>"
    )
    _, sections = rosdistro_names()
    assert unresolvable(package_xml_keys(xml), sections) == [
        "<exec_depend>python3-zstandard</exec_depend>"
    ]
