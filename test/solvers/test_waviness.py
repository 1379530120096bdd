# SPDX-License-Identifier: Apache-2.0
"""Issue 26 item 2, raceway waviness of the screw and nut grooves: the parameters' checks, the
fast path equal to the reference, and the lines a wavy groove puts into the table's motion
(docs/model.md "Waviness").

The lines follow from the model's symmetry, as Wardle's for a thrust-loaded bearing: the balls
are alike and evenly spaced, so the contact force repeats whenever the ball train has moved one
spacing (the nut-passage frequency f_bp) and, on the screw, whenever the screw has turned 1/k.
A nut groove of order k therefore adds only harmonics of f_bp, strongest for k near a
multiple of the Z_t = 2π/Δφ balls per turn (the balls then meet the lobes in step); a screw
groove of order k adds |k f_s − p f_bp|, strongest at p = round(k / Z_t) (= k (f_s − f_c)
where k = p Z_t, Wardle's inner-ring line)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from backend_support import advance_both, assert_contact_agrees

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.frequencies import characteristic_frequencies
from ballscrew_ros.params import ParameterError, from_dict
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers import fast as fast_kernels
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import BlockLoad

DT = 1e-5
FEED = 0.16  # 600 rpm of the 16 mm lead: f_s = 10 Hz
#: both grooves wavy, two screw orders with phases (the nut's phases left at 0)
WAVY = {
    "screw_waviness_order": [3, 40],
    "screw_waviness_amplitude": [5e-7, 2e-7],
    "screw_waviness_phase": [0.3, 1.0],
    "nut_waviness_order": [7, 19],
    "nut_waviness_amplitude": [3e-7, 1e-7],
}

#: a state with every DOF displaced (a few µm and µrad)
Q = np.array([1e-7, -2e-7, 3e-7, 0.0, 1e-7, -1e-7, 2e-6, -1e-6])


@pytest.mark.parametrize(
    "group, message",
    [
        ({"screw_waviness_order": [3]}, "give both lists"),
        ({"nut_waviness_amplitude": [1e-7]}, "give both lists"),
        ({"screw_waviness_order": [3, 4], "screw_waviness_amplitude": [1e-7]}, "one amplitude"),
        (
            {
                "nut_waviness_order": [3],
                "nut_waviness_amplitude": [1e-7],
                "nut_waviness_phase": [0.0, 1.0],
            },
            "one phase",
        ),
        ({"screw_waviness_phase": [0.5]}, "the phases of no orders"),
        ({"nut_waviness_order": [2.5], "nut_waviness_amplitude": [1e-7]}, "whole numbers"),
        (
            {"screw_waviness_order": [0], "screw_waviness_amplitude": [1e-7]},
            r"screw_waviness_order\[0\] = 0",
        ),
        (
            {"screw_waviness_order": [3], "screw_waviness_amplitude": [1e-3]},
            r"screw_waviness_amplitude\[0\] = 0.001 m",
        ),
    ],
    ids=[
        "order_only",
        "amplitude_only",
        "lengths",
        "phase_length",
        "phase_only",
        "fraction",
        "order_zero",
        "huge",
    ],
)
def test_bad_waviness_is_named(group, message):
    with pytest.raises(ParameterError, match=message):
        from_dict({"imperfections": group})


def test_zero_amplitudes_are_the_perfect_screw():
    """Orders with zero amplitudes switch nothing on: the same tables' flags and forces."""
    model = build_model(
        from_dict(
            {
                "imperfections": {
                    "screw_waviness_order": [5],
                    "screw_waviness_amplitude": [0.0],
                    "nut_waviness_order": [5],
                    "nut_waviness_amplitude": [0.0],
                }
            }
        )
    )
    perfect = build_model(from_dict({}))
    assert model.imperfections.wavy == (False, False)
    q = Q
    for phase in (0.0, 0.3, 1.1):
        a = contact_state(model, ball_frames(model, phase, 0.0, 0.4), q).force
        b = contact_state(perfect, ball_frames(perfect, phase, 0.0, 0.4), q).force
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {"ball_diameter_sigma": 1e-7, "lead_error_position": [0.0, 1.0], "lead_error": [0.0, 2e-5]},
    ],
    ids=["waviness_alone", "with_scatter_and_lead_error"],
)
def test_fast_contact_equals_reference_along_the_screw(extra):
    """F_c and K_t of the compiled kernels against contact.contact_state at nut positions
    over the screw and ball phases over many spacings."""
    model = build_model(from_dict({"imperfections": {**WAVY, **extra}}))
    fast = FastBackend(model)
    for k, nut in enumerate(np.linspace(-0.05, 1.05, 45)):
        phase = 0.37 * k * model.spacing
        assert_contact_agrees(model, fast, Q, phase, nut=nut)


