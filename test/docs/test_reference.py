# SPDX-License-Identifier: Apache-2.0
"""docs/reference/topics.md against a real node: the topics and services the page's tables name,
with their types, are exactly those a running ballscrew-axis (with publish_clock, in servo mode:
the kinematic axis' outputs and servo/state, which the page marks as servo mode's) offers, less
what every rclpy node has (/rosout, /parameter_events, the parameter and type-description
services). Domain offset 43."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from docs_support import DOCS
from domains import domain
from node_harness import WAIT, AxisProcess, Probe

PAGE = DOCS / "reference" / "topics.md"
NODE = "/feed_axis"
EVERY_NODE_TOPICS = {"/rosout", "/parameter_events"}
EVERY_NODE_SERVICE_PACKAGES = ("rcl_interfaces/", "type_description_interfaces/")
ROW = re.compile(r"^\| `([^`]+)` \| ([\w/]+) \|", re.M)

pytestmark = pytest.mark.ros


def page_tables() -> dict[str, dict[str, str]]:
    """``{section: {name as resolved for /feed_axis: type}}`` of the page's three tables."""
    text = PAGE.read_text(encoding="utf-8")
    out = {}
    for section in ("Inputs", "Outputs", "Services"):
        body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
        out[section] = {_resolve(name): kind for name, kind in ROW.findall(body)}
    return out


def _resolve(name: str) -> str:
    if name.startswith("~/"):
        return f"{NODE}/{name[2:]}"
    return name if name.startswith("/") else f"/{name}"


def test_page_tables_parse() -> None:
    tables = page_tables()
    assert tables["Inputs"]["/cmd_vel"] == "geometry_msgs/msg/TwistStamped"
    assert tables["Services"]["/feed_axis/reset"] == "std_srvs/srv/Trigger"
    assert len(tables["Outputs"]) == 11


def test_page_names_what_the_node_offers(tmp_path: Path) -> None:
    tables = page_tables()
    domain_id = domain(43)
    axis = AxisProcess(
        domain_id,
        tmp_path / "axis.log",
        "publish_clock:=true",
        "model.drive.model:=servo",
        "servo.cycle:=0.0005",
    )
    probe = Probe(domain_id, "reference_probe")
    try:
        graph = probe.node
        end = time.monotonic() + WAIT
        seen: dict[str, dict[str, str]] = {}
        while time.monotonic() < end:
            names = {n for n, _ in graph.get_node_names_and_namespaces()}
            if "feed_axis" in names:
                seen = {
                    "Inputs": dict(graph.get_subscriber_names_and_types_by_node("feed_axis", "/")),
                    "Outputs": dict(graph.get_publisher_names_and_types_by_node("feed_axis", "/")),
                    "Services": dict(graph.get_service_names_and_types_by_node("feed_axis", "/")),
                }
                if "/clock" in seen["Outputs"] and "/feed_axis/record/stop" in seen["Services"]:
                    break
            assert axis.proc.poll() is None, axis.log()
            time.sleep(0.2)
        offered = {
            "Inputs": {k: v[0] for k, v in seen["Inputs"].items() if k not in EVERY_NODE_TOPICS},
            "Outputs": {k: v[0] for k, v in seen["Outputs"].items() if k not in EVERY_NODE_TOPICS},
            "Services": {
                k: v[0]
                for k, v in seen["Services"].items()
                if not v[0].startswith(EVERY_NODE_SERVICE_PACKAGES)
            },
        }
        for section, listed in tables.items():
            assert offered[section] == listed, f"{section}: the node offers {offered[section]}"
    finally:
        probe.close()
        assert axis.stop() == 0, axis.log()
