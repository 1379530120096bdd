# SPDX-License-Identifier: Apache-2.0
"""Subscriptions whose messages their owner's thread takes itself, instead of an executor.

rclpy's executor costs about 0.1–0.2 ms of Python per message (a wait set built per wake-up, a
task per callback), under the GIL: at a few kHz that is a core's worth, taken from the thread
that must keep real time. A subscription in a :class:`PolledGroup` is left alone by every
executor that honours callback groups (it is neither waited on nor run); :func:`take` gets what
arrived, a few µs per message.
"""

from __future__ import annotations

from typing import Any

from rclpy.callback_groups import CallbackGroup


class PolledGroup(CallbackGroup):
    """A callback group no executor waits on or runs: its subscriptions are polled."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        pass


def take(sub: Any, limit: int) -> list[tuple[Any, dict[str, Any]]]:
    """Up to ``limit`` waiting messages of ``sub``, oldest first, each with its MessageInfo
    (``received_timestamp`` [ns, system clock], ``publication_sequence_number``, ...)."""
    out = []
    handle = sub.handle
    with handle:
        for _ in range(limit):
            taken = handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            out.append(taken)
    return out
