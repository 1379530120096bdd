# SPDX-License-Identifier: Apache-2.0
"""A measured motor torque (or current) against the twin's servo drive (issue 20 item 4): both
on the twin's time base, the whole run's figures and the mean torque per constant-feed segment,
which is what the drive's friction (drive.friction_*) sets at a steady feed: T = T_c + c_v ω +
T_p + the load's share, so the segment means against the feed are what a friction fit reads.

SI: torque [N m]; a measured current [A] becomes a torque through drive.torque_constant K_t
(T = K_t I, the relation the node's servo/state uses the other way round)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_ros.analysis.loaders import Signal
from ballscrew_ros.analysis.motion import Segment
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.params import ModelParams
from ballscrew_ros.units import feed_to_mm_min


@dataclass(frozen=True)
class MotorComparison:
    """The measured and the simulated motor torque on the twin's time base t [s], [N m]."""

    name: str                  # the measured channel
    source_units: str          # N m or A
    measured: np.ndarray
    simulated: np.ndarray
    segments: list[tuple[Segment, float, float]]   # (segment, measured, simulated mean)


def check_servo(params: ModelParams) -> None:
    """A motor channel needs the servo drive: the kinematic axis has no motor torque."""
    if params.drive.model != "servo":
        raise AnalysisError("a measured motor torque or current (--torque-col/--torque-topic) "
                            "is compared with the servo drive's: give --set drive.model=servo")


def compare_motor(motor: Signal, params: ModelParams, t: np.ndarray, simulated: np.ndarray,
                  segments: list[Segment]) -> MotorComparison:
    """``motor`` (torque or current) on the time base ``t`` by linear interpolation, as torque,
    beside the ``simulated`` motor torque; the means over each segment."""
    scale = params.drive.torque_constant if motor.source_units == "A" else 1.0   # T = K_t I
    times = motor.start_time + np.arange(motor.values.size) / motor.rate
    measured = scale * np.interp(t, times, motor.values)
    means = []
    for seg in segments:
        rows = (t >= seg.t_start) & (t <= seg.t_end)
        if rows.any():
            means.append((seg, float(measured[rows].mean()), float(simulated[rows].mean())))
    return MotorComparison(name=motor.name, source_units=motor.source_units, measured=measured,
                           simulated=np.asarray(simulated, float), segments=means)


def motor_entry(c: MotorComparison) -> dict[str, Any]:
    """twin.json's motor_torque block [N m]."""
    diff = c.simulated - c.measured
    both_vary = np.std(c.measured) > 0 and np.std(c.simulated) > 0
    return {
        "channel": c.name, "source_units": c.source_units, "units": "N m",
        "measured_mean": float(c.measured.mean()), "simulated_mean": float(c.simulated.mean()),
        "measured_rms": float(np.sqrt(np.mean(c.measured ** 2))),
        "simulated_rms": float(np.sqrt(np.mean(c.simulated ** 2))),
        "rms_difference": float(np.sqrt(np.mean(diff ** 2))),
        "correlation": (float(np.corrcoef(c.measured, c.simulated)[0, 1]) if both_vary
                        else None),
        "segments": [{"t_start": seg.t_start, "t_end": seg.t_end,
                      "feed_mm_min": feed_to_mm_min(seg.feed_velocity),
                      "measured_mean": m, "simulated_mean": s,
                      "difference": s - m}
                     for seg, m, s in c.segments],
    }
