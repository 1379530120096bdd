# SPDX-License-Identifier: Apache-2.0
"""The simulation thread: it runs the output periods of one or more axes, each at its own
absolute deadlines on the monotonic clock, sleeping until the earliest one is due.

A node paces itself (one axis, one thread). ``ballscrew-machine --one-process`` paces every
axis in one thread: one wake-up per period for the machine instead of one per axis (each costs
tens of µs of CPU), and no GIL hand-off between simulation threads. An axis that stops (its
:meth:`~PacedAxis.stopping` is set) or fails is finalized and dropped; the others go on.
"""

from __future__ import annotations

import gc
import os
import sys
import threading
import time
from collections.abc import Sequence
from typing import Protocol

#: GIL switch interval while an axis runs [s]: a thread waiting for the GIL asks its holder to
#: drop it only after this long (5 ms by default, five output periods), so a busy executor
#: thread (a flood of commands) would delay every period of the paced thread
GIL_SWITCH_INTERVAL = 2e-4
#: the longest sleep [s]: however far off a deadline (a slow speed_factor at a low output
#: rate), the thread looks this often whether an axis stops or was handed new settings
MAX_SLEEP = 0.05


class PacedAxis(Protocol):
    """What the pacer needs of an axis (:class:`~ballscrew_ros.ros.node.FeedAxisNode`)."""

    def begin_periods(self, now: float) -> None:
        """Pacing state for a first period at ``now`` (monotonic s)."""

    def run_period(self) -> float:
        """One output period; the monotonic time [s] when the next one is due."""

    def stopping(self) -> bool:
        """True once the axis is to stop."""

    def handed_over(self) -> bool:
        """True when something waits that is to take effect now, not at the deadline (new
        settings: a new speed_factor re-times the periods)."""

    def simulation_failed(self, exc: Exception) -> None:
        """``run_period`` raised ``exc``: say so (the axis is then finalized)."""

    def finish(self) -> None:
        """Finalize (the recording); called once, in the simulation thread."""


class Pacer:
    """One simulation thread for ``axes``, at SCHED_FIFO ``priority`` (0: normal scheduling);
    :meth:`start` it, :meth:`wait` for an axis."""

    def __init__(self, axes: Sequence[PacedAxis], priority: int = 0) -> None:
        self._axes = list(axes)
        self.priority = priority
        self._finished: set[int] = set()  # id() of the axes finalized
        self._done = threading.Condition()
        self._ended = False  # the thread's loop is over
        self._thread = threading.Thread(target=self._run, name="feed_axis_sim", daemon=True)

    def start(self) -> str:
        """Start the thread; '' or why its real-time priority was refused (it then runs with
        normal scheduling). A real-time thread is woken at its deadline even when other work
        keeps every core busy (a flood of commands: issue 15's S1)."""
        sys.setswitchinterval(min(sys.getswitchinterval(), GIL_SWITCH_INTERVAL))  # process-wide
        # what exists now (rclpy, numpy, numba's compiler, the model) is never garbage: out of
        # the cyclic collector's sight. A recording's surviving objects trigger full
        # collections, which otherwise walked that whole heap in whichever thread allocated,
        # mostly this one, with the GIL held (a 1-s window at RTF 0.63 on a quiet machine)
        gc.freeze()
        self._thread.start()
        if not self.priority:
            return ""
        native_id = self._thread.native_id
        assert native_id is not None  # set before start() returns
        try:  # Linux: a thread's native id is a pid to the scheduler calls
            os.sched_setscheduler(native_id, os.SCHED_FIFO, os.sched_param(self.priority))
        except (AttributeError, OSError) as exc:  # no SCHED_FIFO here, or not permitted
            self.priority = 0
            return f"SCHED_FIFO priority refused ({exc}); normal scheduling"
        return ""

    def alive(self) -> bool:
        """The thread runs (or has not started yet)."""
        return not self._ended and (self._thread.ident is None or self._thread.is_alive())

    def wait(self, axis: PacedAxis) -> bool:
        """Until ``axis`` (which is stopping) is finalized; False if the thread never ran it."""
        with self._done:
            self._done.wait_for(
                lambda: id(axis) in self._finished or self._ended or not self._thread.is_alive()
            )
            return id(axis) in self._finished

    def _run(self) -> None:
        axes = list(self._axes)
        now = time.monotonic()
        due = {}
        for axis in axes:
            axis.begin_periods(now)
            due[id(axis)] = now
        try:
            while axes:
                for axis in list(axes):
                    if axis.stopping():
                        axes.remove(axis)
                        self._finish(axis)
                    elif due[id(axis)] <= time.monotonic() or axis.handed_over():
                        try:
                            due[id(axis)] = axis.run_period()
                        except Exception as exc:  # the context went away, or a bug
                            axis.simulation_failed(exc)
                            axes.remove(axis)
                            self._finish(axis)
                if axes:  # MAX_SLEEP first: min() keeps it against a NaN deadline too
                    wait = min(MAX_SLEEP, *(due[id(a)] - time.monotonic() for a in axes))
                    if wait > 0:
                        time.sleep(wait)
        finally:
            for axis in axes:
                self._finish(axis)
            gc.unfreeze()  # the run is over: the interpreter's last collection sees it all
            with self._done:
                self._ended = True
                self._done.notify_all()

    def _finish(self, axis: PacedAxis) -> None:
        try:
            axis.finish()
        finally:
            with self._done:
                self._finished.add(id(axis))
                self._done.notify_all()
