# SPDX-License-Identifier: Apache-2.0
"""Every use of rclpy's private API in the package, in one place (the wheel is pinned, ros-rclpy
9.1.2 of Kilted; test/ros/test_rclpy_private.py fails naming the version when one of these goes).

- :data:`RCLError`: what rclpy raises when an rcl call fails (``rclpy.init`` with an unparsable
  ``--params-file`` or ``-p``, ``publish`` refused by the middleware, ``spin`` once the context
  is gone). It lives in the C extension only: ``rclpy.exceptions`` does not export it (Kilted
  has TimerCancelledError, InvalidParameter*, ... there), and rclpy's own modules take it from
  ``rclpy.impl.implementation_singleton.rclpy_implementation``, as this one does. Catching
  RuntimeError, its public base, would also swallow the package's own bugs.
- :class:`PolledGroup` and :func:`take`: subscriptions whose messages their owner's thread takes
  itself, instead of an executor. rclpy's executor costs about 0.1–0.2 ms of Python per message
  (a wait set built per wake-up, a task per callback), under the GIL: at a few kHz that is a
  core's worth, taken from the thread that must keep real time. Subclassing CallbackGroup is
  public, but that an executor then neither waits on nor runs the group's entities is its
  implementation (``Executor.can_execute`` filters the wait set by the group), and the take
  itself is ``Subscription.handle.take_message``, what ``Executor._take_subscription`` and
  ``wait_for_message`` call. The public ``rclpy.wait_for_message.wait_for_message`` builds a
  subscription and a wait set per call and returns one message without its MessageInfo (the
  sequence numbers the node counts lost commands by), so it does not serve a per-period batch.
"""

from __future__ import annotations

from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation

#: rclpy's error of a failed rcl call (a RuntimeError subclass)
RCLError: type[RuntimeError] = rclpy_implementation.RCLError


class PolledGroup(CallbackGroup):
    """A callback group no executor waits on or runs: its subscriptions are polled
    (:func:`take`)."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        pass


def take(sub: Any, limit: int) -> list[tuple[Any, dict[str, Any]]]:
    """Up to ``limit`` waiting messages of ``sub``, oldest first, each with its MessageInfo
    (``received_timestamp`` [ns, system clock], ``publication_sequence_number``, ...); a few µs
    per message."""
    out = []
    handle = sub.handle
    with handle:  # the handle is not destroyed while it is in use
        for _ in range(limit):
            taken = handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            out.append(taken)
    return out
