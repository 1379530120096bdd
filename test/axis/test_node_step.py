# SPDX-License-Identifier: Apache-2.0
"""The live axis' Newmark step (config/feed_axis.yaml model.integrator: dt 5e-5 s with the
Newton factor kept 20 steps, chosen so the node keeps up with the wall clock) against dt = 1e-5 s
with the exact tangent: what a user sees on the node's outputs must not depend on that choice.
In-process (no ROS), the node's own model and cascade, fast backend."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from ballscrew_ros.axis.session_factory import axis_session
from ballscrew_ros.axis.settings import structure
from ballscrew_ros.motion.trajectory import TrajectoryPoint
from ballscrew_ros.node_settings import node_defaults, node_model_overrides
from ballscrew_ros.params import load_params
from ballscrew_ros.session import TRAJECTORY, AxisCommand, Samples

#: a 100 mm positions-only move in 1 s (6 m/min) from ξ = 0.3, then 0.5 s of settling
MOVE, DURATION, PERIODS = 0.1, 1.0, 1500


def node_run(**integrator) -> Samples:
    values = {**node_defaults(), "backend": "fast", "start_position": 0.3}
    overrides = {**node_model_overrides(), **{f"integrator.{k}": v for k, v in integrator.items()}}
    s = axis_session(structure(values), load_params(overrides=overrides), values)
    s.set_command(
        AxisCommand(
            mode=TRAJECTORY,
            trajectory_start=s.t,
            trajectory=(TrajectoryPoint(DURATION, s.joint_position + MOVE),),
        )
    )
    return s.advance(PERIODS)


@pytest.mark.slow
def test_the_node_step_gives_the_outputs_of_a_five_times_finer_one():
    shipped = node_model_overrides()
    assert shipped["integrator.dt"] == pytest.approx(5e-5, rel=1e-12)
    assert shipped["drive.model"] == "servo"
    live, fine = node_run(), node_run(dt=1e-5, tangent_refresh=0)
    assert len(live) == len(fine) == PERIODS
    # following error (peak v/K_v = 3.3 mm here): the two agree to 0.5 µm
    fe_live, fe_fine = live.following_error(), fine.following_error()
    assert np.max(np.abs(fe_fine)) > 1e-3
    assert np.max(np.abs(fe_live - fe_fine)) < 5e-7
    # motor torque: within 5 % of its RMS, everywhere
    rms = float(np.sqrt(np.mean(fine.motor_torque**2)))
    assert rms > 0.1 and np.max(np.abs(live.motor_torque - fine.motor_torque)) < 0.05 * rms
    # the accelerometer (1 kHz): the power below 450 Hz of the table's axial and lateral
    # acceleration within 5 %, and the signals themselves alike (correlation ≥ 0.98)
    for dof in (0, 2):
        f, p_live = welch(live.a[:, dof], fs=1000.0, nperseg=256)
        _, p_fine = welch(fine.a[:, dof], fs=1000.0, nperseg=256)
        band = f < 450.0
        assert p_live[band].sum() == pytest.approx(p_fine[band].sum(), rel=0.05)
        assert np.corrcoef(live.a[:, dof], fine.a[:, dof])[0, 1] > 0.98
