# SPDX-License-Identifier: Apache-2.0
"""What the node reports in /diagnostics: counters and a window of tick intervals, kept by the
simulation thread and summarised once per diagnostics period. Pure; no ROS."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ballscrew_ros.model.build import Model, preload_summary
from ballscrew_ros.session import Samples

OK, WARN, ERROR = 0, 1, 2
#: bits of Samples.limited (servo.py via session.py)
LIMIT_BITS = {"speed": 0, "travel": 1, "timeout": 2}
#: stamps behind ROS time [s] that are no WARN whatever max_lag says (pacing jitter; the stamps
#: are to stay within 2 ms of the node clock while the model keeps real time)
STAMP_LAG_TOLERANCE = 2e-3
#: stamps this many max_lag behind ROS time, and at least STAMP_LAG_ERROR_MIN, are an ERROR
STAMP_LAG_ERROR_FACTOR = 10.0
STAMP_LAG_ERROR_MIN = 1.0  # s


@dataclass
class AxisReport:
    """Totals since start and the current window (wall clock)."""

    step_overruns: int = 0
    rejected_messages: int = 0
    last_rejection: str = ""
    contact_loss_periods: int = 0
    limit_hits: dict[str, int] = field(default_factory=lambda: dict.fromkeys(LIMIT_BITS, 0))
    limited_now: set[str] = field(default_factory=set)
    dropped_commands: int = 0  # hand-over overflow (MAX_PENDING in one period)
    lost_commands: int = 0  # gaps in the publishers' sequence numbers (subscription queue)
    publish_failures: int = 0  # output messages the middleware refused (dropped)
    torque_saturated_periods: int = 0  # output periods ending at drive.torque_limit (servo)
    #: drive.torque_limit T_max [N m] in servo mode (the WARN names it); None: kinematic
    torque_limit: float | None = None
    model_error: str = ""
    _ticks: list[float] = field(default_factory=list)
    _window_rejected: int = 0
    _failures_before: int = 0  # publish_failures when the window began
    _window_model: float = 0.0
    _window_wall: float = 0.0
    _window_periods: int = 0  # output periods sampled in the window
    _window_saturated: int = 0  # of them at the torque limit

    def tick(self, interval: float, model_advance: float) -> None:
        """One output period done, ``interval`` s of wall time after the previous one."""
        self._ticks.append(interval)
        self._window_wall += interval
        self._window_model += model_advance

    def reject(self, reason: str) -> None:
        self.rejected_messages += 1
        self._window_rejected += 1
        self.last_rejection = reason

    def sample(self, s: Samples, i: int) -> list[str]:
        """Count limit hits and contact loss; the limits newly hit (for a warning)."""
        if 0.0 in s.loaded_balls[i].tolist():  # as Python floats: per period, cheaper
            self.contact_loss_periods += 1
        self._window_periods += 1
        if s.torque_saturated[i]:
            self.torque_saturated_periods += 1
            self._window_saturated += 1
        bits = int(s.limited[i])
        if not bits and not self.limited_now:  # the usual period: nothing limited
            return []
        now = {name for name, b in LIMIT_BITS.items() if bits >> b & 1}
        new = sorted(now - self.limited_now)
        for name in new:
            self.limit_hits[name] += 1
        self.limited_now = now
        return new

    def summary(
        self,
        s: Samples | None,
        speed_factor: float,
        extra: dict[str, str],
        warnings: Sequence[str] = (),
        errors: Sequence[str] = (),
    ) -> tuple[int, str, dict[str, str]]:
        """Level, message and key/values for the window that ends now; starts a new window.
        ``warnings``/``errors``: further problems of the caller (a failed recording, stamps far
        behind ROS time, ...), each a WARN/an ERROR."""
        ticks = np.array(self._ticks) * 1e3
        rtf = self._window_model / self._window_wall if self._window_wall > 0 else 0.0
        values = {
            "rtf": f"{rtf:.4f}",
            "speed_factor": f"{speed_factor:g}",
            "step_overruns": str(self.step_overruns),
            "tick_interval_p50_ms": f"{np.percentile(ticks, 50):.4f}" if ticks.size else "nan",
            "tick_interval_p99_ms": f"{np.percentile(ticks, 99):.4f}" if ticks.size else "nan",
            "tick_interval_max_ms": f"{ticks.max():.4f}" if ticks.size else "nan",
            "ticks_in_window": str(ticks.size),
            "rejected_messages": str(self.rejected_messages),
            "last_rejection": self.last_rejection,
            "dropped_commands": str(self.dropped_commands),
            "lost_commands": str(self.lost_commands),
            "publish_failures": str(self.publish_failures),
            "contact_loss_periods": str(self.contact_loss_periods),
            **{f"limit_hits_{k}": str(v) for k, v in self.limit_hits.items()},
            "limited_now": ",".join(sorted(self.limited_now)) or "none",
        }
        if s is not None and len(s):
            lb = s.loaded_balls[-1]
            values.update(
                {
                    "model_time_s": f"{s.t[-1]:.6f}",
                    "nut_position_m": f"{s.nut_position[-1]:.6f}",
                    "feed_velocity_m_s": f"{s.feed_velocity[-1]:.6f}",
                    "loaded_balls_left": str(int(lb[0])),
                    "loaded_balls_right": str(int(lb[1])),
                    "axial_load_left_N": f"{s.axial_load[-1, 0]:.3f}",
                    "axial_load_right_N": f"{s.axial_load[-1, 1]:.3f}",
                    "contact_loss": ",".join(n for n, b in zip(("left", "right"), lb) if b == 0)
                    or "none",
                }
            )
        saturated = (
            100.0 * self._window_saturated / self._window_periods if self._window_periods else 0.0
        )
        if self.torque_limit is not None:
            values["torque_saturated_window_pct"] = f"{saturated:.1f}"
        values.update(extra)
        problems = []
        if self.model_error:
            level, problems = ERROR, [f"model stopped: {self.model_error}"]
        else:
            level = OK
            if self.limited_now:
                problems.append("limited: " + ",".join(sorted(self.limited_now)))
            if self._window_saturated:
                # a CNC drive warns while it runs at its torque limit: the axis cannot follow
                # its set-points then (the following error grows, a load may back-drive it)
                problems.append(
                    f"torque limit reached in {saturated:.1f} % of the last window: "
                    f"T_max = {self.torque_limit:g} N·m"
                )
            if self._window_rejected:
                problems.append(f"{self._window_rejected} command(s) rejected")
            if self.publish_failures > self._failures_before:
                problems.append(
                    f"{self.publish_failures - self._failures_before} output "
                    "message(s) not published (the middleware refused them)"
                )
            if speed_factor > 0 and ticks.size and rtf < 0.9 * speed_factor:
                problems.append(f"behind real time (RTF {rtf:.3g} < speed_factor {speed_factor:g})")
            problems += warnings
            if problems:
                level = WARN
            if errors:
                level, problems = ERROR, [*errors, *problems]
        self._ticks, self._window_rejected = [], 0
        self._window_periods = self._window_saturated = 0
        self._failures_before = self.publish_failures
        self._window_model = self._window_wall = 0.0
        return level, "; ".join(problems) or "running", values


#: the words of the stamp-lag problem (its readers tell it apart from other problems by them)
LATE_STAMPS = "behind ROS time"


def stamp_lag_problem(
    lag: float, max_lag: float, speed_factor: float = 1.0
) -> tuple[int, str] | None:
    """WARN or ERROR and why, when the stamps lag ROS time by ``lag`` s (ROS now − latest
    stamp): WARN past max_lag (the pacing has stopped catching up), ERROR past
    STAMP_LAG_ERROR_FACTOR × max_lag (at least STAMP_LAG_ERROR_MIN); None within max_lag, and
    at any ``speed_factor`` but 1: there the stamps leave ROS time by request (slow motion, as
    fast as it goes), and whether the model keeps that pace is the RTF's problem to say."""
    if speed_factor != 1.0 or lag <= max(max_lag, STAMP_LAG_TOLERANCE):
        return None
    error = lag > max(STAMP_LAG_ERROR_FACTOR * max_lag, STAMP_LAG_ERROR_MIN)
    return (
        ERROR if error else WARN,
        f"stamps {lag:.3f} s {LATE_STAMPS} (the model has run slower than real time; "
        f"max_lag {max_lag:g} s): data of this axis is late against other nodes' data",
    )


def preload_values(model: Model) -> dict[str, str]:
    """/diagnostics key/values of the preload in both forms (the given one and the one that
    follows from it with the scaled Hertz constant): F_p [N], δ0 [µm]."""
    p = preload_summary(model)
    return {
        "preload_given": p["given"],
        "preload_axial_N": f"{p['axial_preload_n']:.3f}",
        "preload_interference_um": f"{p['interference_um']:.6f}",
        "contact_stiffness_scale": f"{p['stiffness_scale']:g}",
        "preload_fraction_at_start": f"{p['fraction_at_start']:.6f}",
    }
