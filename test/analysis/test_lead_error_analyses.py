# SPDX-License-Identifier: Apache-2.0
"""The linear and static analyses read the lead error where the nut is, as a Session does:
the static fit's rows, the FRF fit's linearisation, the calibration's axial mode and a study's
linear summary (issue 26 item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.analysis.calibrate import axial_mode
from ballscrew_ros.analysis.identify import LinearModel
from ballscrew_ros.analysis.static_fit import synthetic_test
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import from_dict
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.study.tasks import linear_summary

#: 0 up to 0.6 m, then 20 µm more over 0.6–0.8 m (the lead 1e-4 too long there): with the nut
#: at ξ = 0.7 its right section sits 4.8 µm further on than its left and takes more of the
#: preload; round ξ = 0.3 the screw is perfect
RAMP = {
    "imperfections": {
        "lead_error_position": [0.0, 0.6, 0.8, 1.0],
        "lead_error": [0.0, 0.0, 2e-5, 2e-5],
    }
}
FLAT, RAMPED = 0.3, 0.7
#: the axial mode at ξ = 0.7 with the ramp: 5.4 % lower (measured 320.1 against 338.4 Hz)
SHIFT = 0.02


def relative_change(perfect: float, ramped: float) -> float:
    return abs(ramped / perfect - 1.0)


@pytest.mark.parametrize("position, changed", [(FLAT, False), (RAMPED, True)])
def test_the_calibrations_axial_mode(position, changed):
    perfect = axial_mode(from_dict({}), position).frequency_hz
    ramped = axial_mode(from_dict(RAMP), position).frequency_hz
    assert (
        (relative_change(perfect, ramped) > SHIFT)
        if changed
        else ramped == pytest.approx(perfect, rel=1e-9)
    )


@pytest.mark.parametrize("position, changed", [(FLAT, False), (RAMPED, True)])
def test_a_studys_linear_summary(position, changed):
    def omega(tree: dict) -> float:
        session = Session(
            from_dict(tree),
            position=position,
            backend="reference",
            command=AxisCommand(load=Load.axial(1000.0)),
        )
        return linear_summary(session)[0]

    perfect, ramped = omega({}), omega(RAMP)
    assert (
        (relative_change(perfect, ramped) > SHIFT)
        if changed
        else ramped == pytest.approx(perfect, rel=1e-9)
    )


@pytest.mark.parametrize("position, changed", [(FLAT, False), (RAMPED, True)])
def test_the_frf_fits_linear_model(position, changed):
    f = np.linspace(200.0, 500.0, 301)

    def peak(tree: dict) -> float:
        params = from_dict(tree)
        return float(
            f[np.argmax(np.abs(LinearModel(params, position, 0.0).accelerance(params, f)))]
        )

    perfect, ramped = peak({}), peak(RAMP)
    assert (relative_change(perfect, ramped) > SHIFT) if changed else ramped == perfect


@pytest.mark.parametrize("position, changed", [(FLAT, False), (RAMPED, True)])
def test_the_static_fits_rows(position, changed):
    """The compliance between 1 and 3 kN of the static fit's model rows."""
    force = np.array([1000.0, 3000.0])

    def compliance(tree: dict) -> float:
        z = synthetic_test(from_dict(tree), force, position).z
        return float(z[1] - z[0])

    perfect, ramped = compliance({}), compliance(RAMP)
    assert (
        (relative_change(perfect, ramped) > SHIFT)
        if changed
        else ramped == pytest.approx(perfect, rel=1e-9)
    )
