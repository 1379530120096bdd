# SPDX-License-Identifier: Apache-2.0
"""The simulation thread (ros/pacer.py) with plain axes, no ROS: several axes in one thread each
keep their own deadlines, a failing axis is finalized and dropped while the others go on, and a
stopped one is finalized once before wait() returns."""

from __future__ import annotations

import threading
import time

from ballscrew_ros.ros.pacer import Pacer


class Axis:
    def __init__(self, period: float, fail_at: int = 0) -> None:
        self.period, self.fail_at = period, fail_at
        self.periods = self.finished = 0
        self.failed: Exception | None = None
        self.stop = threading.Event()
        self.deadline = 0.0

    def begin_periods(self, now: float) -> None:
        self.deadline = now

    def run_period(self) -> float:
        self.periods += 1
        if self.periods == self.fail_at:
            raise RuntimeError("boom")
        self.deadline += self.period
        return self.deadline

    def stopping(self) -> bool:
        return self.stop.is_set()

    def simulation_failed(self, exc: Exception) -> None:
        self.failed = exc

    def finish(self) -> None:
        self.finished += 1


def test_axes_in_one_thread_keep_their_own_periods():
    fast, slow, failing = Axis(0.005), Axis(0.020), Axis(0.005, fail_at=3)
    pacer = Pacer([fast, slow, failing])
    pacer.start()
    time.sleep(1.0)
    for axis in (fast, slow):
        axis.stop.set()
        assert pacer.wait(axis)
    # deadlines are absolute: the counts follow the periods (loosely: a shared machine)
    assert 100 <= fast.periods <= 202 and 25 <= slow.periods <= 51, (fast.periods, slow.periods)
    assert 2.5 < fast.periods / slow.periods < 5.5
    assert (fast.finished, slow.finished) == (1, 1)
    assert isinstance(failing.failed, RuntimeError) and failing.finished == 1
    assert failing.periods == 3                      # dropped when it failed
    assert fast.failed is None and slow.failed is None
    assert pacer.wait(failing)                        # the thread is over: returns at once


def test_wait_on_a_pacer_never_started_returns_false():
    axis = Axis(0.001)
    axis.stop.set()
    assert not Pacer([axis]).wait(axis)
    assert axis.finished == 0                         # the caller finalizes it then
