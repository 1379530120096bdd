# SPDX-License-Identifier: Apache-2.0
"""The operating-point and load vocabulary that scenario and study files share.

Feed, one of (converted at this edge to the feed velocity v [m/s]):

- ``rpm``: screw speed n [1/min], v = n P_h / 60 (MODEL.md §1, single start);
- ``feed_mm_min``: v [mm/min];
- ``feed_m_s``: v [m/s].

Load on the worktable: ``force`` F_0 [N] and ``excitation: {amplitude: A [N], omega: ω [rad/s]}``
(F = F_0 + A sin ωt). A scenario gives them as vectors [x, y, z]; a study drives the axial (z)
component only and gives numbers.
"""

from __future__ import annotations

from typing import Any

from ballscrew_ros.schema import check_number
from ballscrew_ros.units import feed_from_mm_min, feed_from_rpm

#: the keys that set the feed (one of them)
FEED_KEYS = ("feed_mm_min", "feed_m_s", "rpm")
#: the keys of the harmonic part of the load
EXCITATION_KEYS = ("amplitude", "omega")
#: |v| of any operating point [m/s]
MAX_FEED_M_S = 2.0
#: |n| of a study's screw speed [1/min]
MAX_RPM = 6000.0
#: |F_0|, |A| of a study's axial load [N]
MAX_FORCE_N = 1e6
#: ω of any excitation [rad/s]
MAX_OMEGA = 1e6


def feed_from_units(mm_min: float | None = None, m_s: float | None = None,
                    rpm: float | None = None, lead: float = 16e-3,
                    error: type[ValueError] = ValueError) -> float:
    """The feed velocity [m/s] from mm/min, m/s or screw rpm (v = n P_h / 60); one of them."""
    given = [x for x in (mm_min, m_s, rpm) if x is not None]
    if len(given) > 1:
        raise error("give only one of --feed-mm-min, --feed-m-s, --rpm")
    if mm_min is not None:
        return feed_from_mm_min(mm_min)
    if rpm is not None:
        return feed_from_rpm(rpm, lead)
    return m_s or 0.0


def checked_feed(where: str, key: str, value: Any, lead: float,
                 error: type[ValueError] = ValueError) -> float:
    """The feed velocity [m/s] of one ``FEED_KEYS`` item, range-checked (rpm in its own unit)."""
    if key == "rpm":
        rpm = check_number(where, value, -MAX_RPM, MAX_RPM, error=error)
        return feed_from_units(rpm=rpm, lead=lead)
    number = check_number(where, value, error=error)
    v = feed_from_units(mm_min=number) if key == "feed_mm_min" else number
    check_number(f"{where} (feed velocity)", v, -MAX_FEED_M_S, MAX_FEED_M_S, unit="m/s",
                 error=error)
    return v


def vector3(where: str, value: Any, error: type[ValueError] = ValueError
            ) -> tuple[float, float, float]:
    """Three numbers [x, y, z]."""
    try:
        x, y, z = (float(v) for v in value)
    except (TypeError, ValueError):
        raise error(f"{where}: expected three numbers [x, y, z], got {value!r}") from None
    return (x, y, z)


def axial_load(where: str, key: str, value: Any, error: type[ValueError] = ValueError) -> float:
    """A study's axial ``force``, ``amplitude`` [N] or ``omega`` [rad/s], range-checked."""
    if key == "omega":
        return check_number(where, value, 0.0, MAX_OMEGA, error=error)
    return check_number(where, value, -MAX_FORCE_N, MAX_FORCE_N, error=error)
