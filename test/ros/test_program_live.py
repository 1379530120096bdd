# SPDX-License-Identifier: Apache-2.0
"""A part program on a live feed_axis node (domain offset 15) agrees with the offline run of it
(final position within 1 µm, per-block vibration RMS within 1 %), and ballscrew-replay of the
node's recording reproduces the recording exactly."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from domains import domain
from node_harness import AxisProcess, Probe
from rclpy.serialization import deserialize_message
from readback_support import read_both
from sensor_msgs.msg import JointState

from ballscrew_ros.bag.reader import read_messages
from ballscrew_ros.motion.gcode import parse
from ballscrew_ros.motion.program import run_offline
from ballscrew_ros.params import load_params
from ballscrew_ros.replay import replay
from ballscrew_ros.ros.environment import local_ros_env

FAST = load_params(overrides={"integrator.dt": 1e-4})
PROGRAM = """G21 G90
N10 G1 Z3 F600 (LOAD Z=2000)
N20 G4 P0.2 (LOAD AZ=60 FREQ=200)
N30 G0 Z0.5 (LOAD Z=0 AZ=0 FREQ=0)
M30
"""


def program_live(cwd: Path, domain_id: int, *args: str) -> subprocess.CompletedProcess:
    """`ballscrew-program live ARGS` run in ``cwd`` on the node of ``domain_id``."""
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.program", "live", *args],
        cwd=cwd,
        env=local_ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=400,
        check=False,
    )


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("live")
    prog = tmp / "p.nc"
    prog.write_text(PROGRAM)
    # recording from the start (so that the bag can be replayed); the program finds it
    # the kinematic axis, as the offline run it is compared with (config/ballscrew.yaml)
    proc = AxisProcess(
        domain(15),
        tmp / "axis.log",
        "pose_rate:=1000",
        "speed_factor:=1.0",
        "model.drive.model:=kinematic",
        f"record.path:={tmp / 'bag'}",
    )
    try:
        r = program_live(
            tmp,
            domain(15),
            str(prog),
            "--out",
            str(tmp),
            "--set",
            "integrator.dt=1e-4",
            "--timeout",
            "300",
        )
    finally:
        assert proc.stop() == 0, proc.log()
    assert r.returncode == 0, r.stderr + (tmp / "axis.log").read_text()
    return tmp, r.stdout, json.loads(r.stdout.strip().splitlines()[-1])


def test_live_agrees_with_offline(live):
    _, stdout, summary = live
    offline = run_offline(parse(PROGRAM), FAST).run
    assert "z RMS µm" in stdout and summary["blocks"] == 3
    assert abs(summary["final_position_m"] - offline.summary["final_position_m"]) < 1e-6
    assert summary["final_position_m"] == pytest.approx(0.0005, abs=2e-6)
    assert summary["max_velocity_m_s"] == pytest.approx(
        offline.summary["max_velocity_m_s"], rel=0.01
    )


def test_the_live_tables_are_in_model_time(live):
    """The read-back's times are the node's model times (log time less the recording's stamp
    origin, in integer ns): the first output within a period of the recording's first
    boundary, the commands after it (before, seconds since 1970 as floats, 0.24 µs apart: a
    1.149 s program lasted 1.1489999294281006 s)."""
    tmp, _, _ = live
    from ballscrew_ros.bag.reader import bag_info
    from ballscrew_ros.recording import KEY_START
    from ballscrew_ros.ros.program_client import series_from_bag

    series, starts, first = series_from_bag(tmp / "bag")
    start = int(dict(bag_info(tmp / "bag").metadata.custom_data)[KEY_START]) * 1e-9
    assert start <= series.t[0] <= start + 0.0011, (start, series.t[0])
    assert start <= first <= starts[0] < series.t[-1] < 1e3, (first, starts, series.t[-1])


def test_live_block_vibration_within_one_percent(live):
    tmp, _, _ = live
    from ballscrew_ros.motion.program import plan, tabulate
    from ballscrew_ros.ros.program_client import series_from_bag
    from ballscrew_ros.session import default_limits

    series, starts, _ = series_from_bag(tmp / "bag")
    zero = 0.5 * FAST.geometry.screw_length
    planned = plan(parse(PROGRAM), zero, default_limits(FAST))
    live_rows = tabulate(planned, starts, series, zero, 0.0).rows
    offline_rows = run_offline(parse(PROGRAM), FAST).run.rows
    for a, b in zip(live_rows, offline_rows):
        assert a["vibration_rms_m"] == pytest.approx(b["vibration_rms_m"], rel=0.01), a["line"]


def test_the_live_bag_reads_back_in_bulk_as_rclpy_reads_it(live):
    """The read-back in bulk at the node's CDR layouts (ros/readback.py) equals rclpy's read of
    every message, element for element, on the node's own recording (kinematic; the servo
    drive's below), and it deserialized only the layouts' and each batch's first messages."""
    tmp, _, _ = live
    in_bulk, per_message = read_both(tmp / "bag")
    assert in_bulk < 30 and per_message > 100 * in_bulk, (in_bulk, per_message)


def test_replay_of_the_live_bag_is_exact(live, tmp_path):
    tmp, _, _ = live
    bag = tmp / "bag"
    r = replay(bag, tmp_path / "replayed")
    assert r.periods > 500
    got = [
        [
            (m.log_time_ns, str(deserialize_message(m.data, JointState)))
            for m in read_messages(b, topics=["/joint_states"])
        ]
        for b in (bag, tmp_path / "replayed")
    ]
    assert got[0] == got[1] and len(got[0]) > 500


