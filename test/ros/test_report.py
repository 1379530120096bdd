# SPDX-License-Identifier: Apache-2.0
"""/diagnostics' levels for stamps behind ROS time (ros/report.py, pure)."""

from __future__ import annotations

import pytest

from ballscrew_ros.ros.report import ERROR, WARN, AxisReport, stamp_lag_problem


@pytest.mark.parametrize(("lag", "max_lag", "level"), [
    (0.001, 0.0, None),     # pacing jitter: within the 2 ms tolerance even with max_lag 0
    (0.05, 0.1, None), (0.2, 0.1, WARN), (0.99, 0.1, WARN), (1.5, 0.1, ERROR),
    (0.5, 0.01, WARN),      # the ERROR threshold is at least 1 s
    (3.0, 0.5, WARN), (6.0, 0.5, ERROR),
    (-0.5, 0.1, None),      # stamps ahead (speed_factor > 1): no lag
])
def test_stamp_lag_levels(lag, max_lag, level):
    got = stamp_lag_problem(lag, max_lag)
    assert (got[0] if got else None) == level
    if got:
        assert f"{lag:.3f} s behind ROS time" in got[1]


def test_an_error_of_the_caller_makes_the_summary_an_error():
    level, message, _ = AxisReport().summary(None, 1.0, {}, ["a warning"], ["an error"])
    assert level == ERROR and message.startswith("an error") and "a warning" in message
