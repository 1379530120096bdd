# SPDX-License-Identifier: Apache-2.0
"""Every tutorial's commands, as written, on the shipped sample data: each page's bash blocks run
in order as one script (``set -euo pipefail``) in a fresh folder that has the repository's
``examples`` and ``config`` and the installed commands on PATH, with its own ROS_DOMAIN_ID
(offsets 37-42) and localhost discovery; then what the page says they make is checked. A block
marked "not run by the tutorial tests" must say why, and may hold only what needs a ROS install
or makes the environment these tests run in. The Dask tutorial's port 8786 is replaced by a
free port, so that the test cannot meet another scheduler."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from docs_support import DOCS, ROOT, bash_script, code_blocks
from domains import domain

from ballscrew_ros.ros.environment import local_ros_env

TUTORIALS = DOCS / "tutorials"
PNG = b"\x89PNG\r\n\x1a\n"
TIMEOUT = 900.0  # s: only a bound against hanging
#: what a block that is not run may start with: the set-up these tests run in, or a ROS install
NOT_RUN_COMMANDS = ("bash scripts/demo", "source ", "ros2 ", "rosdep ", "colcon ")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_page(
    name: str, offset: int, tmp_path: Path, replace: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """The page's commands in ``tmp_path``; every process they start is ended afterwards."""
    script = bash_script(DOCS / name if "/" in name else TUTORIALS / name)
    assert script.strip(), f"{name}: no command to run"
    for old, new in (replace or {}).items():
        script = script.replace(old, new)
    for entry in ("examples", "config"):
        (tmp_path / entry).symlink_to(ROOT / entry)
    env = local_ros_env(domain(offset))
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    if shutil.which("ballscrew-sim", path=env["PATH"]) is None:
        pytest.skip(
            "the ballscrew-* commands are not on PATH (a colcon install keeps them in "
            "lib/ballscrew_ros, for ros2 run); the tutorials call them by name"
        )
    proc = subprocess.Popen(
        ["bash", "-euo", "pipefail", "-c", script],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate(timeout=TIMEOUT)
    finally:
        try:  # what the script left running (a node, a scheduler), by its process group
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    result = subprocess.CompletedProcess(proc.args, proc.returncode, out, "")
    assert result.returncode == 0, f"{name} failed:\n{out}"
    return result


def _png(path: Path) -> None:
    assert path.read_bytes().startswith(PNG), path


@pytest.mark.parametrize("page", sorted(p.name for p in TUTORIALS.glob("*.md")))
def test_blocks_not_run_say_why_and_need_ros(page: str) -> None:
    for block in code_blocks(TUTORIALS / page):
        if block.not_run and block.language == "bash":
            for line in block.text.splitlines():
                assert line.startswith(NOT_RUN_COMMANDS), f"{page}: {line!r} is not run"


@pytest.mark.ros
@pytest.mark.slow
def test_first_run(tmp_path: Path) -> None:
    r = run_page("first-run.md", 37, tmp_path)
    assert "z RMS µm" in r.stdout and "messages" in r.stdout
    _png(tmp_path / "runs/first/run.png")
    metrics = json.loads((tmp_path / "runs/first-compare/metrics.json").read_text())
    assert metrics["comparison"]["correlation"] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.ros
def test_drive(tmp_path: Path) -> None:
    r = run_page("drive.md", 38, tmp_path)
    at, target = map(float, re.search(r"axis at (\S+) mm \(target (\S+) mm\)", r.stdout).groups())
    assert target == pytest.approx(510.0, abs=0.01) and at == pytest.approx(target, abs=1e-3)


@pytest.mark.ros
@pytest.mark.slow
def test_part_program(tmp_path: Path) -> None:
    r = run_page("part-program.md", 39, tmp_path)
    for name in ("position.png", "vibration.png"):
        _png(tmp_path / "runs/facing" / name)
    summaries = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    assert len(summaries) == 2 and all(s["blocks"] > 0 for s in summaries)
    assert (tmp_path / "runs/reversal-live").is_dir()


def test_compare(tmp_path: Path) -> None:
    run_page("compare.md", 40, tmp_path)
    metrics = json.loads((tmp_path / "runs/compare-log/metrics.json").read_text())
    assert 300.0 < metrics["frf"]["peak_hz"] < 450.0  # the axial mode, as the page says
    assert metrics["frf"]["coherence_at_peak"] > 0.8
    assert metrics["prediction"]["ball_passage_hz"] == pytest.approx(20.4, abs=0.05)
    for out in ("compare-log", "compare-bag"):
        _png(tmp_path / "runs" / out / "envelope_spectrum.png")


@pytest.mark.slow
def test_calibrate_twin(tmp_path: Path) -> None:
    """The fits find the sample's true parameters within the tolerances the page's figures
    show (stiffness scale 0.85, preload 2000 N, ζ 0.03)."""
    run_page("calibrate-twin.md", 41, tmp_path)
    import yaml

    cal = yaml.safe_load((tmp_path / "runs/cal/params.yaml").read_text())
    assert cal["contact"]["stiffness_scale"] == pytest.approx(0.85, rel=0.02)
    assert cal["preload"]["axial_preload"] == pytest.approx(2000.0, rel=0.03)
    twin = json.loads((tmp_path / "runs/twin/twin.json").read_text())
    assert twin["fit"]["damping.zeta"]["value"] == pytest.approx(0.03, rel=0.1)
    assert twin["fit"]["preload.axial_preload"]["value"] == pytest.approx(2000.0, rel=0.05)
    assert twin["lag_s"] == pytest.approx(2.5e-3, abs=2e-4)
    assert (tmp_path / "runs/twin-bag/twin.json").is_file()


@pytest.mark.slow
def test_dask_study(tmp_path: Path) -> None:
    run_page("dask-study.md", 42, tmp_path, replace={"8786": str(_free_port())})
    import numpy as np

    local, dask = (
        np.genfromtxt(
            tmp_path / "runs" / out / "curves.csv",
            delimiter=",",
            names=True,
            dtype=None,
            encoding="utf-8",
        )
        for out in ("jump-local", "jump-dask")
    )
    assert local.size == dask.size > 10
    for name in local.dtype.names:  # the same results (to rounding) on either runner
        if local.dtype[name].kind == "f":
            np.testing.assert_allclose(dask[name], local[name], rtol=1e-9, atol=1e-15)
    _png(tmp_path / "runs/jump-dask/amplitude_frequency.png")


def test_ros2_control_descriptions() -> None:
    """The page's ros2_control XML is well-formed and declares what the page says: the
    TopicBasedSystem on the node's command topic and a state topic of its own; one position
    command interface on the prismatic joint, then one effort interface on the motor joint, both
    named as the node names them."""
    import xml.etree.ElementTree as ET

    from ballscrew_ros.node_settings import NODE_PARAMETERS

    blocks = [b for b in code_blocks(TUTORIALS / "ros2-control.md") if b.language == "xml"]
    assert len(blocks) == 2
    joints = []
    for block in blocks:
        root = ET.fromstring(block.text)
        hardware = root.find("hardware")
        assert hardware.findtext("plugin") == "topic_based_ros2_control/TopicBasedSystem"
        params = {p.get("name"): p.text for p in hardware.findall("param")}
        assert params["joint_commands_topic"] == "/joint_commands"
        assert params["joint_states_topic"] == "/topic_based_joint_states"
        assert float(params["trigger_joint_command_threshold"]) == 0.0
        (joint,) = root.findall("joint")
        joints.append(
            (joint.get("name"), [c.get("name") for c in joint.findall("command_interface")])
        )
    assert joints == [
        (NODE_PARAMETERS["joint_name"].namespaced, ["position"]),
        (NODE_PARAMETERS["motor_joint_name"].namespaced, ["effort"]),
    ]


def test_simulator_guide(tmp_path: Path) -> None:
    r = run_page("guides/simulator.md", 40, tmp_path)
    runs = [json.loads(line) for line in r.stdout.splitlines() if line.startswith('{"')]
    assert len(runs) == 3 and all(run["steps"] > 0 for run in runs)  # the three runs
    assert '"force_n"' in r.stdout  # the static solution
    _png(tmp_path / "runs/a/z.png")


@pytest.mark.slow
def test_servo_drive_guide(tmp_path: Path) -> None:
    """The servo drive's part program offline: every block has its motor torque, and the
    following error at the program's constant 600 mm/min is v/K_v (K_v = 30 1/s: 333 µm) within
    2 % (the position loop without feedforward); the frictionless run's torque and current are
    the figures the page gives."""
    run_page("guides/servo-drive.md", 40, tmp_path)
    import numpy as np

    blocks = np.genfromtxt(
        tmp_path / "runs/servo/blocks.csv", delimiter=",", names=True, dtype=None, encoding="utf-8"
    )
    assert blocks.size > 0 and np.all(np.isfinite(blocks["peak_torque_nm"]))
    assert np.all(blocks["peak_torque_nm"] > 0.0)
    feeds = blocks[blocks["kind"] == "feed"]
    assert feeds.size > 0
    np.testing.assert_allclose(feeds["peak_following_error_m"], 0.01 / 30.0, rtol=0.02)
    # frictionless, at a constant feed under 2 kN: the load's torque −F_z P_h/2π, as it says
    series = np.load(tmp_path / "runs/servo_frictionless/timeseries.npz")
    tail = series["t"] > 0.1
    np.testing.assert_allclose(series["motor_torque"][tail], -5.0930, rtol=1e-3)
    np.testing.assert_allclose(series["motor_current"][tail], -3.3953, rtol=1e-3)


#: every page with commands has its test here (by its path in docs/)
CHECKS: dict[str, Callable[..., None]] = {
    "tutorials/first-run.md": test_first_run,
    "tutorials/drive.md": test_drive,
    "tutorials/part-program.md": test_part_program,
    "tutorials/compare.md": test_compare,
    "tutorials/calibrate-twin.md": test_calibrate_twin,
    "tutorials/dask-study.md": test_dask_study,
    "tutorials/ros2-control.md": test_ros2_control_descriptions,
    "guides/simulator.md": test_simulator_guide,
    "guides/servo-drive.md": test_servo_drive_guide,
}


def test_every_tutorial_and_page_with_commands_is_run() -> None:
    pages = {
        p.relative_to(DOCS).as_posix()
        for p in DOCS.rglob("*.md")
        if "notes" not in p.relative_to(DOCS).parts
    }
    with_commands = {page for page in pages if bash_script(DOCS / page).strip()}
    tutorials = {f"tutorials/{p.name}" for p in TUTORIALS.glob("*.md")}
    assert sorted(CHECKS) == sorted(with_commands | tutorials)
