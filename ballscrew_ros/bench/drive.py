# SPDX-License-Identifier: Apache-2.0
"""The drive benchmark (issue 20): in drive.model = servo, the steady following error of a
constant-feed move for K_v = 10/30/60 1/s at 200–5000 mm/min, with feedforward 0 and with
velocity feedforward 1, against the v/K_v law, and the motor torque it takes. Offline (no ROS);
``ballscrew-bench drive`` or ``python -m ballscrew_ros.bench.drive``: a table, then one JSON
line. Each move is a positions-only trajectory at the feed from rest, 1 s, Newmark step
5e-5 s (the drive's dynamics are below 1 kHz); the error is the mean over its last 0.1 s.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.motion.trajectory import TrajectoryPoint
from ballscrew_ros.node_settings import default_cascade
from ballscrew_ros.params import load_params
from ballscrew_ros.session import TRAJECTORY, AxisCommand, Session
from ballscrew_ros.units import feed_from_mm_min

KVS = (10.0, 30.0, 60.0)
FEEDS_MM_MIN = (200.0, 1000.0, 5000.0)
DT = 5e-5
MOVE_S = 1.0


def following_error(
    kv: float, feed_mm_min: float, velocity_feedforward: float
) -> tuple[float, float]:
    """(steady following error [m], mean motor torque [N m]) of one constant-feed move."""
    params = load_params(overrides={"integrator.dt": DT, "drive.model": "servo"})
    cascade = default_cascade({"servo.kv": kv, "servo.velocity_feedforward": velocity_feedforward})
    session = Session(params, backend="fast", cascade=cascade)
    v = feed_from_mm_min(feed_mm_min)
    end = session.joint_position + 2.0 * v
    session.set_command(
        AxisCommand(
            mode=TRAJECTORY, trajectory=(TrajectoryPoint(2.0, end),), trajectory_start=session.t
        )
    )
    out = session.advance(round(MOVE_S / session.output_period))
    tail = slice(-round(0.1 / session.output_period), None)
    return float(out.following_error()[tail].mean()), float(out.motor_torque[tail].mean())


def run_benchmark(log: Callable[[str], None] = print) -> dict[str, float]:
    figures: dict[str, float] = {}
    for kv in KVS:
        for feed in FEEDS_MM_MIN:
            law = feed_from_mm_min(feed) / kv
            for vff in (0.0, 1.0):
                error, torque = following_error(kv, feed, vff)
                key = f"kv{kv:g}_F{feed:g}_vff{vff:g}"
                figures[f"fe_um_{key}"] = error * 1e6
                figures[f"fe_over_law_{key}"] = error / law
                figures[f"torque_nm_{key}"] = torque
                log(
                    f"Kv {kv:g} 1/s, F{feed:g} mm/min, velocity feedforward {vff:g}: "
                    f"following error {error * 1e6:.3f} µm (v/Kv {law * 1e6:.3f} µm, ratio "
                    f"{error / law:.4f}), torque {torque:.3f} N·m"
                )
    return figures


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    parser = argparse.ArgumentParser(
        prog="ballscrew-bench drive", description=__doc__.split("\n\n")[0].replace("\n", " ")
    )
    parser.parse_args(argv)
    figures = run_benchmark(log=lambda line: print(line, file=sys.stderr))
    width = max(len(k) for k in figures)
    print("\n".join(f"{k:<{width}}  {v:.6g}" for k, v in figures.items()))
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
