# SPDX-License-Identifier: Apache-2.0
"""The simulation thread (ros/pacer.py) with plain axes, no ROS: several axes in one thread each
keep their own deadlines, a failing axis is finalized and dropped while the others go on, and a
stopped one is finalized once before wait() returns."""

from __future__ import annotations

import threading
import time

from ballscrew_ros.ros.pacer import Pacer


class Axis:
    """A paced axis that records when each period ran and when it was due, and stops itself
    after ``stop_after`` periods (so the counts do not depend on how busy the machine is)."""

    def __init__(self, period: float, fail_at: int = 0, stop_after: int = 0) -> None:
        self.period, self.fail_at, self.stop_after = period, fail_at, stop_after
        self.periods = self.finished = 0
        self.failed: Exception | None = None
        self.stop = threading.Event()
        self.deadline = 0.0
        self.late: list[float] = []     # s each period ran after it was due (never < 0)

    def begin_periods(self, now: float) -> None:
        self.deadline = now

    def run_period(self) -> float:
        self.late.append(time.monotonic() - self.deadline)
        self.periods += 1
        if self.periods == self.fail_at:
            raise RuntimeError("boom")
        if self.periods == self.stop_after:
            self.stop.set()
        self.deadline += self.period
        return self.deadline

    def stopping(self) -> bool:
        return self.stop.is_set()

    def simulation_failed(self, exc: Exception) -> None:
        self.failed = exc

    def finish(self) -> None:
        self.finished += 1


def test_axes_in_one_thread_keep_their_own_periods():
    """Each axis runs at its own absolute deadlines: no period before it is due (how late one
    runs is the machine's load, a figure of the node benchmark's tick statistics, not judged)."""
    fast, slow = Axis(0.005, stop_after=80), Axis(0.020, stop_after=20)
    failing = Axis(0.005, fail_at=3)
    pacer = Pacer([fast, slow, failing])
    pacer.start()
    for axis in (fast, slow):
        assert pacer.wait(axis)
    assert (fast.periods, slow.periods) == (80, 20)
    for axis in (fast, slow):
        assert min(axis.late) >= 0.0, f"a period of {axis.period} s ran early: {min(axis.late)}"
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
