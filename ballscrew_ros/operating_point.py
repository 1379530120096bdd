# SPDX-License-Identifier: Apache-2.0
"""The operating-point and load vocabulary that scenario and study files share, declared with
:func:`ballscrew_ros.schema.param` like the model's parameter groups (unit and range per key).

Feed, one of (converted at this edge to the feed velocity v [m/s]):

- ``rpm``: screw speed n [1/min], v = n P_h / 60 (MODEL.md §1, single start);
- ``feed_mm_min``: v [mm/min];
- ``feed_m_s``: v [m/s].

Load on the worktable: ``force`` F_0 [N] and ``excitation: {amplitude: A [N], omega: ω [rad/s]}``
(F = F_0 + A sin ωt). A scenario gives them as vectors [x, y, z]; a study drives the axial (z)
component only and gives numbers, each checked against the range of one vector component.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ballscrew_ros.schema import check_spec, param, spec_of
from ballscrew_ros.units import MM_PER_MIN, feed_from_mm_min, feed_from_rpm

#: ξ where a run starts when none is given: the nut at mid-span, as in the paper's cases
DEFAULT_POSITION = 0.5
#: |v| of any operating point [m/s]
MAX_FEED_M_S = 2.0
#: |n| of a screw speed [1/min]
MAX_RPM = 6000.0
#: |F_0|, |A| of a load component [N]
MAX_FORCE_N = 1e6
#: ω of any excitation [rad/s]
MAX_OMEGA = 1e6


@dataclass(frozen=True)
class OperatingPoint:
    """The nut's start ξ and the feed keys (a file gives one of them), each in its own unit."""

    position: float = param(0.0, 1.0, lo_open=True, hi_open=True, doc="ξ = z_nut/L at the start")

    feed_mm_min: float = param(-MAX_FEED_M_S / MM_PER_MIN, MAX_FEED_M_S / MM_PER_MIN,
                               unit="mm/min")
    feed_m_s: float = param(-MAX_FEED_M_S, MAX_FEED_M_S, unit="m/s")
    rpm: float = param(-MAX_RPM, MAX_RPM, unit="1/min", doc="screw speed n")


@dataclass(frozen=True)
class WorktableLoad:
    """The load keys: F_0 and A [N] per axis (x, y, z), ω [rad/s]."""

    force: tuple[float, float, float] = param(-MAX_FORCE_N, MAX_FORCE_N, unit="N", doc="F_0")
    amplitude: tuple[float, float, float] = param(-MAX_FORCE_N, MAX_FORCE_N, unit="N", doc="A")
    omega: float = param(0.0, MAX_OMEGA, unit="rad/s", doc="ω")


#: the keys that set the feed (one of them)
FEED_KEYS = tuple(f.name for f in dataclasses.fields(OperatingPoint))[1:]
#: the keys of the harmonic part of the load
EXCITATION_KEYS = ("amplitude", "omega")


def checked_feed(where: str, key: str, value: Any, lead: float,
                 error: type[ValueError] = ValueError) -> float:
    """The feed velocity [m/s] of one ``FEED_KEYS`` item, range-checked in its own unit, and,
    for a screw speed, the feed velocity it makes at ``lead`` too."""
    spec = spec_of(OperatingPoint, key)
    number = check_spec(where, value, spec, error)
    v = (feed_from_rpm(number, lead) if key == "rpm" else
         feed_from_mm_min(number) if key == "feed_mm_min" else number)
    if abs(v) > MAX_FEED_M_S:   # only a screw speed on a long lead gets here
        raise error(f"{where} = {number:g} {spec.unit} at geometry.lead = {lead:g} m is a feed "
                    f"velocity of {v:g} m/s, out of range [{-MAX_FEED_M_S:g}, "
                    f"{MAX_FEED_M_S:g}] m/s")
    return v


def axial_load(where: str, key: str, value: Any, error: type[ValueError] = ValueError) -> float:
    """A study's axial ``force``, ``amplitude`` [N] or ``omega`` [rad/s], range-checked as one
    component of a scenario's vector."""
    return check_spec(where, value, spec_of(WorktableLoad, key), error)
