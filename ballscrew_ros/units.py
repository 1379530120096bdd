# SPDX-License-Identifier: Apache-2.0
"""Unit conversions at the edges (the code is SI inside): feed in mm/min and screw speed in rpm,
the units a CNC control and a machine data sheet use."""

from __future__ import annotations

#: 1 mm/min in m/s
MM_PER_MIN = 1e-3 / 60.0


def feed_from_mm_min(feed_mm_min: float) -> float:
    """Feed velocity [m/s] from mm/min."""
    return feed_mm_min * MM_PER_MIN


def feed_to_mm_min(feed_velocity: float) -> float:
    """Feed velocity [mm/min] from m/s."""
    return feed_velocity / MM_PER_MIN


def feed_from_rpm(screw_rpm: float, lead: float) -> float:
    """Feed velocity [m/s] of a screw turning at ``screw_rpm`` with lead P_h [m]: v = n P_h / 60
    (MODEL.md §3: n [rpm] = v_feed / P_h, in revolutions per minute)."""
    return screw_rpm * lead / 60.0
