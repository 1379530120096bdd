# SPDX-License-Identifier: Apache-2.0
"""Computed order tracking on analytic signals: a line that follows a speed ramp is one line in
orders while it smears in Hz; an amplitude modulation at a fixed order shows in the envelope
order spectrum; the ball screw's passage order does not depend on the speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballscrew_ros.analysis import orders, signals
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.model.build import build_model
from ballscrew_ros.params import load_params

RATE = 5000.0
DURATION = 4.0
ORDER = 7.3


def ramp() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shaft speed 5 → 25 Hz linearly: times, speed [rev/s], angle [rad] (exact integral)."""
    t = np.arange(int(DURATION * RATE)) / RATE
    speed = 5.0 + 5.0 * t
    angle = 2 * math.pi * (5.0 * t + 2.5 * t**2)
    return t, speed, angle


def test_a_line_that_follows_the_speed_is_one_line_in_orders() -> None:
    t, speed, angle = ramp()
    rng = np.random.default_rng(3)
    x = np.sin(ORDER * angle) + 0.05 * rng.normal(size=t.size)
    spr = orders.samples_per_rev_for(RATE, speed.max())
    result = orders.analyse_orders(
        x, angle, RATE, resolution=0.1, samples_per_rev=spr, n_peaks=5, predicted=ORDER, window=0.05
    )
    top = result.peaks[0]
    assert top.hz == pytest.approx(ORDER, abs=0.05)
    assert top.amplitude == pytest.approx(1.0, rel=0.15)
    # everything else at least 20 dB below the line
    assert all(p.amplitude < 0.1 for p in result.peaks[1:])
    # the same record in Hz: the line is spread over 36–183 Hz, no bin comes near amplitude 1
    hz = signals.amplitude_spectrum(x, RATE, 1.0)
    band = (hz.f > 30) & (hz.f < 190)
    assert hz.amplitude[band].max() < 0.35
    assert np.count_nonzero(hz.amplitude[band] > 0.05) > 50


def test_envelope_order_of_a_modulated_carrier() -> None:
    """A 1.8 kHz carrier, amplitude-modulated 4.756 times per revolution: the envelope order
    spectrum has its line there, within 1 %."""
    t, speed, angle = ramp()
    modulation = 1.0 + 0.8 * np.cos(4.756 * angle)
    x = modulation * np.sin(2 * math.pi * 1800.0 * t)
    spr = orders.samples_per_rev_for(RATE, speed.max())
    result = orders.analyse_orders(
        x,
        angle,
        RATE,
        resolution=0.05,
        samples_per_rev=spr,
        n_peaks=3,
        predicted=4.756,
        window=0.03,
        envelope_band=(1500.0, 2100.0),
    )
    assert result.passage is not None and result.passage.order is not None
    assert abs(result.passage.error_percent) < 1.0
    assert result.envelope_peaks[0].hz == pytest.approx(4.756, rel=0.01)


def test_screw_angle_through_a_reversal() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    v = 0.016 * np.cos(math.pi * t)  # one lead per second peak, reversing at t = 0.5, 1.5
    angle = orders.screw_angle(t, v, lead=0.016)
    assert np.all(np.diff(angle) >= 0)
    # ∫|cos πt| dt over 0..2 = 4/π leads
    assert angle[-1] / (2 * math.pi) == pytest.approx(4 / math.pi, rel=1e-4)


def test_passage_order_is_speed_independent() -> None:
    params = load_params()
    model = build_model(params)
    order = orders.screw_passage_order(params)
    for v in (0.01, 0.1, -0.3):
        shaft_hz = abs(v) / params.geometry.lead
        assert model.ball_passage_hz(v) / shaft_hz == pytest.approx(order, rel=1e-12)


def test_too_few_revolutions_and_a_falling_angle_are_refused() -> None:
    x = np.zeros(100)
    with pytest.raises(AnalysisError, match="revolutions"):
        orders.angle_resample(x, np.linspace(0, 2 * math.pi, 100), 64)
    with pytest.raises(AnalysisError, match="must not decrease"):
        orders.angle_resample(x, np.linspace(10, 0, 100), 64)


def test_a_record_one_sample_short_of_the_bin_still_gives_it() -> None:
    """A record of N revolutions sampled from its first to its last sample is one sample short
    of N·samples_per_rev: 1/N-order bins take the whole record instead of refusing it."""
    assert signals.segment_length(1000, 1000.0, 1.0) == 1000
    assert signals.segment_length(999, 1000.0, 1.0) == 999
    with pytest.raises(AnalysisError, match="0.99 revolutions .* orders .*--order-resolution"):
        signals.segment_length(990, 1000.0, 1.0, signals.ANGLE)
    with pytest.raises(AnalysisError, match="0.99 s .* Hz .*--resolution"):
        signals.segment_length(990, 1000.0, 1.0)
