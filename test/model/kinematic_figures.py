# SPDX-License-Identifier: Apache-2.0
"""The kinematic-mode figures that test_kinematic_baseline.py holds against the values main
computed before the drive model existed (data/kinematic_baseline.json, written by running this
module as a script at that commit: ``python test/model/kinematic_figures.py``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.dynamics import axis_matrices, damping_coefficients, external_force
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import POSITION, AxisCommand, Session
from ballscrew_ros.solvers.static import static_equilibrium

BASELINE = Path(__file__).resolve().parent / "data" / "kinematic_baseline.json"


def figures() -> dict[str, list[float]]:
    """Static q at ξ = 0.25/0.5/0.75 under 5 kN; 30 ms of dynamics (600 rpm, 5 kN + 5 kN
    sin 100t) with both backends; a 40 ms ruckig position move (fast backend)."""
    out: dict[str, list[float]] = {}
    params = load_params(overrides={"integrator.dt": 1e-5})
    model = build_model(params)
    for xi in (0.25, 0.5, 0.75):
        m = axis_matrices(model, xi, damping_coefficients(model, xi))
        f_e = external_force(
            np.array([0.0, 0.0, 5000.0]), np.zeros(3), 0.0, 0.0, params.geometry.table_mass
        )
        out[f"static_{xi}"] = [float(x) for x in static_equilibrium(model, m, f_e).q]
    for backend in ("reference", "fast"):
        s = Session(
            params,
            backend=backend,
            command=AxisCommand(feed_velocity=0.16, load=Load.axial(5000.0, 5000.0, 100.0)),
        )
        run = s.advance(30)
        out[f"dynamic_{backend}_z_w"] = [float(x) for x in run.q[:, 2]]
        out[f"dynamic_{backend}_final"] = [
            float(x)
            for x in (*s.state.q, *s.state.v, *s.state.a, s.state.travel, s.state.ball_phase)
        ]
    s = Session(params, backend="fast")
    s.set_command(AxisCommand(mode=POSITION, position=0.505))
    run = s.advance(40)
    out["move_setpoint"] = [float(x) for x in run.setpoint]
    out["move_joint"] = [float(x) for x in run.nut_position + run.q[:, 2]]
    out["move_z_w"] = [float(x) for x in run.q[:, 2]]
    return out


if __name__ == "__main__":
    BASELINE.write_text(json.dumps(figures(), indent=1) + "\n")
    sys.exit(0)
