# SPDX-License-Identifier: Apache-2.0
"""The offline tools' reading of a node params file (node_settings.read_node_file, --node-params)
against rclpy's own: a real rclpy node named feed_axis, with and without a namespace, takes the
same file with --params-file; the values each gets must agree. This is what pins the section
rule (which sections match, in which order they apply) to the ROS install instead of to what
we believe rclpy does."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from domains import domain
from test_node_params import ORDERED, ordered_values

from ballscrew_ros.node_settings import read_node_file
from ballscrew_ros.ros.environment import local_ros_env

#: a bare rclpy node of the feed_axis name in each namespace, its parameters from the file as
#: rclpy resolves them (the overrides it was given), printed as JSON
RCLPY_NODE = textwrap.dedent("""
    import json, sys
    import rclpy
    from rclpy.node import Node
    rclpy.init(args=["--ros-args", "--params-file", sys.argv[1]])
    out = {}
    for ns in ("", "/x_axis"):
        node = Node("feed_axis", namespace=ns, automatically_declare_parameters_from_overrides=True)
        given = node.get_parameters_by_prefix("")
        out[node.get_fully_qualified_name()] = {k: p.value for k, p in given.items()}
        node.destroy_node()
    rclpy.shutdown()
    print(json.dumps(out))
""")
KEYS = ("servo.kv", "servo.velocity_feedforward", "servo.acceleration_feedforward", "frame_id")


@pytest.mark.parametrize("name", ["feed_axis", "/x_axis/feed_axis"])
def test_the_offline_reading_of_a_params_file_is_rclpys(tmp_path: Path, name: str) -> None:
    path = tmp_path / "axis.yaml"
    path.write_text(ORDERED.format(name=name))
    run = subprocess.run(
        [sys.executable, "-c", RCLPY_NODE, str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=local_ros_env(domain(6)),
    )
    assert run.returncode == 0, run.stderr
    by_node = json.loads(run.stdout.strip().splitlines()[-1])
    fqn = "/" + name.lstrip("/")
    rclpy_values = by_node[fqn]
    offline = read_node_file(path).values
    assert ordered_values(offline) == tuple(rclpy_values[k] for k in KEYS)
