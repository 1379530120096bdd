# SPDX-License-Identifier: Apache-2.0
"""Issue 26 items 1 and 5 in the model: the imperfections group's parameters, each ball's Δd
carried through recirculation and entering δ as the interference does, and the preload that
falls with the nut's travel (docs/model.md "Imperfections")."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.imperfections import interference_scale, preload_fraction
from ballscrew_ros.params import ParameterError, from_dict, load_params, to_dict


def model_with(**imperfections):
    return build_model(from_dict({"imperfections": imperfections}))


def test_defaults_are_the_perfect_screw():
    model = build_model(load_params())
    tables = model.imperfections
    assert not tables.scatter
    assert tables.balls_per_circuit == model.n_slots
    assert interference_scale(tables.wear, 0.0) == 1.0
    assert interference_scale(tables.wear, 1e6) == 1.0


@pytest.mark.parametrize(
    "group, message",
    [
        ({"ball_diameter_deviation": [1e-6] * 60, "ball_diameter_sigma": 1e-7}, "not both"),
        ({"ball_diameter_deviation": [1e-6] * 10}, "shorter than the 52 ball slots"),
        ({"ball_diameter_sigma": 1e-7, "balls_per_circuit": 20}, "imperfections.balls_per_circuit"),
        ({"ball_diameter_deviation": [1e-3] * 60}, r"ball_diameter_deviation\[0\] = 0.001 m"),
        ({"ball_diameter_deviation": []}, "expected a list of numbers"),
        ({"ball_diameter_deviation": "1e-6"}, "expected a list of numbers"),
        ({"preload_schedule_km": [0.0, 1.0]}, "give both lists"),
        ({"preload_schedule_km": [0.0, 1.0], "preload_schedule_fraction": [1.0]}, "one fraction"),
        (
            {"preload_schedule_km": [1.0, 0.5], "preload_schedule_fraction": [1.0, 0.9]},
            "must increase",
        ),
        (
            {"preload_schedule_km": [0.0, 1.0], "preload_schedule_fraction": [1.0, 1.2]},
            r"preload_schedule_fraction\[1\] = 1.2",
        ),
        (
            {
                "preload_schedule_km": [0.0, 1.0],
                "preload_schedule_fraction": [1.0, 0.9],
                "preload_loss_per_km": 0.1,
            },
            "not both",
        ),
    ],
    ids=[
        "both_scatter_forms",
        "short_list",
        "short_circuit",
        "huge",
        "empty",
        "text",
        "schedule_half",
        "schedule_lengths",
        "schedule_order",
        "fraction_range",
        "both_loss_forms",
    ],
)
def test_bad_imperfections_are_named(group, message):
    with pytest.raises(ParameterError, match=message):
        model_with(**group)


def test_lists_round_trip_through_the_tree():
    params = from_dict(
        {"imperfections": {"preload_schedule_km": [0, 2.5], "preload_schedule_fraction": [1, 0.8]}}
    )
    tree = to_dict(params)
    assert tree["imperfections"]["preload_schedule_km"] == [0.0, 2.5]  # a list, for YAML
    assert from_dict(tree) == params


def test_each_ball_keeps_its_deviation_through_recirculation():
    """Slot i at θ holds the ball slot i + 1 holds one spacing later; after N_c spacings the
    train has gone round the circuit and every slot holds its ball again."""
    n_c = 60
    deviation = np.linspace(-1e-6, 1e-6, n_c)
    model = model_with(ball_diameter_deviation=deviation.tolist())
    dphi, n = model.spacing, model.n_slots
    for theta in (0.01, 0.25 * dphi + 7 * dphi, -3.3 * dphi):
        now = ball_frames(model, theta).deviation[:n]
        later = ball_frames(model, theta + dphi).deviation[:n]
        np.testing.assert_array_equal(later[1:], now[:-1])
        np.testing.assert_array_equal(
            ball_frames(model, theta + n_c * dphi).deviation, ball_frames(model, theta).deviation
        )
        # every slot holds a different ball of the circuit
        assert len(set(now)) == n
    # at t = 0 ball k of the list sits in slot i = k (ball 0 at the inlet ψ = 0), the slots
    # before the inlet hold the circuit's last balls
    at_start = ball_frames(model, 0.5 * dphi).deviation[:n]
    i = model.ball_index.astype(int)
    np.testing.assert_array_equal(at_start, deviation[i % n_c])
    assert at_start[i == 0][0] == deviation[0] and at_start[0] == deviation[i[0]]


def test_sigma_draw_is_seeded_and_per_section():
    a = model_with(ball_diameter_sigma=1.3e-7, seed=3).imperfections.deviation
    b = model_with(ball_diameter_sigma=1.3e-7, seed=3).imperfections.deviation
    c = model_with(ball_diameter_sigma=1.3e-7, seed=4).imperfections.deviation
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert not np.array_equal(a[0], a[1])  # each section its own circuit
    assert a.std() == pytest.approx(1.3e-7, rel=0.25)  # 104 draws


def test_oversized_balls_are_a_larger_interference():
    """Δd enters δ as the interference does (δ = A − A0 + Δd, δ0 in d0): every ball Δd larger
    loads exactly like the perfect screw with δ0 + Δd at q = 0. Away from q = 0 the two differ
    to second order in the displacement (the interference moves the groove centres apart, an
    oversized ball does not: |R e0 + D| − R differs in D⊥²/2R), below 1e-5 of the loads and
    1e-4 of the tangent (its Q/A term) here."""
    grow = 0.4e-6
    perfect = build_model(load_params())
    big = model_with(ball_diameter_deviation=[grow] * perfect.n_slots)
    same = build_model(load_params(overrides={"preload.interference": perfect.delta0 + grow}))
    q = np.array([1e-7, -2e-7, 3e-7, 0.0, 1e-7, -1e-7, 2e-6, -1e-6])
    for phase in (0.0, 0.13):
        a0 = contact_state(big, ball_frames(big, phase), np.zeros(8), False)
        b0 = contact_state(same, ball_frames(same, phase), np.zeros(8), False)
        np.testing.assert_allclose(a0.load, b0.load, rtol=1e-12, atol=0.0)
        a = contact_state(big, ball_frames(big, phase), q)
        b = contact_state(same, ball_frames(same, phase), q)
        np.testing.assert_allclose(a.load, b.load, rtol=1e-5, atol=1e-9 * b.load.max())
        np.testing.assert_allclose(
            a.tangent, b.tangent, rtol=1e-4, atol=1e-6 * np.abs(b.tangent).max()
        )
        assert a.load.sum() > contact_state(perfect, ball_frames(perfect, phase), q).load.sum()


def test_one_small_ball_carries_less():
    perfect = build_model(load_params())
    deviation = np.zeros(perfect.n_slots)
    deviation[10] = -1e-6  # ball 10: in slot i = 10 at t = 0
    model = model_with(ball_diameter_deviation=deviation.tolist())
    frames = ball_frames(model, 0.0)
    loads = contact_state(model, frames, np.zeros(8)).load
    ref = contact_state(perfect, ball_frames(perfect, 0.0), np.zeros(8)).load
    changed = np.flatnonzero(loads != ref)
    slot = int(np.flatnonzero(perfect.ball_index == 10)[0])
    assert set(changed) == {slot, slot + perfect.n_slots}  # that ball in both circuits
    # Q = K (δ0 − 1 µm)^{3/2}
    assert loads[slot] == pytest.approx(perfect.k_hertz * (perfect.delta0 - 1e-6) ** 1.5, rel=1e-9)


@pytest.mark.parametrize("km, fraction", [(0.0, 1.0), (0.5, 0.8), (1.0, 0.6), (3.0, 0.0)])
def test_preload_loss_rate(km, fraction):
    wear = model_with(preload_loss_per_km=0.4).imperfections.wear
    assert preload_fraction(wear, km * 1000.0) == pytest.approx(fraction, abs=1e-12)


def test_preload_schedule_with_travel_before_the_run():
    wear = model_with(
        preload_schedule_km=[0.0, 2.0, 4.0],
        preload_schedule_fraction=[1.0, 0.9, 0.5],
        initial_travel_km=1.0,
    ).imperfections.wear
    assert preload_fraction(wear, 0.0) == pytest.approx(0.95)  # 1 km in
    assert preload_fraction(wear, 2000.0) == pytest.approx(0.7)  # 3 km
    assert preload_fraction(wear, 1e7) == pytest.approx(0.5)  # held beyond the end
    assert interference_scale(wear, 2000.0) == pytest.approx(0.7 ** (2 / 3))


def test_worn_preload_is_the_lower_preload():
    """The interference of a fraction f of the preload force: the contact at the run's travel
    equals the perfect screw's with F_p f (Q0 = K δ0^{3/2}, MODEL.md §4)."""
    worn = model_with(preload_loss_per_km=0.5)
    for km, f in ((0.2, 0.9), (1.0, 0.5)):
        fresh = build_model(load_params(overrides={"preload.axial_preload": 1690.0 * f}))
        a = contact_state(worn, ball_frames(worn, 0.07, km * 1000.0), np.zeros(8))
        b = contact_state(fresh, ball_frames(fresh, 0.07), np.zeros(8))
        np.testing.assert_allclose(a.load, b.load, rtol=1e-9, atol=1e-12)
