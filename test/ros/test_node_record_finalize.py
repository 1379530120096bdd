# SPDX-License-Identifier: Apache-2.0
"""A bag is finalized off the simulation thread: its summary and fsyncs wait on the disk, and a
stop under load (0.3 s per bag) used to hold the model still, so that a burst of record start/stop
cycles left it without a period run (the storm experiment's bags held their label only).

A real node in its own process (domain offset 86) whose bag close is held until the test lets it
go (a disk that takes its time): the model must go on through the held close, and ``stop()``
must not return before the bag is finalized. No timing is asserted: a held close either lets the
periods run or it does not."""

from __future__ import annotations

from domains import domain
from node_harness import run_node_script

DOMAIN = domain(86)

SCRIPT = r"""
import json, os, sys, threading, time
import rclpy
from std_srvs.srv import Trigger
from ballscrew_ros.node_settings import NODE_CONFIG
from ballscrew_ros.ros import recorder
from ballscrew_ros.ros.node import FeedAxisNode

closing, release = threading.Event(), threading.Event()
close = recorder.Recorder.close
def held_close(self):  # the close waits until the test lets it go
    closing.set()
    release.wait()
    close(self)
recorder.Recorder.close = held_close

def wait(done, seconds=60.0):
    end = time.monotonic() + seconds
    while not done() and time.monotonic() < end:
        time.sleep(0.01)
    return done()

rclpy.init(args=["--ros-args", "--params-file", str(NODE_CONFIG)])
node = FeedAxisNode()
node.prepare(threading.Event())
node.start()
first, second = (os.path.join(sys.argv[1], name) for name in ("first", "second"))
out = {"started": node.start_recording(first)}
wait(lambda: node.recorder is not None and node.recorder.message_count > 50)
node._on_record_stop(Trigger.Request(), Trigger.Response())
out["close_began"] = closing.wait(60)
steps = node.driver.steps
# the model goes on while the bag's close is held: 200 periods (0.2 s of model time)
out["periods_while_held"] = wait(lambda: node.driver.steps >= steps + 200, 30.0)
out["periods_run"] = node.driver.steps - steps
out["second_started"] = node.start_recording(second)
wait(lambda: node.recorder is not None and node.recorder.message_count > 50)
release.set()
wait(lambda: os.path.exists(os.path.join(first, "metadata.yaml")))
# the second bag's close is held too, and stop() waits for it
closing.clear()
release.clear()
stopper = threading.Thread(target=node.stop)
stopper.start()
out["second_close_began"] = closing.wait(60)
stopper.join(1.0)
out["stop_returned_while_held"] = not stopper.is_alive()
release.set()
stopper.join(60)
out["stop_returned"] = not stopper.is_alive()
out["finalized"] = [os.path.exists(os.path.join(p, "metadata.yaml")) for p in (first, second)]
print(json.dumps(out), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def test_the_model_runs_on_while_a_bag_is_finalized_and_stop_waits_for_it(tmp_path):
    got, log = run_node_script(SCRIPT, DOMAIN, str(tmp_path), timeout=300)
    assert got["started"] == "" and got["second_started"] == "", got
    assert got["close_began"] and got["second_close_began"], got
    assert got["periods_while_held"], f"the model stood still while a bag closed: {got}"
    assert not got["stop_returned_while_held"] and got["stop_returned"], got
    assert got["finalized"] == [True, True], got
    assert log.count("recording finalized") == 2, log
