# SPDX-License-Identifier: Apache-2.0
"""The DDS environment of the ROS processes the project starts by itself (demo, benchmarks,
tests): discovery stays on this machine unless the user chose otherwise. Pure; no rclpy."""

from __future__ import annotations

import os

DISCOVERY_RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
#: the highest ROS_DOMAIN_ID whose Fast DDS ports stay below Linux's ephemeral range (32768)
MAX_LOCAL_DOMAIN = 101


def keep_discovery_local() -> None:
    """For this process, before rclpy.init: localhost discovery unless already set (Fast DDS
    would otherwise multicast out of every interface; ROS_LOCALHOST_ONLY is ignored by Kilted)."""
    os.environ.setdefault(DISCOVERY_RANGE, "LOCALHOST")


def local_ros_env(domain_id: int | None = None) -> dict[str, str]:
    """The environment for a ROS child process: this one's, with localhost discovery unless set,
    and ``domain_id`` as its ROS_DOMAIN_ID when given."""
    keep_discovery_local()
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    return env
