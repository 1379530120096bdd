# SPDX-License-Identifier: Apache-2.0
"""The operating-point and load vocabulary that scenario and study files share, declared with
:func:`ballscrew_ros.schema.param` like the model's parameter groups (unit and range per key).

Feed, one of (converted at this edge to the feed velocity v [m/s]):

- ``rpm``: screw speed n [1/min], v = n P_h / 60 (MODEL.md §1, single start);
- ``feed_mm_min``: v [mm/min];
- ``feed_m_s``: v [m/s].

The one :class:`Load` on the worktable, F = F_0 + A sin ωt: ``force`` F_0 [N] and
``excitation: {amplitude: A [N], omega: ω [rad/s]}``. A scenario gives them as vectors
[x, y, z]; a study drives the axial (z) component only and gives numbers, each checked against
the range of one vector component; a G-code LOAD comment gives F_z, A_z and f [Hz]; the node
has excitation.amplitude [x, y, z] N and excitation.frequency [Hz].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace
from typing import Any

from ballscrew_ros.schema import check_number, check_spec, param, spec_of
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
#: rad per cycle: ω = 2π f
TWO_PI = 2.0 * math.pi
#: a load vector with no component
ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class OperatingPoint:
    """The nut's start ξ and the feed keys (a file gives one of them), each in its own unit."""

    position: float = param(0.0, 1.0, lo_open=True, hi_open=True, doc="ξ = z_nut/L at the start")

    feed_mm_min: float = param(-MAX_FEED_M_S / MM_PER_MIN, MAX_FEED_M_S / MM_PER_MIN, unit="mm/min")
    feed_m_s: float = param(-MAX_FEED_M_S, MAX_FEED_M_S, unit="m/s")
    rpm: float = param(-MAX_RPM, MAX_RPM, unit="1/min", doc="screw speed n")


@dataclass(frozen=True)
class Load:
    """The load on the worktable, F = F_0 + A sin ωt: F_0 and A [N] per axis (x, y, z), ω
    [rad/s]; the default is no load.

    The frequency is held as ω [rad/s], not f [Hz]: the scenario and study files give ω, the
    session's command and the integrator's sin ωt take it, so everything inside stays SI. Only
    two edges speak Hz, the node's excitation.frequency and the G-code FREQ= word (and
    ballscrew-sim's --excite-freq, named after them), and both directions occur there:
    :meth:`from_hz` takes the node's checked parameter in, :func:`checked_hz` a written one
    with its range (FREQ=, --excite-freq), :attr:`frequency_hz` writes one out (a program sent
    to a live node sets excitation.frequency).
    """

    force: tuple[float, float, float] = param(
        -MAX_FORCE_N, MAX_FORCE_N, default=ZERO3, unit="N", doc="F_0"
    )
    amplitude: tuple[float, float, float] = param(
        -MAX_FORCE_N, MAX_FORCE_N, default=ZERO3, unit="N", doc="A"
    )
    omega: float = param(0.0, MAX_OMEGA, default=0.0, unit="rad/s", doc="ω")

    @classmethod
    def axial(cls, force: float = 0.0, amplitude: float = 0.0, omega: float = 0.0) -> Load:
        """F_z + A_z sin ωt: the load of a study or a G-code program (z only)."""
        return cls((0.0, 0.0, force), (0.0, 0.0, amplitude), omega)

    @classmethod
    def from_hz(
        cls,
        force: tuple[float, float, float],
        amplitude: tuple[float, float, float],
        frequency: float,
    ) -> Load:
        """The load with its frequency given as f [Hz] (ω = 2π f)."""
        return cls(force, amplitude, TWO_PI * frequency)

    @property
    def frequency_hz(self) -> float:
        """f = ω / 2π [Hz]."""
        return self.omega / TWO_PI

    @property
    def harmonic(self) -> bool:
        """True if the load has a harmonic part (A ≠ 0 at ω > 0)."""
        return self.omega > 0.0 and any(self.amplitude)

    def with_axial(self, key: str, value: float) -> Load:
        """The load with the z component of ``force`` or ``amplitude`` [N], or ``omega``
        [rad/s], set to ``value`` (the others kept)."""
        if key == "omega":
            return replace(self, omega=value)
        if key == "force":
            return replace(self, force=(*self.force[:2], value))
        if key == "amplitude":
            return replace(self, amplitude=(*self.amplitude[:2], value))
        raise KeyError(key)


#: the keys that set the feed (one of them)
FEED_KEYS = tuple(f.name for f in dataclasses.fields(OperatingPoint))[1:]
#: the keys of the load: the constant part, then the harmonic part (a scenario's excitation)
LOAD_KEYS = tuple(f.name for f in dataclasses.fields(Load))
EXCITATION_KEYS = LOAD_KEYS[1:]


def checked_feed(
    where: str, key: str, value: Any, lead: float, error: type[ValueError] = ValueError
) -> float:
    """The feed velocity [m/s] of one ``FEED_KEYS`` item, range-checked in its own unit, and,
    for a screw speed, the feed velocity it makes at ``lead`` too."""
    spec = spec_of(OperatingPoint, key)
    number = check_spec(where, value, spec, error)
    v = (
        feed_from_rpm(number, lead)
        if key == "rpm"
        else feed_from_mm_min(number)
        if key == "feed_mm_min"
        else number
    )
    if abs(v) > MAX_FEED_M_S:  # only a screw speed on a long lead gets here
        raise error(
            f"{where} = {number:g} {spec.unit} at geometry.lead = {lead:g} m is a feed "
            f"velocity of {v:g} m/s, out of range [{-MAX_FEED_M_S:g}, "
            f"{MAX_FEED_M_S:g}] m/s"
        )
    return v


def axial_load(
    where: str, key: str, value: Any, error: type[ValueError] = ValueError, parse_text: bool = False
) -> float:
    """An axial ``force``, ``amplitude`` [N] or ``omega`` [rad/s] (a study's numbers, a G-code
    LOAD word), range-checked as one component of a scenario's vector."""
    return check_spec(where, value, spec_of(Load, key), error, parse_text=parse_text)


def checked_hz(
    where: str, value: Any, error: type[ValueError] = ValueError, parse_text: bool = False
) -> float:
    """ω [rad/s] of a frequency f written in Hz (the G-code's FREQ=, --excite-freq), f checked
    against the range of :attr:`Load.omega` in Hz (the message names Hz, the unit written)."""
    hz = check_number(
        where, value, 0.0, MAX_OMEGA / TWO_PI, unit="Hz", parse_text=parse_text, error=error
    )
    return TWO_PI * hz
