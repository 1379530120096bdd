# SPDX-License-Identifier: Apache-2.0
"""Issue 23, the node at run time against a hostile user: a simulation thread that dies is
reported and ends the process non-zero; use_sim_time is fixed at the start; an unwritable
record.path is a WARN naming the reason; two axes of one full name are told (domains 80-89)."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

from bag_support import anyreader_messages
from diagnostic_msgs.msg import DiagnosticArray
from domains import domain
from node_harness import FAST_MODEL, WAIT, AxisProcess, Probe, diag_values, ros_env, stamp_s
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger
from test_node_services import _file_size_limit

from ballscrew_ros.ros.node import EXIT_SIMULATION_FAILED

#: ballscrew-axis whose simulation thread raises (a bug, on purpose) at an output period from the
#: 300th on: at once without a trigger file, else once the test has made the file; it prints the
#: period it died in
SABOTAGED = """
import os, sys
from ballscrew_ros.axis import driver
advance = driver.AxisDriver.advance
TRIGGER = {trigger!r}
def sabotaged(self):
    if self.steps >= 300 and (TRIGGER is None or os.path.exists(TRIGGER)):
        print(f"sabotage: killed after {{self.steps}} periods", flush=True)
        raise RuntimeError("simulation thread killed on purpose by the test")
    return advance(self)
