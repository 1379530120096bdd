# SPDX-License-Identifier: Apache-2.0
"""Issue 26 items 1 and 5 through the integrators: the perfect screw unchanged by an explicitly
empty imperfections group, the fast path equal to the reference with scatter and a worn
preload, the travel that wears it, the lines ball-diameter scatter puts into the vibration and
the static stiffness and axial resonance of the worn preload."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from backend_support import advance_both, assert_contact_agrees, max_relative, servo_torque_loads

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.frequencies import characteristic_frequencies
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import from_dict, load_params, to_dict
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.simulate import static_summary
from ballscrew_ros.solvers.backend import ReferenceBackend
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.modal import linear_modes
from ballscrew_ros.solvers.newmark import BlockLoad

DT = 1e-5
FEED = 0.16  # m/s: 600 rpm
LOAD = BlockLoad(
    force=np.array([0.0, 0.0, 5000.0]),
    amplitude=np.array([0.0, 0.0, 2000.0]),
    omega=100.0,
    feed_acceleration=0.0,
)
REL = 1e-9
#: the imperfections of the fast-versus-reference runs: scatter, and a schedule the run's
#: 8 mm of travel crosses from 0.5 km in
IMPERFECT = {
    "ball_diameter_sigma": 2e-7,
    "seed": 7,
    "balls_per_circuit": 57,
    "preload_schedule_km": [0.0, 0.5, 0.500002],
    "preload_schedule_fraction": [1.0, 0.9, 0.6],
    "initial_travel_km": 0.5,
}


def start(imperfections: dict | None = None, **overrides) -> Session:
    tree = {"integrator": {"dt": DT}}
    if imperfections is not None:
        tree["imperfections"] = imperfections
    params = from_dict(tree).replace(overrides)
    return Session(
        params,
        backend="reference",
        command=AxisCommand(feed_velocity=FEED, load=Load.axial(5000.0)),
    )


def run(backend, session: Session, n_blocks: int, block: int, load: BlockLoad = LOAD):
    state, states = session.state, []
    for _ in range(n_blocks):
        state, _ = backend.advance(session.matrices, state, load, block, DT)
        states.append(state)
    return states


@pytest.mark.parametrize("backend", [ReferenceBackend, FastBackend])
def test_explicitly_empty_imperfections_change_nothing(backend):
    """Every field of the group given as its off value, against the defaults: the same run to
    1e-9 (test_kinematic_baseline holds main's figures)."""
    off = dict(to_dict(load_params())["imperfections"])
    default, empty = start(), start(off)
    assert empty.model.params == default.model.params
    a = run(backend(default.model), default, 20, 50)
    b = run(backend(empty.model), empty, 20, 50)
    for name in ("q", "v", "a"):
        assert max_relative(a, b, name) <= REL, name


@pytest.mark.slow
def test_fast_equals_reference_with_scatter_and_wear():
    session = start(IMPERFECT)
    ref = run(ReferenceBackend(session.model), session, 100, 50)
    fast = run(FastBackend(session.model), session, 100, 50)
    for name in ("q", "v", "a"):
        assert max_relative(ref, fast, name) < REL, name
    np.testing.assert_allclose([s.distance for s in fast], [s.distance for s in ref], rtol=1e-12)
    # the run crossed the schedule's steep segment and the circuit's balls entered
    assert ref[-1].distance > 2e-3 and ref[-1].ball_phase > 3 * session.model.spacing
    reference, compiled = ReferenceBackend(session.model), FastBackend(session.model)
    for s in ref[::10]:
        a = reference.contact(s.q, s.ball_phase, s.distance)
        b = compiled.contact(s.q, s.ball_phase, s.distance)
        np.testing.assert_allclose(b.axial_load, a.axial_load, rtol=REL)
    # the wear is in the run: the preload at the end is the schedule's 0.6 (same balls)
    end = ref[-1]
    scatter = {k: IMPERFECT[k] for k in ("ball_diameter_sigma", "seed", "balls_per_circuit")}
    fresh = from_dict({"imperfections": scatter, "preload": {"axial_preload": 0.6 * 1690.0}})
    zero = np.zeros(8)
    worn = reference.contact(zero, end.ball_phase, end.distance).axial_load
    lower = ReferenceBackend(build_model(fresh)).contact(zero, end.ball_phase).axial_load
    np.testing.assert_allclose(worn, lower, rtol=1e-9)


@pytest.mark.parametrize("backend", [ReferenceBackend, FastBackend])
def test_distance_counts_travel_of_either_sense(backend):
    """Decelerating at 16 m/s² from 0.16 m/s through standstill: ∫|v| dt = v0²/2a +
    (at − v0)²/2a while the net travel falls back."""
    session = start()
    load = dataclasses.replace(LOAD, feed_acceleration=-16.0)
    end = run(backend(session.model), session, 30, 50, load)[-1]
    t, v0, acc = end.t, FEED, 16.0
    expected = v0**2 / (2 * acc) + (acc * t - v0) ** 2 / (2 * acc)
    assert end.feed_velocity < 0.0
    assert end.distance == pytest.approx(expected, rel=1e-9)
    assert end.travel == pytest.approx(v0 * t - 0.5 * acc * t * t, rel=1e-9)


def line_amplitudes(sigma: float, seconds: float, block: int = 10):
    """Spectrum of the worktable's axial displacement z_w [m] at 600 rpm under a constant
    5000 N, with scatter σ
    (N_c = 52 balls per circuit, the slots of a section), and the circuit frequency
    f_bp / N_c. A Hann window; the first 0.2 s (the start transient) left out."""
    session = start({"ball_diameter_sigma": sigma, "seed": 11} if sigma else None)
    load = dataclasses.replace(LOAD, amplitude=np.zeros(3))
    backend = FastBackend(session.model)
    states = run(backend, session, int(seconds / (block * DT)), block, load)
    skip = int(0.2 / (block * DT))
    z_w = np.array([s.q[2] for s in states[skip:]])
    z_w = z_w - z_w.mean()
    spectrum = np.abs(np.fft.rfft(z_w * np.hanning(z_w.size))) * 2 / z_w.size
    freq = np.fft.rfftfreq(z_w.size, block * DT)
    lines = characteristic_frequencies(session.model, FEED)
    circuit_hz = lines.nut_passage_hz / session.model.imperfections.balls_per_circuit
    return freq, spectrum, circuit_hz, lines


def amplitude_at(freq, spectrum, hz):
    """The largest bin within two bins of hz."""
    near = np.abs(freq - hz) <= 2.0 * (freq[1] - freq[0])
    return float(spectrum[near].max())


@pytest.mark.slow
def test_scatter_puts_lines_at_the_circuit_frequency_growing_with_sigma():
    """A ball-size scatter modulates the load at the ball train's revolution through the
    circuit, f_bp / N_c (a bearing's cage frequency f_c and its harmonics, where the circuit
    is one turn: docs/model.md "Imperfections"); the perfect screw has no line there, and the
    lines grow in proportion to σ."""
    seconds = 4.0
    freq, perfect, circuit_hz, lines = line_amplitudes(0.0, seconds)
    _, small, _, _ = line_amplitudes(1e-7, seconds)
    _, large, _, _ = line_amplitudes(2e-7, seconds)
    band = (freq > 0.5 * circuit_hz) & (freq < 0.9 * lines.nut_passage_hz)
    # the strongest line below the ball passage is a harmonic k f_bp / N_c
    peak = freq[band][np.argmax(large[band])]
    k = round(peak / circuit_hz)
    assert k >= 1 and abs(peak - k * circuit_hz) <= 2.0 * (freq[1] - freq[0])
    for harmonic in (1, 2, 3, k):
        hz = harmonic * circuit_hz
        a0, a1, a2 = (amplitude_at(freq, s, hz) for s in (perfect, small, large))
        assert a1 > 20.0 * a0, harmonic
        assert a2 / a1 == pytest.approx(2.0, rel=0.15), harmonic


@pytest.mark.parametrize("fraction", [0.9, 0.6, 0.3])
def test_worn_preload_stiffness_and_resonance_follow_the_static_model(fraction):
    """After the travel at which the rate has taken 1 − f of the preload, the static axial
    stiffness ΔF/Δz_w and the axial resonance are the static model's at the preload f F_p; the
    stiffness of the position preload goes as F_p^{1/3} (Q ∝ δ^{3/2}: dQ/dδ ∝ Q^{1/3})."""
    rate = 0.5
    worn = load_params(
        overrides={
            "imperfections.preload_loss_per_km": rate,
            "imperfections.initial_travel_km": (1 - fraction) / rate,
            "shaft.deformable": False,
        }
    )
    lower = load_params(
        overrides={"preload.axial_preload": 1690.0 * fraction, "shaft.deformable": False}
    )
    fresh = load_params(overrides={"shaft.deformable": False})

    def stiffness_and_mode(params):
        z = [
            Session(params, backend="reference", command=AxisCommand(load=Load.axial(f))).state.q[2]
            for f in (0.0, 200.0)
        ]
        s = Session(params, backend="reference")
        return 200.0 / (z[1] - z[0]), linear_modes(s.model, s.matrices, s.state.q).dominant(2)

    k_worn, f_worn = stiffness_and_mode(worn)
    k_lower, f_lower = stiffness_and_mode(lower)
    k_fresh, f_fresh = stiffness_and_mode(fresh)
    assert k_worn == pytest.approx(k_lower, rel=1e-6)
    assert f_worn == pytest.approx(f_lower, rel=1e-6)
    assert k_worn / k_fresh == pytest.approx(fraction ** (1 / 3), rel=0.03)
    assert f_worn < f_fresh


def test_static_summary_and_diagnostics_report_the_worn_preload():
    from ballscrew_ros.ros.report import preload_values

    params = load_params(
        overrides={"imperfections.preload_loss_per_km": 0.1, "imperfections.initial_travel_km": 5.0}
    )
    out = static_summary(params, 0.5, (0.0, 0.0, 0.0))
    assert out["preload"]["fraction_at_start"] == pytest.approx(0.5, rel=1e-12)
    assert out["preload"]["axial_preload_n"] == 1690.0  # the given preload
    assert preload_values(build_model(params))["preload_fraction_at_start"] == "0.500000"
    assert (
        static_summary(load_params(), 0.5, (0.0, 0.0, 0.0))["preload"]["fraction_at_start"] == 1.0
    )


@pytest.mark.parametrize("phase_right", [0.0, 0.1])
def test_fast_contact_equals_reference_ball_by_ball_event(phase_right):
    """F_c and K_t of the compiled kernels against contact.contact_state with scatter and a
    worn schedule, at ball phases over 70 spacings of either sign (every slot's ball changes,
    the train goes once round the 57-ball circuit), to 1e-9 of the largest entry."""
    params = from_dict({"imperfections": IMPERFECT, "geometry": {"phase_right": phase_right}})
    model = build_model(params)
    fast = FastBackend(model)
    q = np.array([1e-7, -2e-7, 3e-7, 0.0, 1e-7, -1e-7, 2e-6, -1e-6])
    for phase in np.linspace(-35.0, 35.0, 211) * model.spacing + 0.013:
        distance = abs(phase) * 2e-4  # 0 … 2.4 mm: across the schedule's steep 2 mm
        assert_contact_agrees(model, fast, q, phase, distance)


def test_servo_mode_fast_equals_reference_with_scatter_and_wear():
    """drive.model = servo: the ball phase and the wear distance follow the nut's rotation;
    both backends alike to 1e-9 with scatter and a worn schedule, under a changing torque."""
    params = from_dict(
        {"imperfections": IMPERFECT, "integrator": {"dt": DT}, "drive": {"model": "servo"}}
    )
    s = Session(params, backend="reference", command=AxisCommand(load=Load.axial(-3000.0)))
    a, b = advance_both(s, servo_torque_loads(60), 10, DT)
    # it moved: the wear distance covers the net travel (to the one step the ball phase lags
    # the nut in servo mode, newmark.drive_step_loads)
    assert a.distance >= 0.99 * abs(a.travel - s.state.travel) > 0.0
    assert b.distance == pytest.approx(a.distance, rel=1e-9)
