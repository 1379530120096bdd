# SPDX-License-Identifier: Apache-2.0
"""The ROS_DOMAIN_IDs of the test suite, every one from one base.

A test names its domain by an offset (``domain(23)``), never by a number of its own: the base
(``BALLSCREW_TEST_DOMAIN_BASE``, default 0, so offset = ID) moves the whole suite, so that two
checkouts or a colcon user on a shared host keep their tests apart. IDs wrap inside 0-101, the
range in which Fast DDS' port arithmetic on Linux stays below the ephemeral ports."""

from __future__ import annotations

import os

from ballscrew_ros.ros.environment import MAX_LOCAL_DOMAIN

BASE_VARIABLE = "BALLSCREW_TEST_DOMAIN_BASE"
#: domain IDs the suite may use: 0 .. MAX_DOMAIN
MAX_DOMAIN = MAX_LOCAL_DOMAIN


def base() -> int:
    """The suite's base domain, from the environment (a clear error for a bad value)."""
    text = os.environ.get(BASE_VARIABLE, "0")
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{BASE_VARIABLE}={text!r}: not an integer (0-{MAX_DOMAIN})") from None
    if not 0 <= value <= MAX_DOMAIN:
        raise ValueError(f"{BASE_VARIABLE}={value}: out of range 0-{MAX_DOMAIN}")
    return value


def domain(offset: int) -> int:
    """The ROS_DOMAIN_ID of the test that owns ``offset`` (0-101)."""
    if not 0 <= offset <= MAX_DOMAIN:
        raise ValueError(f"domain offset {offset}: out of range 0-{MAX_DOMAIN}")
    return (base() + offset) % (MAX_DOMAIN + 1)
