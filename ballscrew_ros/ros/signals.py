# SPDX-License-Identifier: Apache-2.0
"""SIGINT/SIGTERM for the package's ROS processes: a signal sets an event, it raises nothing.

rclpy's own handler (``SignalHandlerOptions.ALL``) chains to Python's, whose SIGINT raises
KeyboardInterrupt wherever the main thread is: inside a subscription callback that raise came
between the MCAP record and the count of it, and the bag's metadata.yaml said one message less
than its file. So the processes init rclpy with ``SignalHandlerOptions.NO``, install
:class:`Stopping`, and end their loops when its event is set.
"""

from __future__ import annotations

import signal
import sys
import threading
from types import FrameType

from rclpy.executors import Executor, ExternalShutdownException

from ballscrew_ros.ros.rclpy_private import RCLError


class Stopping:
    """SIGINT/SIGTERM → ``event`` set; a repeated signal only says that shutdown is under way
    (so it cannot interrupt the finalization of a bag)."""

    def __init__(self, program: str) -> None:
        self.program = program
        self.event = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        if self.event.is_set():
            print(
                f"{self.program}: already stopping (finalizing the recording)",
                file=sys.stderr,
                flush=True,
            )
        self.event.set()

    @staticmethod
    def ignore_late_signals() -> None:
        """Once done: the interpreter's finalization restores the default handlers, and a late
        second signal would turn a clean exit into a kill (seen: exit -2 after the bag was
        final)."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def spin_until_shutdown(executor: Executor) -> None:
    """``executor.spin()`` (for a thread of its own) until the executor or the context ends."""
    try:
        executor.spin()
    except (ExternalShutdownException, RCLError):  # the context went first
        pass
