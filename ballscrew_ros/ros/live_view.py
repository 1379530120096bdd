# SPDX-License-Identifier: Apache-2.0
"""The live view: the node's outputs served over the Foxglove WebSocket protocol
(subprotocol ``foxglove.sdk.v1``) by the ``foxglove-sdk`` server, as a Foxglove app or any
client of the protocol sees a ROS 2 bridge: one channel per topic, ``cdr`` messages with their
``ros2msg`` schema (the same full definitions the bag writer stores, bag/types.py), and the
very CDR bytes that go to DDS and into the bag.

Why ``foxglove-sdk`` and not ``foxglove-websocket``: the SDK's server runs in Rust on its own
threads, so :meth:`LiveView.publish` only hands bytes over (a few µs, nothing when no client
subscribed the channel) and the simulation thread never waits on a socket; ``foxglove-websocket``
is pure asyncio Python, would need an event loop thread of its own in the node and costs
Python time per message and per client, and it is no longer developed (the SDK replaced it).

No rclpy here: topics are registered with their ROS type names, messages come as bytes.
"""

from __future__ import annotations

import foxglove
from foxglove import Channel, Context, Schema

from ballscrew_ros.bag.types import MESSAGE_ENCODING, SCHEMA_ENCODING, message_type
from ballscrew_ros.errors import BallscrewError

SUBPROTOCOL = "foxglove.sdk.v1"  # what a client asks for in Sec-WebSocket-Protocol


class LiveViewError(BallscrewError, RuntimeError):
    """The server could not start (port taken, address not local to this machine...)."""


class LiveView:
    """A Foxglove WebSocket server for one node's topics; :meth:`close` stops it."""

    def __init__(self, address: str, port: int, name: str) -> None:
        self._context = Context()
        self._channels: dict[str, Channel] = {}
        try:
            self._server = foxglove.start_server(
                name=name,
                host=address,
                port=port,
                context=self._context,
                supported_encodings=[MESSAGE_ENCODING],
            )
        except RuntimeError as exc:  # FoxgloveError: address in use, unknown host
            raise LiveViewError(f"foxglove server on {address}:{port}: {exc}") from None

    @property
    def port(self) -> int:
        """The port the server listens on (the one asked for, or the one picked for 0)."""
        return self._server.port

    def add_topic(self, topic: str, type_name: str) -> None:
        """Advertise ``topic`` (fully resolved) of ROS type ``type_name`` ('pkg/msg/Type')."""
        t = message_type(type_name)
        schema = Schema(name=t.name, encoding=SCHEMA_ENCODING, data=t.definition.encode())
        self._channels[topic] = Channel(
            topic, schema=schema, message_encoding=MESSAGE_ENCODING, context=self._context
        )

    def publish(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        """Send one serialized message to the clients subscribed to ``topic``."""
        channel = self._channels[topic]
        if channel.has_sinks():
            channel.log(cdr, log_time=log_time_ns)

    def close(self) -> None:
        self._server.stop()
        for channel in self._channels.values():
            channel.close()
