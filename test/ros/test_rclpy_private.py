# SPDX-License-Identifier: Apache-2.0
"""The private rclpy API the package uses (ros/rclpy_private.py) is still there and behaves as
used: a new rclpy wheel that moves or changes one of them fails here, naming the version, instead
of in a node. Fast: rclpy is imported and a context is initialized, no node joins DDS."""

from __future__ import annotations

import inspect
from importlib import metadata
from types import SimpleNamespace

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.subscription import Subscription

from ballscrew_ros.ros import rclpy_private


def rclpy_version() -> str:
    for dist in ("ros-rclpy", "rclpy"):
        try:
            return f"{dist} {metadata.version(dist)}"
        except metadata.PackageNotFoundError:
            continue
    return "rclpy (version unknown)"


WHEEL = f"with {rclpy_version()}: see ballscrew_ros/ros/rclpy_private.py"


def test_rcl_error_is_what_a_failed_rcl_call_raises():
    """cli/axis.py catches RCLError from rclpy.init on an unparsable argument; the node catches
    it from publish. It must be an Exception (RuntimeError) and the very class rclpy raises."""
    assert issubclass(rclpy_private.RCLError, RuntimeError), WHEEL
    context = Context()
    with pytest.raises(Exception) as caught:
        rclpy.init(args=["x", "--ros-args", "-p", "no-assignment"], context=context)
    assert type(caught.value) is rclpy_private.RCLError, (
        f"{WHEEL}: rclpy.init raised {type(caught.value).__module__}."
        f"{type(caught.value).__qualname__}, not RCLError"
    )
    assert "parse" in str(caught.value), WHEEL
    assert not context.ok()


def test_subscription_handle_takes_a_message_with_its_info():
    """rclpy_private.take calls ``sub.handle.take_message(sub.msg_type, sub.raw)`` inside
    ``with sub.handle``: a property of rclpy's Subscription, the C handle a context manager,
    take_message with (message type, raw: bool) → (message, MessageInfo) or None."""
    assert isinstance(inspect.getattr_static(Subscription, "handle"), property), WHEEL
    for name in ("msg_type", "raw"):
        assert name in inspect.signature(Subscription.__init__).parameters, (
            f"{WHEEL}: Subscription.__init__ no longer takes {name!r}"
        )
    handle = rclpy_implementation.Subscription
    assert hasattr(handle, "__enter__") and hasattr(handle, "__exit__"), WHEEL
    take_message = getattr(handle, "take_message", None)
    assert take_message is not None, f"{WHEEL}: the subscription handle has no take_message"
    # pybind11 writes the signature as the docstring's first line
    signature = (take_message.__doc__ or "").splitlines()[0]
    arguments = signature[signature.index("(") + 1 : signature.index(")")].split(", ")
    assert len(arguments) == 3 and arguments[2].endswith(": bool"), (
        f"{WHEEL}: take_message is now {signature!r}"
    )


def test_polled_group_keeps_its_subscriptions_from_the_executor():
    """The executor builds its wait set from the entities whose group can execute
    (Executor.can_execute): a PolledGroup's are never waited on nor run, an ordinary group's
    are (so the check can fail)."""
    polled = SimpleNamespace(_executor_event=False, callback_group=rclpy_private.PolledGroup())
    assert Executor.can_execute(None, polled) is False, WHEEL  # type: ignore[arg-type]
    from rclpy.callback_groups import ReentrantCallbackGroup

    ordinary = SimpleNamespace(_executor_event=False, callback_group=ReentrantCallbackGroup())
    assert Executor.can_execute(None, ordinary) is True, (  # type: ignore[arg-type]
        f"{WHEEL}: Executor.can_execute no longer asks the entity's callback group"
    )
    assert polled.callback_group.beginning_execution(polled) is False


def test_take_stops_at_the_first_empty_take_and_at_the_limit():
    """take's own loop, on a stand-in handle (the real one needs DDS: the node tests)."""

    class Handle:
        def __init__(self, waiting: int) -> None:
            self.waiting, self.calls, self.held = waiting, [], False

        def __enter__(self) -> None:
            self.held = True

        def __exit__(self, *exc: object) -> None:
            self.held = False

        def take_message(self, msg_type: type, raw: bool):
            assert self.held
            self.calls.append((msg_type, raw))
            if not self.waiting:
                return None
            self.waiting -= 1
            return ("message", {"publication_sequence_number": len(self.calls)})

    sub = SimpleNamespace(handle=Handle(3), msg_type=str, raw=False)
    taken = rclpy_private.take(sub, 10)
    assert [info["publication_sequence_number"] for _, info in taken] == [1, 2, 3]
    assert sub.handle.calls == [(str, False)] * 4 and not sub.handle.held
    sub = SimpleNamespace(handle=Handle(5), msg_type=str, raw=True)
    assert len(rclpy_private.take(sub, 2)) == 2 and len(sub.handle.calls) == 2
