# SPDX-License-Identifier: Apache-2.0
"""Session (session.py): the one place where parameters, model, servo and integrator meet.
What every adapter relies on: output rows on the output-period grid, commands taking effect at
the next period, reset to the very same start, refusals that change nothing."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import ParameterError, load_params
from ballscrew_ros.session import POSITION, AxisCommand, Samples, Session

LOAD = AxisCommand(load=Load.axial(5000.0))


@pytest.fixture(scope="module")
def coarse():
    """A coarse step so these tests stay short (the physics is tested elsewhere)."""
    return load_params(overrides={"integrator.dt": 1e-5})


def test_rows_lie_on_the_output_grid(coarse):
    s = Session(coarse, output_period=1e-3, command=LOAD)
    out = s.advance(5)
    assert isinstance(out, Samples) and len(out) == 5
    assert s.steps_per_output == 100
    np.testing.assert_allclose(out.t, 1e-3 * np.arange(1, 6), rtol=0, atol=1e-12)
    assert np.isfinite(out.q).all() and np.isfinite(out.mean_contact_angle).all()


def test_rows_filled_in_place_equal_new_rows(coarse):
    """The node fills one row a period in place (Session.advance(1, out)): the same numbers as
    a new Samples each period; a row count that does not match is refused."""
    from dataclasses import fields

    command = AxisCommand(feed_velocity=0.05, load=Load.axial(5000.0))
    fresh, reused = Session(coarse, command=command), Session(coarse, command=command)
    row = Samples.empty(1)
    for _ in range(30):
        a, b = fresh.advance(1), reused.advance(1, row)
        assert b is row
        for f in fields(Samples):  # bit for bit: one process, the same arithmetic
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), f.name)
    with pytest.raises(ValueError, match="out has 1 rows, not n_outputs = 2"):
        reused.advance(2, row)


def test_output_period_must_be_a_whole_number_of_steps(coarse):
    with pytest.raises(ParameterError, match="whole multiple of integrator.dt"):
        Session(coarse, output_period=1.5e-5)
    with pytest.raises(ParameterError, match="position"):
        Session(coarse, position=1.2)


def test_a_command_takes_effect_at_the_next_period(coarse):
    s = Session(coarse, command=LOAD)
    before = s.advance(3)
    s.set_command(AxisCommand(feed_velocity=0.01, load=Load.axial(5000.0)))
    after = s.advance(3)
    assert np.all(before.feed_velocity == 0.0)
    assert after.feed_velocity[0] > 0.0  # accelerating from the first period after the command
    assert np.all(np.diff(after.nut_position) > 0.0)


def test_reset_gives_the_same_run_again(coarse):
    s = Session(coarse, command=LOAD)
    s.set_command(AxisCommand(feed_velocity=0.02, load=Load.axial(5000.0)))
    first = s.advance(20)
    s.reset()
    assert s.t == 0.0 and s.nut_position == pytest.approx(0.5 * coarse.geometry.screw_length)
    s.set_command(AxisCommand(feed_velocity=0.02, load=Load.axial(5000.0)))
    second = s.advance(20)
    # bit for bit: a reset run in the same process is what replay relies on
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.nut_position, second.nut_position)


def test_a_refused_command_changes_nothing(coarse):
    s = Session(coarse, command=LOAD)
    s.advance(2)
    held = s.command
    with pytest.raises(ValueError, match="not finite"):
        s.set_command(AxisCommand(feed_velocity=float("nan")))
    with pytest.raises(ValueError, match="soft travel limits"):
        s.set_command(AxisCommand(mode=POSITION, position=10.0, load=Load.axial(5000.0)))
    assert s.command is held


def test_the_axial_weight_adds_to_the_commanded_force(coarse):
    weighted = Session(coarse, axial_weight=-569.0).advance(2)
    commanded = Session(coarse, command=AxisCommand(load=Load.axial(-569.0))).advance(2)
    np.testing.assert_allclose(weighted.q, commanded.q, rtol=0, atol=1e-15)
