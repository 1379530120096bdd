# SPDX-License-Identifier: Apache-2.0
"""--node-params FILE of the offline tools (issue 21): a user's params file of the feed_axis node
read as the node reads it (node_settings.read_node_file, cli/node_params.py) — the sections it
takes, the checks that refuse a file with a message naming it and the parameter — and the
offline runs that then behave as the node with that file would."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.axis.settings import node_values
from ballscrew_ros.cli import program, sim, twin
from ballscrew_ros.node_settings import (
    node_defaults,
    node_model_overrides,
    offline_defaults,
    read_node_file,
)
from ballscrew_ros.params import ParameterError, load_params

#: a 5 mm move at 1200 mm/min (0.02 m/s): long enough for the servo's lag to settle at v/K_v
MOVE = "G21 G90\nG1 Z5 F1200\nM30\n"


def _file(tmp_path: Path, text: str, name: str = "axis.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_a_file_goes_on_the_shipped_values_and_model_as_the_node_takes_it(tmp_path):
    node = read_node_file(
        _file(
            tmp_path,
            """\
            /**:
              ros__parameters:
                servo: {kv: 15.0}
                limits: {max_speed: 0.2}
                model:
                  integrator: {tangent_refresh: 100}
            """,
        )
    )
    assert node.values == {**node_defaults(), "servo.kv": 15.0, "limits.max_speed": 0.2}
    # the node's model: the shipped model.* (servo drive, its dt), the file's on top
    assert node.model == {**node_model_overrides(), "integrator.tangent_refresh": 100}
    params = node.load(None, {"integrator.dt": 1e-5})
    assert params.drive.model == "servo" and params.integrator.dt == 1e-5
    assert params.integrator.tangent_refresh == 100
    # without a file: the shipped values, the model as config/ballscrew.yaml has it
    assert offline_defaults().model == {}
    assert offline_defaults().load(None, {}) == load_params()


#: sections in the order that decides: rclpy applies every section matching the node's full name
#: in the file's order, a later one overriding an earlier; /*/feed_axis matches only a node in a
#: namespace, /**/feed_axis any; another node's section is not taken
ORDERED = """\
{name}:
  ros__parameters:
    servo: {{kv: 20.0}}
    frame_id: x_axis/base
/**:
  ros__parameters:
    servo: {{kv: 60.0, velocity_feedforward: 0.5}}
/*/feed_axis:
  ros__parameters:
    servo: {{velocity_feedforward: 0.25}}
/**/feed_axis:
  ros__parameters:
    servo: {{acceleration_feedforward: 0.75}}
robot_state_publisher:
  ros__parameters: {{frame_prefix: x_axis/}}
"""
#: what ORDERED gives a node /feed_axis (no namespace) and /x_axis/feed_axis: servo.kv,
#: servo.velocity_feedforward, servo.acceleration_feedforward, frame_id
ORDERED_RESULT = {
    "/feed_axis": (60.0, 0.5, 0.75, "x_axis/base"),
    "/x_axis/feed_axis": (60.0, 0.25, 0.75, "x_axis/base"),
}


def ordered_values(values: dict) -> tuple:
    return tuple(
        values[k]
        for k in (
            "servo.kv",
            "servo.velocity_feedforward",
            "servo.acceleration_feedforward",
            "frame_id",
        )
    )


@pytest.mark.parametrize("name", ["feed_axis", "/feed_axis", "/x_axis/feed_axis"])
def test_sections_apply_in_the_files_order_as_rclpy_applies_them(tmp_path, name):
    """'feed_axis' is '/feed_axis'; a file for the node in /x_axis is taken as that node takes
    it; the later '/**' overrides the node's own section written before it (rclpy's rule; the
    real node's reading of the same file is test/ros/test_node_params_file.py)."""
    node = read_node_file(_file(tmp_path, ORDERED.format(name=name)))
    assert ordered_values(node.values) == ORDERED_RESULT["/" + name.lstrip("/")]


def test_the_shipped_and_machine_files_read_as_the_node_reads_them():
    root = Path(__file__).resolve().parents[1] / "config"
    assert read_node_file(root / "feed_axis.yaml").values == node_defaults()
    z = node_values(str(root / "machine" / "z_axis.yaml"))
    assert z.values["start_position"] == 0.3 and z.values["axis.gravity_axial"] == -9.80665


@pytest.mark.parametrize(
    "text,message",
    [
        (
            "/**:\n  ros__parameters:\n    servo: {kp: 3.0}\n",
            "servo.kp: not a parameter of the node",
        ),
        (  # rcl refuses an integer for a floating-point parameter
            "/**:\n  ros__parameters:\n    servo: {kv: 30}\n",
            "servo.kv: expected a number (YAML type float), got int 30",
        ),
        ("/**:\n  ros__parameters:\n    servo: {kv: 5000.0}\n", "servo.kv"),
        ("/**:\n  ros__parameters:\n    servo: {feedback: glass}\n", "servo.feedback"),
        (
            "/**:\n  ros__parameters:\n    model: {geometry: {leed: 0.01}}\n",
            "model.geometry.leed",
        ),
        ("/**:\n  ros__parameters:\n    pose_rate: 300\n", "pose_rate = 300 Hz must divide"),
        (
            "/**:\n  ros__parameters:\n    excitation: {amplitude: [0.0, 0.0, 3.0e4]}\n",
            "exceeds limits.max_force",
        ),
        ("/**:\n  servo: {kv: 30.0}\n", "/**: expected a 'ros__parameters:' mapping"),
        ("other_node:\n  ros__parameters: {a: 1}\n", "no section for the node"),
        (
            "/x_axis/feed_axis:\n  ros__parameters: {}\n/y_axis/feed_axis:\n"
            "  ros__parameters: {}\n",
            "sections for /x_axis/feed_axis and /y_axis/feed_axis: an offline run is one axis",
        ),
        ("[1, 2]\n", "expected a mapping of node names"),
    ],
)
def test_a_bad_file_is_refused_naming_the_file_and_the_parameter(tmp_path, text, message):
    path = _file(tmp_path, text)
    with pytest.raises(ParameterError) as err:
        node_values(str(path))
    assert str(err.value).startswith(f"{path}: ") and message in str(err.value)


