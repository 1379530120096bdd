# SPDX-License-Identifier: Apache-2.0
"""examples/drive_axis.py, the README's and the drive tutorial's script, against a real
ballscrew-axis in its own process: it moves the axis 10 mm and stops when joint_states says the
axis is there; a probe of its own reads joint_states after the script ended and sees the axis
at the target (domain offset 35)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from domains import domain
from node_harness import WAIT, AxisProcess, Probe, ros_env
from sensor_msgs.msg import JointState

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "drive_axis.py"
START = 0.5  # the node's default start_position ξ; the screw is 1 m long: 0.5 m travel

pytestmark = pytest.mark.ros


def test_drive_axis_example_moves_the_axis_10_mm(tmp_path: Path) -> None:
    lines = [
        line
        for line in SCRIPT.read_text().splitlines()
        if line.strip() and not line.lstrip().startswith("#") and '"""' not in line
    ]
    assert len(lines) <= 25, "the example is meant to stay short"
    domain_id = domain(35)
    axis = AxisProcess(domain_id, tmp_path / "axis.log")
    try:
        r = subprocess.run(
            [sys.executable, str(SCRIPT)],
            env=ros_env(domain_id),
            capture_output=True,
            text=True,
            timeout=WAIT,
        )
        assert r.returncode == 0, r.stdout + r.stderr + axis.log()
        at, target = map(
            float, re.fullmatch(r"axis at (\S+) mm \(target (\S+) mm\)", r.stdout.strip()).groups()
        )
        assert at == pytest.approx(target, abs=1e-3)
        assert target == pytest.approx(1e3 * START + 10.0, abs=0.05)  # 10 mm from the start
        probe = Probe(domain_id)
        try:
            probe.subscribe(JointState, "joint_states")
            probe.wait_for(lambda: len(probe.got("joint_states")) > 0, "joint_states", axis=axis)
            assert probe.got("joint_states")[-1].position[0] == pytest.approx(
                target * 1e-3, abs=1e-6
            )
        finally:
            probe.close()
    finally:
        assert axis.stop() == 0, axis.log()
