# SPDX-License-Identifier: Apache-2.0
"""The characteristic frequencies (model/frequencies.py) against the bearing formulas, the
existing ball-passage line, a hand computation for the shipped screw at 600 rpm, and the line a
simulated run shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.analysis.metrics import BearingGeometry
from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.frequencies import LABELS, characteristic_frequencies
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.simulate import Scenario, dominant_frequency, run_scenario, summarize
from ballscrew_ros.units import feed_from_rpm

FEEDS = (feed_from_rpm(600.0, 0.016), -0.004, 1e-4, 0.5)  # m/s, either sense


def bearing_of(model, feed: float) -> BearingGeometry:
    """The rolling bearing the screw is the analogue of: 2π/Δφ balls on the pitch diameter."""
    g = model.params.geometry
    return BearingGeometry(
        balls=2 * math.pi / model.spacing,
        ball_diameter=2 * g.ball_radius,
        pitch_diameter=2 * g.pitch_radius,
        contact_angle=g.alpha0,
        shaft_hz=abs(feed) / g.lead,
    )


@pytest.mark.parametrize("feed", FEEDS)
def test_passage_lines_are_the_bearing_outer_and_inner_race_lines(model, feed):
    """Nut point = the fixed outer ring's BPFO, screw point = the rotating inner ring's BPFI
    (Eq. 2 has no λ, so at every lead angle); the nut line is Model.ball_passage_hz."""
    f = characteristic_frequencies(model, feed)
    bearing = bearing_of(model, feed)
    assert f.nut_passage_hz == pytest.approx(model.ball_passage_hz(feed), rel=1e-12)
    assert f.nut_passage_hz == pytest.approx(bearing.passage_hz("outer"), rel=1e-12)
    assert f.screw_passage_hz == pytest.approx(bearing.passage_hz("inner"), rel=1e-12)


@pytest.mark.parametrize("slip", (1.0, 0.95, 1.2))
def test_screw_and_nut_point_lines_add_up_to_the_balls_per_turn(slip):
    """f_nut + f_screw = (2π/Δφ) f_s: the two are the ball train's rates relative to nut (ω_m)
    and screw (ω_s − ω_m), which add up to the rate of the screw relative to the nut whatever
    the ball train does: so with slip as well as without."""
    model = build_model(load_params(overrides={"contact.slip_factor": slip}))
    for feed in FEEDS:
        f = characteristic_frequencies(model, feed)
        per_turn = 2 * math.pi / model.spacing
        assert f.nut_passage_hz + f.screw_passage_hz == pytest.approx(
            per_turn * f.screw_hz, rel=1e-12
        )


def test_ball_spin_is_the_bearing_ball_spin_when_the_lead_angle_vanishes():
    """λ → 0 (a lead of 1 µm on the 21 mm pitch radius, λ = 7.6e-6 rad): f_b → the bearing's
    BSF (D/2d) f_s (1 − (d cos α/D)²), to O(λ²)."""
    model = build_model(load_params(overrides={"geometry.lead": 1e-6}))
    assert model.lead_angle < 1e-5
    g = model.params.geometry
    for rpm in (60.0, 600.0, 3000.0):
        f = characteristic_frequencies(model, feed_from_rpm(rpm, g.lead))
        ratio = g.ball_radius * math.cos(g.alpha0) / g.pitch_radius  # d cos α / D
        bsf = g.pitch_radius / (2 * g.ball_radius) * (rpm / 60) * (1 - ratio**2)
        assert f.ball_spin_hz == pytest.approx(bsf, rel=1e-9)
        assert f.twice_spin_hz == pytest.approx(2 * bsf, rel=1e-9)


def test_slip_scales_the_ball_train_as_the_simulation_does(params):
    """The ball train's speed is Model.ball_centre_speed (the integrator's θ_m rate), so the
    slip factor scales f_c and the nut line exactly; f_s is the slip's business of no line."""
    feed = feed_from_rpm(600.0, params.geometry.lead)
    base = characteristic_frequencies(build_model(params), feed)
    slipped_model = build_model(load_params(overrides={"contact.slip_factor": 0.9}))
    slipped = characteristic_frequencies(slipped_model, feed)
    assert slipped.train_hz == pytest.approx(
        abs(slipped_model.ball_centre_speed(feed)) / (2 * math.pi), rel=1e-12
    )
    assert slipped.train_hz == pytest.approx(0.9 * base.train_hz, rel=1e-12)
    assert slipped.nut_passage_hz == pytest.approx(0.9 * base.nut_passage_hz, rel=1e-12)
    assert slipped.screw_hz == base.screw_hz
    assert slipped.screw_passage_hz > base.screw_passage_hz  # the train lags the screw more
    assert slipped.ball_spin_hz != pytest.approx(base.ball_spin_hz, rel=1e-6)


def test_either_sense_of_rotation_gives_the_same_lines(model):
    ahead, back = (characteristic_frequencies(model, v) for v in (0.01, -0.01))
    assert ahead.as_dict() == pytest.approx(back.as_dict(), rel=1e-15)
    assert set(ahead.as_dict()) == set(LABELS)