@pytest.mark.parametrize("turns, slots", [(2.15, 45), (2.2, 46), (2.25, 47), (2.5, 52)])
def test_fast_waviness_takes_every_slot_of_any_section(turns, slots):
    """The fast path's cosine recurrence runs over every slot of a section: in a section of
    45, 46, 47 and 52 slots its Δd row equals the reference's on every slot (return slots too,
    whose force is 0 and so would not show a slot left out)."""
    model = build_model(from_dict({"geometry": {"loaded_turns": turns}, "imperfections": WAVY}))
    assert model.n_slots == slots
    fast = FastBackend(model)
    for k in range(12):
        phase, nut = 0.29 * k * model.spacing, 0.3 + 0.01 * k
        fast.contact_force(Q, phase, False, 0.0, nut)
        reference = ball_frames(model, phase, 0.0, nut).deviation
        np.testing.assert_allclose(
            fast._frames[fast_kernels._FR_DD],
            reference,
            rtol=0.0,
            atol=1e-9 * np.abs(reference).max(),
        )


def session(imperfections: dict | None, backend: str = "fast") -> Session:
    tree: dict = {"integrator": {"dt": DT}}
    if imperfections is not None:
        tree["imperfections"] = imperfections
    return Session(
        from_dict(tree),
        position=0.3,
        output_period=1e-4,
        backend=backend,
        command=AxisCommand(feed_velocity=FEED),
    )


def test_fast_equals_reference_with_wavy_grooves():
    """Kinematic mode at 600 rpm, 1000 steps, both grooves wavy."""
    s = session(WAVY, backend="reference")
    load = BlockLoad(
        force=np.array([0.0, 0.0, 3000.0]), amplitude=np.zeros(3), omega=0.0, feed_acceleration=0.0
    )
    advance_both(s, [load] * 20, 50, DT, every_block=True)


def line(imperfections: dict, perfect: np.ndarray) -> tuple[float, float]:
    """(frequency [Hz], amplitude) of the strongest line above 20 Hz that the imperfections add
    to z_w over 0.1–0.5 s (the same run of the perfect screw subtracted: the start transient
    and the ball passage's own lines cancel); Hann window, 8× zero padding (0.3 Hz bins)."""
    z = session(imperfections).advance(5000).q[1000:, 2] - perfect
    z = z - z.mean()
    spectrum = np.abs(np.fft.rfft(z * np.hanning(z.size), 8 * z.size))
    hz = np.fft.rfftfreq(8 * z.size, 1e-4)
    above = hz > 20.0
    i = int(np.argmax(spectrum[above]))
    return float(hz[above][i]), float(spectrum[above][i])


@pytest.fixture(scope="module")
def perfect_z() -> np.ndarray:
    return session(None).advance(5000).q[1000:, 2]


@pytest.fixture(scope="module")
def lines():
    model = build_model(from_dict({}))
    return characteristic_frequencies(model, FEED), 2.0 * math.pi / model.spacing


@pytest.mark.slow
@pytest.mark.parametrize("order", [12, 19, 30])
def test_screw_groove_lobes_show_at_k_fs_less_ball_passages(order, perfect_z, lines):
    """The strongest added line within 1 % of |k f_s − p f_bp|, p = round(k/Z_t) (38.5,
    108.5 and 137 Hz for Z_t = 18.53 balls per turn; measured 38.4, 108.4, 136.9)."""
    f, per_turn = lines
    hz, _ = line({"screw_waviness_order": [order], "screw_waviness_amplitude": [2e-7]}, perfect_z)
    expected = abs(order * f.screw_hz - round(order / per_turn) * f.nut_passage_hz)
    assert hz == pytest.approx(expected, rel=0.01)


@pytest.mark.slow
def test_nut_groove_lobes_show_at_ball_passage_harmonics(perfect_z, lines):
    """Orders 12 and 30 put their strongest line on a harmonic of f_bp (81.5, 163 Hz), not
    at k f_c (53, 132 Hz); order 19, next to Z_t = 18.53, meets the balls in step: its f_bp
    line is over 10× that of order 12 (20× measured), and it doubles with the amplitude."""
    f, _ = lines
    found = {}
    for order, amplitude in ((12, 2e-7), (30, 2e-7), (19, 2e-7), (19, 4e-7)):
        found[order, amplitude] = line(
            {"nut_waviness_order": [order], "nut_waviness_amplitude": [amplitude]}, perfect_z
        )
    for (order, _), (hz, _) in found.items():
        harmonic = max(1, round(hz / f.nut_passage_hz))
        assert hz == pytest.approx(harmonic * f.nut_passage_hz, rel=0.01), order
        if order != 19:  # (19 f_c = 83.6 Hz is next to f_bp itself)
            assert abs(hz - order * f.train_hz) > 0.1 * hz, order
    assert found[19, 2e-7][1] > 10.0 * found[12, 2e-7][1]
    assert found[19, 4e-7][1] == pytest.approx(2.0 * found[19, 2e-7][1], rel=0.05)