@pytest.mark.parametrize(
    "tool,argv",
    [
        (program, ["run", "PROGRAM"]),
        (sim, ["static"]),
        (sim, ["run", "--duration", "0.01"]),
        (
            twin,
            ["--measured", "none.csv", "--out", "OUT", "--position-col", "z", "--accel-col", "a"],
        ),
    ],
)
def test_every_offline_tool_exits_2_on_a_bad_file(tmp_path, capsys, tool, argv):
    bad = _file(tmp_path, "/**:\n  ros__parameters:\n    servo: {kv: 30}\n")
    prog = _file(tmp_path, MOVE, "move.nc")
    argv = [str(prog) if a == "PROGRAM" else str(tmp_path / a) if a == "OUT" else a for a in argv]
    assert tool.main([*argv, "--node-params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: servo.kv: expected a number" in err and "Traceback" not in err


@pytest.mark.slow  # two servo-mode runs of a 5 mm move, ~4 s
def test_program_run_follows_with_the_files_kv(tmp_path, capsys):
    """The following error at a constant feed is v/K_v: K_v = 15 from the file doubles the
    shipped K_v = 30's, as on the node with that file. Without --node-params the run is the
    paper's kinematic model (no lag); with a file, the node's drive.model = servo."""
    prog = _file(tmp_path, MOVE, "move.nc")
    errors = {}
    for kv in (15.0, 30.0):
        node = _file(tmp_path, f"/**:\n  ros__parameters:\n    servo: {{kv: {kv}}}\n")
        assert program.main(["run", str(prog), "--quiet", "--node-params", str(node)]) == 0
        summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        errors[kv] = summary["max_following_error_m"]
        v = summary["max_velocity_m_s"]
        assert errors[kv] == pytest.approx(v / kv, rel=0.01)
    assert program.main(["run", str(prog), "--quiet"]) == 0
    kinematic = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert kinematic["max_following_error_m"] < 1e-2 * errors[30.0]


def test_sim_is_the_files_node(tmp_path, capsys):
    """The node's start position and model (its servo drive, integrator.dt); --position and
    --set go on top."""

    def static(*argv: str) -> dict:
        assert sim.main(["static", "--force-z", "1000", *argv]) == 0
        return json.loads(capsys.readouterr().out)

    node = _file(tmp_path, "/x_axis/feed_axis:\n  ros__parameters:\n    start_position: 0.3\n")
    out = static("--node-params", str(node))
    assert out["position"] == 0.3
    assert out == static("--position", "0.3", "--set", "drive.model=servo")
    assert static("--node-params", str(node), "--position", "0.6")["position"] == 0.6
    run = tmp_path / "run"
    argv = ["run", "--duration", "0.005", "--quiet", "--node-params", str(node), "--out", str(run)]
    assert sim.main(argv) == 0
    assert (
        json.loads(capsys.readouterr().out)["dt"] == node_values(str(node)).model["integrator.dt"]
    )
    assert "motor_torque" in np.load(run / "timeseries.npz")


def test_a_vertical_axis_carries_its_tables_weight(capsys):
    """config/machine/z_axis.yaml: axis.gravity_axial = -9.80665 m/s², so the table's weight
    m g loads the screw as the node loads it, on F_0 (here 1 kN up)."""
    z_axis = Path(__file__).resolve().parents[1] / "config" / "machine" / "z_axis.yaml"
    assert sim.main(["static", "--force-z", "1000", "--node-params", str(z_axis)]) == 0
    node = json.loads(capsys.readouterr().out)
    weight = -9.80665 * load_params().geometry.table_mass
    argv = ["static", "--position", "0.3", "--set", "drive.model=servo"]
    assert sim.main([*argv, "--force-z", str(1000 + weight)]) == 0
    assert node["z_um"] == pytest.approx(json.loads(capsys.readouterr().out)["z_um"], rel=1e-9)
    assert node["force_n"] == [0.0, 0.0, 1000.0]


@pytest.mark.slow  # one servo-mode run of a 5 mm move, ~2 s
def test_program_run_keeps_the_files_limits(tmp_path, capsys):
    """limits.max_speed caps the planned feed (servo.max_velocity is capped at it, as on the
    node) and limits.max_force refuses a program's LOAD beyond it, at the line."""
    node = _file(
        tmp_path,
        "/**:\n  ros__parameters:\n    limits: {max_speed: 0.01, max_force: 1000.0}\n",
    )
    prog = _file(tmp_path, MOVE, "move.nc")
    assert program.main(["run", str(prog), "--quiet", "--node-params", str(node)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert 0.009 < summary["max_velocity_m_s"] <= 0.01 * 1.001
    loaded = _file(tmp_path, "G21 G90\nG1 Z5 F600 (LOAD Z=2000)\nM30\n", "loaded.nc")
    assert program.main(["run", str(loaded), "--node-params", str(node)]) == 2
    assert "limits.max_force" in capsys.readouterr().err
