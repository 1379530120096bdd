# SPDX-License-Identifier: Apache-2.0
"""Player: publishes a bag's messages on ROS with the recorded timing (`ballscrew-play`).

The serialized bytes are published unchanged through an rclpy publisher of the recorded type
(`Publisher.publish(bytes)` publishes raw CDR). Message i goes out at wall time
`t0 + (log_time_i - log_time_0) / rate`; with `clock_hz` > 0, /clock (rosgraph_msgs/Clock)
carries the bag time at that rate and right before each message. The publishers' QoS follows
the first recorded offered profile (reliability, durability; depth at least 10).
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.qos import parse_offered_qos
from ballscrew_ros.bag.reader import bag_info, read_messages
from ballscrew_ros.bag.rosmsg import message_class

CLOCK_TOPIC = "/clock"
MAX_SLEEP = 0.05  # s, so a signal or a clock tick is never far away
ACK_TIMEOUT = Duration(seconds=5)


@dataclass(frozen=True)
class PlayOptions:
    """How to play: speed factor, /clock rate (0: none), repeat, wait for subscribers [s]."""

    rate: float = 1.0
    clock_hz: float = 0.0
    loop: bool = False
    wait_for_subscribers: float = 0.0


def play(
    node: Node,
    bag: str | os.PathLike[str],
    options: PlayOptions,
    keep_going: Callable[[], bool] = rclpy.ok,
) -> int:
    """Publish the bag; returns the number of messages published."""
    if not options.rate > 0:
        raise BagError(f"--rate must be > 0, got {options.rate}")
    info = bag_info(bag)
    if options.clock_hz > 0 and any(t.name == CLOCK_TOPIC for t in info.metadata.topics):
        raise BagError(f"bag {bag} has its own {CLOCK_TOPIC}; play it without --clock")
    publishers = {
        t.name: node.create_publisher(message_class(t.type), t.name, _qos(t.offered_qos))
        for t in info.metadata.topics
    }
    clock = node.create_publisher(Clock, CLOCK_TOPIC, 10) if options.clock_hz > 0 else None
    _wait_for_subscribers(list(publishers.values()), options.wait_for_subscribers, keep_going)
    published = 0
    while keep_going():
        published += _play_once(bag, info.metadata.start_ns, publishers, clock, options, keep_going)
        if not options.loop:
            break
    if keep_going():  # let reliable subscribers receive the tail (not after a shutdown)
        for publisher in publishers.values():
            publisher.wait_for_all_acked(ACK_TIMEOUT)
    return published


def _play_once(
    bag: str | os.PathLike[str],
    start_ns: int,
    publishers: dict[str, Publisher[Any]],
    clock: Publisher[Clock] | None,
    options: PlayOptions,
    keep_going: Callable[[], bool],
) -> int:
    messages = read_messages(bag)
    first = next(messages, None)
    if first is None:
        return 0
    t0 = time.monotonic()  # after the first chunk is read, so message 0 is on time
    ticker = _ClockTicker(clock, start_ns, t0, options) if clock is not None else None
    count = 0
    for message in itertools.chain([first], messages):
        due = t0 + (message.log_time_ns - start_ns) / options.rate / 1e9
        while True:
            if not keep_going():
                return count
            now = time.monotonic()
            wake = due if ticker is None else min(due, ticker.tick(now, message.log_time_ns))
            if now >= due:
                break
            time.sleep(min(MAX_SLEEP, max(0.0, wake - now)))
        if ticker is not None:
            ticker.publish(message.log_time_ns)
        publishers[message.topic].publish(message.data)
        count += 1
    return count


class _ClockTicker:
    """/clock at a fixed wall-clock rate plus before each message; never goes backwards."""

    def __init__(
        self, publisher: Publisher[Clock], start_ns: int, t0: float, options: PlayOptions
    ) -> None:
        self.publisher = publisher
        self.start_ns, self.t0, self.rate = start_ns, t0, options.rate
        self.period = 1.0 / options.clock_hz
        self.next_tick = t0
        self.last_ns = -1

    def tick(self, now: float, limit_ns: int) -> float:
        """Publish the bag time if a tick is due, never past the next message's time
        ``limit_ns`` (a late wake-up must not run the clock ahead of the data); returns when
        the next tick is due."""
        if now >= self.next_tick:
            self.publish(min(limit_ns, self.start_ns + int((now - self.t0) * self.rate * 1e9)))
            self.next_tick += self.period * max(1, int((now - self.next_tick) / self.period) + 1)
        return self.next_tick

    def publish(self, ns: int) -> None:
        ns = max(ns, self.last_ns)
        self.last_ns = ns
        self.publisher.publish(
            Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
        )


def _qos(offered: str) -> QoSProfile:
    profiles = parse_offered_qos(offered)
    first = profiles[0] if profiles else None
    best_effort = first is not None and first.reliability == "best_effort"
    latched = first is not None and first.durability == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(10, first.depth if first else 10),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _wait_for_subscribers(
    publishers: list[Publisher[Any]], timeout: float, keep_going: Callable[[], bool]
) -> None:
    """Up to `timeout` s until every publisher has a subscriber (so nothing is sent to no one)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and keep_going():
        if all(p.get_subscription_count() > 0 for p in publishers):
            return
        time.sleep(MAX_SLEEP)
