# SPDX-License-Identifier: Apache-2.0
"""The simulation thread (ros/pacer.py) with plain axes, no ROS: several axes in one thread each
keep their own deadlines, a failing axis is finalized and dropped while the others go on, and a
stopped one is finalized once before wait() returns."""

from __future__ import annotations

import gc
import math
import threading
import time

import pytest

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
        self.urgent = False
        self.late: list[float] = []  # s each period ran after it was due (never < 0)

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

    def handed_over(self) -> bool:
        urgent, self.urgent = self.urgent, False
        return urgent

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
    assert failing.periods == 3  # dropped when it failed
    assert fast.failed is None and slow.failed is None
    assert pacer.wait(failing)  # the thread is over: returns at once


def test_wait_on_a_pacer_never_started_returns_false():
    axis = Axis(0.001)
    axis.stop.set()
    assert not Pacer([axis]).wait(axis)
    assert axis.finished == 0  # the caller finalizes it then


class FarAxis(Axis):
    """An axis whose next period is due ``ahead`` seconds after each (a tiny speed_factor)."""

    def __init__(self, ahead: float) -> None:
        super().__init__(0.0)
        self.ahead = ahead

    def run_period(self) -> float:
        self.periods += 1
        return time.monotonic() + self.ahead


def _waits(pacer: Pacer, axis: Axis, timeout: float = 30.0) -> bool:
    """Whether wait() returns within ``timeout`` (a pacer asleep for ever does not)."""
    t = threading.Thread(target=pacer.wait, args=(axis,), daemon=True)
    t.start()
    t.join(timeout)
    return not t.is_alive()


@pytest.mark.parametrize("ahead", [1e300, math.inf, 1e9, math.nan])
def test_a_far_or_absurd_deadline_neither_kills_nor_hangs_the_thread(ahead):
    """Issue 23: a deadline 1e300 s ahead made time.sleep raise OverflowError (the thread
    died), 1e9 s slept for ever; now the thread wakes for handed-over settings and a stop."""
    axis = FarAxis(ahead)
    pacer = Pacer([axis])
    pacer.start()
    end = time.monotonic() + 30.0
    while axis.periods < 1 and time.monotonic() < end:
        time.sleep(0.01)
    axis.urgent = True  # new settings handed over: run a period now
    while axis.periods < 2 and time.monotonic() < end:
        time.sleep(0.01)
    assert axis.periods == 2 and axis.failed is None
    axis.stop.set()
    assert _waits(pacer, axis) and axis.finished == 1


def test_the_heap_at_the_start_is_out_of_the_collectors_sight():
    """Issue 23 item 14: a full collection of the node's heap (rclpy, numba, the model) held
    the GIL for ~90 ms CPU in the simulation thread when a recording's objects triggered it;
    the pacer freezes what exists at its start (the run's figures: docs/figures/reliability.md)."""
    gc.unfreeze()
    assert gc.get_freeze_count() == 0
    axis = Axis(0.01)
    pacer = Pacer([axis])
    pacer.start()
    try:
        assert gc.get_freeze_count() > 0
    finally:
        axis.stop.set()
        assert pacer.wait(axis)