def test_live_on_a_node_not_recording_records_into_out(tmp_path):
    """A node started without record.path: the program sets it to --out/bag (absolute, whatever
    the node's working directory), reads the path back from ~/record/start's answer, and
    tabulates the finalized bag; a program with an unknown G-code before it is refused with
    its line and moves nothing, and so is one longer than the recording read back holds (a
    dwell of three years: before the fix it was sent, the node recording, and the client waited
    out --timeout) (domain offset 16)."""
    (tmp_path / "p.nc").write_text("G21 G91\nN10 G1 Z1 F600\nM30\n")
    (tmp_path / "bad.nc").write_text("G21 G91\nN10 G1 Z1 F600\nN20 G5 Z2\nM30\n")
    (tmp_path / "long.nc").write_text("G21 G91\nN10 G1 Z1 F600\nN20 G4 P99999999\nM30\n")
    proc = AxisProcess(domain(16), tmp_path / "axis.log", "pose_rate:=1000", "speed_factor:=1.0")

    def live(program: str) -> subprocess.CompletedProcess:
        return program_live(
            tmp_path,
            domain(16),
            program,
            "--out",
            "out",
            "--set",
            "integrator.dt=1e-4",
            "--timeout",
            "120",
        )

    try:
        # an unknown G-code: refused with its line before anything is sent (the good program
        # below then finds the axis still at program zero)
        bad = live("bad.nc")
        long = live("long.nc")
        recorded_before = (tmp_path / "out").exists()
        r = live("p.nc")
    finally:
        assert proc.stop() == 0, proc.log()
    assert bad.returncode == 2 and "line 3" in bad.stderr and "G5" in bad.stderr, bad.stderr
    assert "Traceback" not in bad.stderr
    assert long.returncode == 2, long.stderr
    assert re.search(
        r"line 3 \(N20 G4 P99999999\): .* beyond the [0-9.]+ s a live run reads back from the "
        r"node's recording at publish_rate 1000 Hz and pose_rate 1000 Hz .*split the program",
        long.stderr,
    ), long.stderr
    assert "Traceback" not in long.stderr and not recorded_before
    assert r.returncode == 0, r.stderr + proc.log()
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["blocks"] == 1
    # the servo drive (the node's default) is still settling when the set-point has arrived
    assert summary["final_position_m"] == pytest.approx(0.001, abs=1e-5)
    assert (tmp_path / "out" / "bag" / "metadata.yaml").is_file()
    # the servo drive's recording (servo/state too) reads back in bulk as rclpy reads it
    in_bulk, per_message = read_both(tmp_path / "out" / "bag")
    assert in_bulk < 30 and per_message > 20 * in_bulk, (in_bulk, per_message)


def test_a_program_longer_than_its_timeout_runs_while_the_node_runs_it(tmp_path):
    """--timeout is how long the client waits for the node, not how long a program may run: a
    12 s dwell with --timeout 6 runs to its end, since the node's model time moves all along
    (before, the timeout counted from the client's start: "timed out waiting for the end of
    line 2" after 6 s, exit 1) (domain offset 17)."""
    (tmp_path / "dwell.nc").write_text("G21 G91\nN10 G4 P12\nM30\n")
    proc = AxisProcess(domain(17), tmp_path / "axis.log", "speed_factor:=1.0")
    try:
        # the node running first (a first start compiles the model): the client's waits are
        # the subject, not the node's start
        probe = Probe(domain(17))
        probe.subscribe(JointState, "/joint_states")
        probe.wait_for(lambda: probe.got("/joint_states"), "/joint_states", axis=proc)
        probe.close()
        r = program_live(tmp_path, domain(17), "dwell.nc", "--out", "out", "--timeout", "6")
    finally:
        assert proc.stop() == 0, proc.log()
    assert r.returncode == 0, r.stderr + proc.log()
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["blocks"] == 1 and summary["duration_s"] >= 12.0, summary


#: a node named feed_axis that publishes joint_states, without the parameters of one and, unless
#: its argument is "services", without its ~/record services
NOT_AN_AXIS = """
import sys
import rclpy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
rclpy.init()
node = rclpy.create_node("feed_axis")
pub = node.create_publisher(JointState, "/joint_states", 10)
node.create_subscription(
    JointTrajectory, "/joint_trajectory", lambda m: print("got a trajectory", flush=True), 10
)
if sys.argv[1:] == ["services"]:
    for name in ("~/record/start", "~/record/stop"):
        node.create_service(Trigger, name, lambda req, res: res)
node.create_timer(0.01, lambda: pub.publish(JointState(name=["j"], position=[0.0])))
rclpy.spin(node)
"""


@pytest.mark.parametrize(
    ("services", "refusal"),
    [
        (
            [],
            "timed out waiting for the service /feed_axis/record/start: nothing within 5 s "
            "(--timeout); the ROS graph shows 0 server(s) of it",
        ),
        (
            ["services"],
            "/feed_axis does not declare the parameter(s) start_position, joint_name,",
        ),
    ],
    ids=["no-record-services", "no-parameters"],
)
def test_a_node_that_is_not_an_axis_is_refused_before_anything_is_sent(tmp_path, services, refusal):
    """The client matches every service it will call and reads the node's parameters before it
    sends anything, and says what it did not find (before, the stop service's client was made
    at the end of the program, after the axis had moved, and a node without the parameters
    gave a KeyError traceback) (domain offset 18)."""
    (tmp_path / "p.nc").write_text("G21 G91\nN10 G1 Z1 F600\nM30\n")
    fake = subprocess.Popen(
        [sys.executable, "-c", NOT_AN_AXIS, *services],
        env=local_ros_env(domain(18)),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        r = program_live(tmp_path, domain(18), "p.nc", "--out", "out", "--timeout", "5")
    finally:
        fake.kill()
        out, _ = fake.communicate(timeout=30)
    assert r.returncode == 1, r.stdout + r.stderr
    assert refusal in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert "got a trajectory" not in out, out
