# SPDX-License-Identifier: Apache-2.0
"""/diagnostics' levels for stamps behind ROS time (ros/report.py, pure)."""

from __future__ import annotations

import pytest

from ballscrew_ros.ros.report import ERROR, OK, WARN, AxisReport, stamp_lag_problem
from ballscrew_ros.session import Samples


@pytest.mark.parametrize(
    ("lag", "max_lag", "level"),
    [
        (0.001, 0.0, None),  # pacing jitter: within the 2 ms tolerance even with max_lag 0
        (0.05, 0.1, None),
        (0.2, 0.1, WARN),
        (0.99, 0.1, WARN),
        (1.5, 0.1, ERROR),
        (0.5, 0.01, WARN),  # the ERROR threshold is at least 1 s
        (3.0, 0.5, WARN),
        (6.0, 0.5, ERROR),
        (-0.5, 0.1, None),  # stamps ahead (speed_factor > 1): no lag
    ],
)
def test_stamp_lag_levels(lag, max_lag, level):
    got = stamp_lag_problem(lag, max_lag)
    assert (got[0] if got else None) == level
    if got:
        assert f"{lag:.3f} s behind ROS time" in got[1]


@pytest.mark.parametrize("speed_factor", [0.0, 0.5, 2.0])
def test_stamps_that_leave_ros_time_by_request_are_no_problem(speed_factor):
    """At a speed_factor other than 1 (0: as fast as it goes) the stamps run behind or ahead of
    ROS time by request: slow motion for 20 s puts them 10 s behind, and that is no ERROR (an
    unpaced model on a loaded machine read ERROR in a disk-full test that expected its WARN)."""
    assert stamp_lag_problem(10.0, 0.1, speed_factor) is None
    assert stamp_lag_problem(10.0, 0.1, 1.0)[0] == ERROR


def test_an_error_of_the_caller_makes_the_summary_an_error():
    level, message, _ = AxisReport().summary(None, 1.0, {}, ["a warning"], ["an error"])
    assert level == ERROR and message.startswith("an error") and "a warning" in message


def _periods(report: AxisReport, saturated: list[bool]) -> None:
    """Output periods sampled by the report, each at the torque limit or not."""
    row = Samples.empty(1)
    row.loaded_balls[0] = (48.0, 48.0)
    for at_limit in saturated:
        row.torque_saturated[0] = float(at_limit)
        report.sample(row, 0)


def test_torque_saturation_warns_for_its_window():
    """Issue 20: a window in which the drive ran at its torque limit is a WARN naming the share
    of the window and T_max; the next window without it is OK again; the totals go on."""
    report = AxisReport(torque_limit=30.0)
    _periods(report, [False, True, True, False, False, False, False, False])
    level, message, values = report.summary(None, 0.0, {})
    assert level == WARN
    assert message == "torque limit reached in 25.0 % of the last window: T_max = 30 N·m"
    assert values["torque_saturated_window_pct"] == "25.0"
    _periods(report, [False] * 5)
    level, message, values = report.summary(None, 0.0, {})
    assert (level, message) == (OK, "running")
    assert values["torque_saturated_window_pct"] == "0.0"
    assert report.torque_saturated_periods == 2
    _periods(report, [True])
    level, message, _ = report.summary(None, 0.0, {}, ["stamps late"])
    assert level == WARN and message == (
        "torque limit reached in 100.0 % of the last window: T_max = 30 N·m; stamps late"
    )


def test_torque_saturation_under_a_model_error_and_in_kinematic_mode():
    """A stopped model stays an ERROR (the saturation is no further problem then); a kinematic
    axis (no torque limit) has no window key, and its rows are never saturated."""
    report = AxisReport(torque_limit=3.0)
    _periods(report, [True])
    report.model_error = "Newton did not converge"
    level, message, _ = report.summary(None, 0.0, {})
    assert level == ERROR and "torque limit" not in message
    kinematic = AxisReport()
    _periods(kinematic, [False] * 3)
    level, message, values = kinematic.summary(None, 0.0, {})
    assert (level, message) == (OK, "running") and "torque_saturated_window_pct" not in values
