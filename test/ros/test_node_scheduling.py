# SPDX-License-Identifier: Apache-2.0
"""thread_priority: the simulation thread runs at SCHED_FIFO where the process may ask for it
(issue 15's S1: under a flood of commands a normally scheduled thread was woken late), and says
so in /diagnostics; where it may not, one warning and normal scheduling, the axis runs either way.
A real node in its own process (domain offset 59); whether SCHED_FIFO is permitted is found out by a
second process trying it, independently of the node."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from domains import domain
from node_harness import run_node_script

DOMAIN = domain(59)
PRIORITY = 10

SCRIPT = r"""
import json, os, sys, threading, time
import rclpy
from ballscrew_ros.node_settings import NODE_CONFIG
from ballscrew_ros.ros.node import FeedAxisNode

rclpy.init(args=["--ros-args", "--params-file", str(NODE_CONFIG),
                 "-p", f"thread_priority:={sys.argv[1]}", "-p", "diagnostics_period:=0.2"])
node = FeedAxisNode()
sent, emit = [], node._emit
def spy(role, msg, t):   # the diagnostics as the node publishes them
    if role == "diagnostics":
        sent.append(msg)
    emit(role, msg, t)
node._emit = spy
node.prepare(threading.Event())
node.start()
time.sleep(1.5)
sim = next(t for t in threading.enumerate() if t.name == "feed_axis_sim")
policy = os.sched_getscheduler(sim.native_id)
running, periods = node.running, node.driver.steps
node.stop()
values = {kv.key: kv.value for kv in sent[-1].status[0].values}
print(json.dumps({"fifo": policy == os.SCHED_FIFO, "scheduling": values["scheduling"],
                  "running": running, "periods": periods}), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def _fifo_permitted() -> bool:
    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({PRIORITY}))",
        ],
        capture_output=True,
        timeout=30,
    )
    return probe.returncode == 0


@pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="no SCHED_FIFO on this platform")
@pytest.mark.parametrize("priority", [0, PRIORITY])
def test_thread_priority_takes_sched_fifo_where_permitted(priority):
    got, log = run_node_script(SCRIPT, DOMAIN, str(priority))
    assert got["running"] and got["periods"] > 500, got  # real time, ~1.5 s at 1 kHz
    refused = [line for line in log.splitlines() if "SCHED_FIFO priority refused" in line]
    if priority and _fifo_permitted():
        assert got["fifo"] and got["scheduling"] == f"SCHED_FIFO {priority}", got
        assert not refused
    else:
        assert not got["fifo"] and got["scheduling"] == "normal", got
        assert len(refused) == (1 if priority else 0), log