def chord_spacing(r_p: float, r_b: float, lead: float) -> float:
    """Δφ of touching balls, (2 r_p sin(Δφ/2))² + (P_h Δφ/2π)² = (2 r_b)², by Newton."""
    x = 2 * math.asin(r_b / r_p)
    for _ in range(50):
        g = (2 * r_p * math.sin(x / 2)) ** 2 + (lead * x / (2 * math.pi)) ** 2 - 4 * r_b**2
        dg = 2 * r_p**2 * math.sin(x) + 2 * x * (lead / (2 * math.pi)) ** 2
        x -= g / dg
    return x


def test_shipped_screw_at_600_rpm_by_hand(model, capsys):
    """r_p = 21 mm, r_b = 3.57 mm, α0 = 45°, P_h = 16 mm, no slip, 600 rpm (f_s = 10 Hz)."""
    r_p, r_b, lead, alpha = 0.021, 0.00357, 0.016, math.radians(45.0)
    f = characteristic_frequencies(model, 600 * lead / 60)
    with capsys.disabled():
        print("\n600 rpm: " + ", ".join(f"{LABELS[k]} {v:.6g} Hz" for k, v in f.as_dict().items()))
    f_s = 10.0
    gamma = r_b * math.cos(alpha) / r_p  # 0.120208
    f_c = 0.5 * f_s * (1 - gamma)  # Eq. 2 / 2π
    per_turn = 2 * math.pi / chord_spacing(r_p, r_b, lead)  # 18.527 slots per turn
    lam = math.atan(lead / (2 * math.pi * r_p))  # 6.914°
    h_c = r_p / math.cos(lam) - r_b * math.cos(alpha) * math.cos(lam)
    h_n = r_p / math.cos(lam) + r_b * math.cos(alpha) * math.cos(lam)
    f_b = ((f_s - f_c) * h_c + f_c * h_n) / (2 * r_b)
    assert f.screw_hz == pytest.approx(f_s, rel=1e-12)
    assert f.train_hz == pytest.approx(f_c, rel=1e-12)
    assert f.nut_passage_hz == pytest.approx(f_c * per_turn, rel=1e-10)
    assert f.screw_passage_hz == pytest.approx((f_s - f_c) * per_turn, rel=1e-10)
    assert f.ball_spin_hz == pytest.approx(f_b, rel=1e-12)
    assert f.twice_spin_hz == pytest.approx(2 * f_b, rel=1e-12)
    # the rounded figures, and the helix's share of the spin: +0.76 % on the bearing's BSF
    assert (f.train_hz, f.nut_passage_hz, f.screw_passage_hz, f.ball_spin_hz) == pytest.approx(
        (4.39896, 81.500, 103.77, 29.205), rel=2e-4
    )
    bsf = r_p / (2 * r_b) * f_s * (1 - gamma**2)
    assert f.ball_spin_hz / bsf - 1 == pytest.approx(0.0076, abs=5e-4)


def test_simulated_acceleration_shows_the_nut_point_line():
    """0.3 s at 600 rpm under 5 kN (fast backend, dt 5e-5): the strongest line of the worktable
    acceleration between 0.5 and 1.5 f_bp (the start-up ringing left out) sits at the nut-point
    line within 1 %."""
    p = load_params(overrides={"integrator.dt": 5e-5})
    feed = feed_from_rpm(600.0, p.geometry.lead)
    s = Session(
        p,
        output_period=5e-5,
        backend="fast",
        fixed_position=True,
        command=AxisCommand(feed_velocity=feed, load=Load.axial(5000.0)),
    )
    out = s.advance(6000)
    a = out.a[:, 2] + out.feed_acceleration
    steady = out.t >= 0.05
    line = characteristic_frequencies(s.model, feed).nut_passage_hz
    found = dominant_frequency(a[steady], 1 / s.output_period, 0.5 * line, 1.5 * line)
    assert abs(found / line - 1) < 0.01
    assert np.ptp(a[steady]) > 0


def test_sim_summary_lists_the_lines():
    """ballscrew-sim's summary (simulate.summarize) carries every line at the run's feed, and
    its ball_passage_hz is the nut-point line."""
    p = load_params(overrides={"integrator.dt": 5e-5})
    feed = feed_from_rpm(300.0, p.geometry.lead)
    result = run_scenario(
        Scenario(
            params=p,
            feed_velocity=feed,
            load=Load.axial(force=2000.0),
            duration=0.005,
            output_period=5e-4,
        ),
        backend="fast",
    )
    summary = summarize(result)
    expected = characteristic_frequencies(build_model(p), feed).as_dict()
    assert summary["characteristic_hz"] == pytest.approx(expected, rel=1e-12)
    assert summary["ball_passage_hz"] == expected["nut_passage_hz"]
    assert summary["characteristic_hz"]["screw_hz"] == pytest.approx(5.0, rel=1e-12)