driver.AxisDriver.advance = sabotaged
from ballscrew_ros.cli.{cli} import main
sys.exit(main(sys.argv[1:]))
"""


WARN_LEVEL, ERROR_LEVEL = b"\x01", b"\x02"


def test_a_dead_simulation_thread_is_reported_and_ends_the_process_non_zero(tmp_path):
    """Issue 23 item 2: ERROR in /diagnostics (sent by the executor's watchdog: the dead thread
    sends nothing), a log line, the recording finalized with what it held, and exit code 3
    without any signal (so `respawn` restarts the axis)."""
    bag, trigger = tmp_path / "run", tmp_path / "kill-now"
    probe = Probe(domain(80))
    probe.subscribe(DiagnosticArray, "/diagnostics")
    proc = AxisProcess(
        domain(80),
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        "diagnostics_period:=0.2",
        f"record.path:={bag}",
        code=SABOTAGED.format(trigger=str(trigger), cli="axis"),
    )
    try:
        # the thread dies only once the probe hears the node: its few ERROR reports before the
        # exit cannot fall before the discovery of a loaded machine has matched the two
        probe.wait_for(
            lambda: bool(probe.got("/diagnostics")), "the node's /diagnostics", axis=proc
        )
        trigger.touch()

        def error_reported() -> bool:
            return any(
                m.status[0].level == ERROR_LEVEL
                and "simulation thread stopped" in m.status[0].message
                for m in probe.got("/diagnostics")
            )

        probe.wait_for(error_reported, "an ERROR saying the simulation thread stopped")
        try:
            code = proc.proc.wait(WAIT)
        except subprocess.TimeoutExpired:
            code = None
    finally:
        probe.close()
        proc.stop()
    log = proc.log()
    assert code == EXIT_SIMULATION_FAILED, log
    assert "simulation thread stopped: RuntimeError('simulation thread killed on purpose" in log
    message = next(
        m.status[0].message for m in probe.got("/diagnostics") if m.status[0].level == ERROR_LEVEL
    )
    assert "killed on purpose" in message and f"exits with code {EXIT_SIMULATION_FAILED}" in message
    periods = int(re.search(r"sabotage: killed after (\d+) periods", log).group(1))
    imu = [t for topic, t, _ in anyreader_messages(bag) if topic == "/worktable/imu"]
    assert len(imu) == periods, (len(imu), periods)  # every period run, recorded and finalized


def _set(probe: Probe, name: str, value: ParameterValue) -> SetParametersResult:
    req = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
    return probe.answer(SetParameters, "/feed_axis/set_parameters", req).results[0]


def test_use_sim_time_is_refused_at_run_time(tmp_path):
    """Issue 23 item 4: use_sim_time := true was accepted mid-run and moved every stamp to
    another clock; it is refused with the reason, the clock and the stamps stay."""
    proc = AxisProcess(domain(81), tmp_path / "axis.log")
    probe = Probe(domain(81))
    try:
        probe.subscribe(Imu, "/worktable/imu")
        probe.wait_for(lambda: probe.got("/worktable/imu"), "imu", axis=proc)
        result = _set(
            probe,
            "use_sim_time",
            ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True),
        )
        assert not result.successful
        assert "use_sim_time is fixed at the start" in result.reason
        get = probe.answer(
            GetParameters,
            "/feed_axis/get_parameters",
            GetParameters.Request(names=["use_sim_time"]),
        )
        assert get.values[0].bool_value is False
        n = len(probe.got("/worktable/imu"))
        probe.wait_for(lambda: len(probe.got("/worktable/imu")) > n + 100, "imu goes on", axis=proc)
        wall = time.time()
        # stamps stay on the node clock (ROS time = wall time here), not on an absent /clock
        assert abs(stamp_s(probe.got("/worktable/imu")[-1]) - wall) < 60.0
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()


def _string(text: str) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def test_an_unwritable_record_path_is_a_warn_and_a_failed_recording_can_be_replaced(tmp_path):
    """Issue 23 item 9: record.path under a regular file logged one ERROR and then /diagnostics
    said OK "running"; and after a recording failed (the disk full: files stop at 256 KiB
    here), ~/record/start answered "already recording". Now: WARN naming the reason, and a
    new recording starts."""
    regular = tmp_path / "file"
    regular.write_text("x")
    proc = AxisProcess(
        domain(82),
        tmp_path / "axis.log",
        "speed_factor:=0.0",
        "diagnostics_period:=0.2",
        f"record.path:={regular / 'bag'}",
        preexec=_file_size_limit,
    )
    probe = Probe(domain(82))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")

        def last_says(*words: str) -> bool:
            got = probe.got("/diagnostics")
            return bool(got) and all(w in got[-1].status[0].message for w in words)

        probe.wait_for(
            lambda: last_says("not recording", "Not a directory"),
            "a WARN naming why the recording did not start",
            axis=proc,
        )
        assert probe.got("/diagnostics")[-1].status[0].level == WARN_LEVEL
        assert "Not a directory" in diag_values(probe.got("/diagnostics")[-1])["record_error"]
        for k in (1, 2):
            bag = tmp_path / f"full{k}"
            assert _set(probe, "record.path", _string(str(bag))).successful
            answer = probe.answer(Trigger, "/feed_axis/record/start", Trigger.Request())
            assert answer.success and answer.message.startswith(f"recording to {bag}"), answer

            def failed(bag: Path = bag) -> bool:
                return last_says("recording failed", "disk full") and diag_values(
                    probe.got("/diagnostics")[-1]
                )["record_path"] == str(bag)

            probe.wait_for(failed, f"recording {k} failing (256 KiB)", axis=proc)
    finally:
        probe.close()
        code = proc.stop()
    assert code == 0, proc.log()


def test_a_second_axis_of_the_same_full_name_is_a_warn(tmp_path):
    """Issue 23 item 11: two /feed_axis in one domain ran side by side without a word; each now
    says WARN in /diagnostics (and logs it once) while it sees the other."""
    axes = [
        AxisProcess(
            domain(83), tmp_path / f"axis{k}.log", "speed_factor:=0.0", "diagnostics_period:=0.2"
        )
        for k in (1, 2)
    ]
    probe = Probe(domain(83))
    try:
        probe.subscribe(DiagnosticArray, "/diagnostics")

        def warned() -> bool:
            return any(
                m.status[0].level == WARN_LEVEL
                and "other node(s) named /feed_axis" in m.status[0].message
                for m in probe.got("/diagnostics")
            )

        probe.wait_for(warned, "a WARN about the namesake", axis=axes[0])
    finally:
        probe.close()
        codes = [a.stop() for a in axes]
    assert codes == [0, 0], [a.log() for a in axes]
    assert any(a.log().count("other node(s) named /feed_axis") == 1 for a in axes)


def test_a_one_process_machine_whose_simulation_thread_dies_exits_non_zero(tmp_path):
    """Item 2 for `ballscrew-machine --one-process`: its axes share one simulation thread;
    when it dies, each axis reports ERROR and the machine exits with code 3."""
    code = SABOTAGED.format(trigger=None, cli="machine")
    log = tmp_path / "machine.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-c",
                code,
                "--one-process",
                "--ros-args",
                *FAST_MODEL,
                "-p",
                "speed_factor:=0.0",
                "-p",
                "diagnostics_period:=0.2",
            ],
            env=ros_env(domain(84)),
            stdout=out,
            stderr=subprocess.STDOUT,
        )
        try:
            exit_code = proc.wait(WAIT)
        except subprocess.TimeoutExpired:
            proc.kill()
            exit_code = proc.wait()
    text = log.read_text()
    assert exit_code == EXIT_SIMULATION_FAILED, text
    assert text.count("exits with code 3") >= 1 and "killed on purpose" in text, text
