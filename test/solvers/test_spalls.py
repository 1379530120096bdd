# SPDX-License-Identifier: Apache-2.0
"""Issue 26 item 3, local defects (spalls) of the nut groove, the screw groove and a ball: the
parameters' checks, the drop profile, the fast path equal to the reference, and the envelope
lines a spall puts into the table's acceleration (docs/model.md "Spalls").

A nut spall is met by each ball that passes it: the nut-passage frequency f_bp; a screw spall
by each ball that passes that point of the turning screw: |ω_s − ω_m|/Δφ; a ball spall meets
the screw and the nut once per turn of the ball each: 2 f_b."""

from __future__ import annotations

import numpy as np
import pytest
from backend_support import assert_contact_agrees, assert_states_agree

from ballscrew_ros.analysis.signals import envelope, envelope_spectrum, spectral_peaks
from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.frequencies import characteristic_frequencies
from ballscrew_ros.model.imperfections import spall_profile
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import ParameterError, from_dict
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.backend import ReferenceBackend
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import BlockLoad

DT = 1e-5
FEED = 0.16  # 600 rpm of the 16 mm lead: f_s = 10 Hz
DEPTH, LENGTH = 2e-5, 1e-3  # a 20 µm deep, 1 mm long spall
#: one spall of each kind: the nut's left section, the screw's turn through 0.5 m, ball 7 of
#: the right section's circuit
NUT = {"spall_surface": [0], "spall_depth": [DEPTH], "spall_length": [LENGTH], "spall_angle": [1.0]}
SCREW = {
    "spall_surface": [1],
    "spall_depth": [DEPTH],
    "spall_length": [LENGTH],
    "spall_angle": [1.0],
    "spall_axial_position": [0.5],
}
BALL = {
    "spall_surface": [2],
    "spall_depth": [DEPTH],
    "spall_length": [LENGTH],
    "spall_ball": [7],
    "spall_section": [1],
}
ALL = {
    "spall_surface": [0, 1, 2, 0],
    "spall_depth": [DEPTH, 3e-5, DEPTH, 1e-5],
    "spall_length": [LENGTH, 2e-3, LENGTH, 3e-3],
    "spall_angle": [1.0, -2.0, 0.0, 4.0],
    "spall_axial_position": [0.0, 0.5, 0.0, 0.0],
    "spall_section": [0, 0, 1, 1],
    "spall_ball": [0, 0, 7, 0],
}
Q = np.array([1e-7, -2e-7, 3e-7, 0.0, 1e-7, -1e-7, 2e-6, -1e-6])


@pytest.mark.parametrize(
    "group, message",
    [
        ({"spall_depth": [1e-5]}, "the depth of no spalls"),
        ({"spall_surface": [0], "spall_length": [1e-3]}, r"spall_depth: missing"),
        ({"spall_surface": [0], "spall_depth": [1e-5]}, r"spall_length: missing"),
        (
            {
                "spall_surface": [0, 1],
                "spall_depth": [1e-5],
                "spall_length": [1e-3, 1e-3],
                "spall_axial_position": [0.5, 0.5],
            },
            "lists 2 spalls, spall_depth 1: one depth",
        ),
        ({"spall_surface": [0.5], "spall_depth": [1e-5], "spall_length": [1e-3]}, "whole numbers"),
        (
            {"spall_surface": [3], "spall_depth": [1e-5], "spall_length": [1e-3]},
            r"spall_surface\[0\] = 3",
        ),
        (
            {"spall_surface": [1], "spall_depth": [1e-5], "spall_length": [1e-3]},
            "spall_axial_position: missing",
        ),
        (
            {"spall_surface": [2], "spall_depth": [1e-5], "spall_length": [1e-3]},
            "spall_ball: missing",
        ),
        (
            {"spall_surface": [0], "spall_depth": [1e-5], "spall_length": [0.0]},
            r"spall_length\[0\] = 0 m",
        ),
        (
            {"spall_surface": [0], "spall_depth": [5e-3], "spall_length": [1e-3]},
            r"spall_depth\[0\] = 0.005 m",
        ),
        (
            {
                "spall_surface": [0],
                "spall_depth": [1e-5],
                "spall_length": [1e-3],
                "spall_section": [2],
            },
            r"spall_section\[0\] = 2",
        ),
    ],
    ids=[
        "depth_only",
        "no_depth",
        "no_length",
        "lengths",
        "fraction",
        "code",
        "screw_where",
        "ball_which",
        "zero_length",
        "deep",
        "section",
    ],
)
def test_bad_spalls_are_named(group, message):
    with pytest.raises(ParameterError, match=message):
        from_dict({"imperfections": group})


def test_a_ball_beyond_the_circuit_is_named():
    with pytest.raises(ParameterError, match=r"spall_ball = \[500.0\]: a circuit has balls"):
        build_model(from_dict({"imperfections": {**BALL, "spall_ball": [500]}}))


def test_the_drop_bridges_a_short_spall_and_is_continuous():
    """h = 0 beyond the edges, rises smoothly from each edge (dh/ds = 0 there), is at most the
    bridging drop r_b − √(r_b² − L²/4) of a short spall and the depth D of a long one."""
    r_b = 3.57e-3
    s = np.linspace(-1e-3, 1e-3, 20001)
    short = spall_profile(1e-4, 0.5e-3, r_b, s)
    bridge = r_b - np.sqrt(r_b**2 - 0.5e-3**2)  # 35 µm
    assert short.max() == pytest.approx(bridge, rel=1e-12)
    assert np.all(short[np.abs(s) >= 0.5e-3] == 0.0)
    assert np.abs(np.diff(short)).max() < 1e-3 * bridge  # no step anywhere
    edge = spall_profile(1e-4, 0.5e-3, r_b, np.array([0.5e-3 - 1e-6]))[0]
    assert edge == pytest.approx(1e-12 / (2 * r_b), rel=1e-3)  # x²/2r_b: flat at the edge
    assert spall_profile(2e-5, 0.5e-3, r_b, np.array([0.0]))[0] == 2e-5
    assert spall_profile(2e-5, 5e-3, r_b, np.array([0.0]))[0] == 2e-5


@pytest.mark.parametrize(
    "group",
    [
        {
            "spall_surface": [0, 1, 2],
            "spall_depth": [0.0, 0.0, 0.0],
            "spall_length": [1e-3] * 3,
            "spall_axial_position": [0.4] * 3,
            "spall_ball": [3] * 3,
        },
        {},
    ],
    ids=["depth_0", "none"],
)
def test_no_spall_is_the_perfect_screw(group):
    """Depth-0 spalls (or none) switch nothing on: the same forces in both backends."""
    model = build_model(from_dict({"imperfections": group}))
    perfect = build_model(from_dict({}))
    assert not model.imperfections.spalled
    fast, fast_perfect = FastBackend(model), FastBackend(perfect)
    for phase in (0.0, 0.3, 1.1):
        a = contact_state(model, ball_frames(model, phase, 0.0, 0.4), Q).force
        b = contact_state(perfect, ball_frames(perfect, phase, 0.0, 0.4), Q).force
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)
        c, _ = fast.contact_force(Q, phase, False, 0.0, 0.4)
        d, _ = fast_perfect.contact_force(Q, phase, False, 0.0, 0.4)
        np.testing.assert_allclose(c, d, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize(
    "group, where",
    [(NUT, 0.4), (SCREW, 0.5), (BALL, 0.4), (ALL, 0.5)],
    ids=["nut", "screw", "ball", "all"],
)
def test_fast_contact_equals_reference_on_the_spall_and_its_edges(group, where):
    """F_c and K_t of the compiled kernels against contact.contact_state at ball phases over
    many spacings and nut positions round the spall; the phases include balls on the spall's
    bottom, on its edges (0 < h < D) and off it."""
    model = build_model(from_dict({"imperfections": {**group, "ball_diameter_sigma": 1e-7}}))
    perfect = build_model(from_dict({"imperfections": {"ball_diameter_sigma": 1e-7}}))
    fast = FastBackend(model)
    on_edge = on_bottom = 0
    for k, phase in enumerate(np.linspace(0.0, 6.0 * model.spacing, 1500)):
        nut = where + 0.04 * np.sin(k)
        frames = ball_frames(model, phase, 0.0, nut)
        drop = ball_frames(perfect, phase, 0.0, nut).deviation - frames.deviation
        on_edge += int(np.sum((drop > 1e-9) & (drop < 0.999 * DEPTH)))
        on_bottom += int(np.sum(drop >= 0.999 * DEPTH))
        assert_contact_agrees(model, fast, Q, phase, nut=nut, frames=frames)
    assert on_edge > 10 and on_bottom > 0


def session(imperfections: dict | None, position: float = 0.3, backend: str = "fast") -> Session:
    tree: dict = {"integrator": {"dt": DT}}
    if imperfections is not None:
        tree["imperfections"] = imperfections
    return Session(
        from_dict(tree),
        position=position,
        output_period=1e-4,
        backend=backend,
        command=AxisCommand(feed_velocity=FEED),
    )


def test_fast_equals_reference_with_spalls():
    """Kinematic mode at 600 rpm, 2000 steps, a spall of each kind under the nut (the balls
    meet them: the run leaves the perfect screw's)."""
    s = session(
        {**ALL, "spall_axial_position": [0.0, 0.3, 0.0, 0.0]}, position=0.3, backend="reference"
    )
    load = BlockLoad(
        force=np.array([0.0, 0.0, 3000.0]), amplitude=np.zeros(3), omega=0.0, feed_acceleration=0.0
    )
    ref, fast = ReferenceBackend(s.model), FastBackend(s.model)
    perfect = FastBackend(build_model(from_dict({"integrator": {"dt": DT}})))
    a = b = c = s.state
    for _ in range(40):
        a, _ = ref.advance(s.matrices, a, load, 50, DT)
        b, _ = fast.advance(s.matrices, b, load, 50, DT)
        c, _ = perfect.advance(s.matrices, c, load, 50, DT)
        assert_states_agree(a, b)
    assert np.abs(b.a - c.a).max() > 1e-3 * np.abs(c.a).max()


def strongest_envelope_line(imperfections: dict, position: float = 0.3) -> float:
    """The frequency [Hz] of the strongest line in 20–1000 Hz of the envelope spectrum of the
    table's acceleration (z) over 0.02–0.52 s (2.5 Hz bins, the peak refined by a parabola)."""
    a = session(imperfections, position).advance(5200).a[200:, 2]
    peak = spectral_peaks(envelope_spectrum(a, 1e4, 2.5), 1, 20.0, 1000.0)[0]
    return float(peak.hz)


@pytest.fixture(scope="module")
def lines():
    return characteristic_frequencies(build_model(from_dict({})), FEED)


@pytest.mark.slow
def test_a_nut_spall_shows_at_the_nut_passage_frequency(lines):
    """The left section's spall: f_bp = 81.50 Hz (measured 81.45)."""
    assert strongest_envelope_line(NUT) == pytest.approx(lines.nut_passage_hz, rel=0.01)


@pytest.mark.slow
def test_a_screw_spall_shows_at_the_screw_passage_frequency(lines):
    """The screw spall on the turn through the nut's start, crossing the right section over
    the first half of the record: |ω_s − ω_m|/Δφ = 103.77 Hz (measured 103.7)."""
    spall = {**SCREW, "spall_axial_position": [0.3]}
    assert strongest_envelope_line(spall) == pytest.approx(lines.screw_passage_hz, rel=0.01)


@pytest.mark.slow
def test_a_ball_spall_shows_at_twice_the_ball_spin(lines):
    """Ball 7 of the right section: 2 f_b = 58.41 Hz (measured 58.4)."""
    assert strongest_envelope_line(BALL) == pytest.approx(lines.twice_spin_hz, rel=0.01)


#: a radial load on the table [N, along x]: it loads one side of the nut more than the other
#: (a load zone fixed in the nut), as the weight of a horizontal axis' table does
RADIAL = 1000.0


def load_zone_modulation(
    imperfections: dict, radial: float, frequency: float, start: float
) -> complex:
    """The envelope of the table's acceleration (z) over two periods of ``frequency`` from
    ``start`` [s]: its Fourier coefficient at ``frequency`` over its mean (|·| the modulation
    depth, the angle its phase)."""
    s = Session(
        from_dict({"integrator": {"dt": DT}, "imperfections": imperfections}),
        position=0.3,
        output_period=1e-4,
        backend="fast",
        command=AxisCommand(feed_velocity=FEED, load=Load(force=(radial, 0.0, 0.0))),
    )
    a = s.advance(round((start + 2.0 / frequency) / 1e-4) + 1).a[:, 2]
    t = np.arange(a.size) * 1e-4
    window = (t >= start) & (t < start + 2.0 / frequency)
    env = envelope(a - a.mean())[window]
    return complex(2.0 * np.mean(env * np.exp(-2j * np.pi * frequency * t[window])) / env.mean())


def assert_follows_the_load_zone(imperfections: dict, frequency: float, start: float) -> complex:
    """Under a radial load the impacts are strongest where the defect passes the loaded side:
    the envelope is modulated at ``frequency`` (deeper than without the load, by twice), and
    reversing the load moves the modulation by half a period (π ± 0.7 rad). Returns the
    modulation under the load."""
    free, pushed, pulled = (
        load_zone_modulation(imperfections, f, frequency, start) for f in (0.0, RADIAL, -RADIAL)
    )
    assert min(abs(pushed), abs(pulled)) > 0.45, (abs(pushed), abs(pulled))
    assert abs(free) < 0.5 * min(abs(pushed), abs(pulled)), (abs(free), abs(pushed))
    shift = abs(np.angle(pushed / pulled))
    assert shift == pytest.approx(np.pi, abs=0.7)
    return pushed


@pytest.mark.slow
def test_a_screw_spall_is_modulated_at_the_screw_frequency_under_a_radial_load(lines):
    """The spall turns with the screw through the nut's load zone once per screw turn: the
    sidebands at f_s of a rolling bearing's inner-race defect. A nut section holds the spall
    for its n_c = 2.5 turns only (0.25 s here), too short to resolve f ± f_s lines 10 Hz apart
    in an envelope spectrum, so the modulation is read in the time domain over two turns while
    the spall is inside the section (measured depth 0.61 and 0.80 against 0.20 unloaded, shift
    2.8 rad)."""
    spall = {**SCREW, "spall_axial_position": [0.3]}
    assert_follows_the_load_zone(spall, lines.screw_hz, start=0.04)


@pytest.mark.slow
def test_a_ball_spall_is_modulated_at_the_ball_train_frequency_under_a_radial_load(lines):
    """The spalled ball goes round the screw with the ball train (f_m relative to the nut)
    through the load zone: the cage-frequency modulation of a rolling bearing's ball defect
    (measured depth 0.64 and 0.71 against 0.12 unloaded, shift 3.5 rad; ball 7 is in the
    loaded zone over the first 0.5 s). At the screw frequency it is not modulated so (0.20):
    what tells a ball defect from a screw defect."""
    pushed = assert_follows_the_load_zone(BALL, lines.train_hz, start=0.02)
    at_screw = load_zone_modulation(BALL, RADIAL, lines.screw_hz, start=0.02)
    assert abs(at_screw) < 0.5 * abs(pushed), (abs(at_screw), abs(pushed))


def test_a_deep_long_spall_stays_solvable_under_load():
    """A ball drops the full 0.1 mm into a 4 mm spall (no bridge) at 5 kN: the left section
    loses balls while they are in it (fewer loaded balls than the perfect screw's fewest) and
    takes them back at the edge, and Newton needs no more iterations than on the perfect screw
    (h is a function of time only, continuous: the step halving is never needed)."""
    deep = {
        "spall_surface": [0, 0],
        "spall_depth": [1e-4, 1e-4],
        "spall_length": [4e-3, 4e-3],
        "spall_section": [0, 1],
    }
    runs = []
    for imperfections in (deep, {}):
        s = Session(
            from_dict({"integrator": {"dt": DT}, "imperfections": imperfections}),
            position=0.3,
            output_period=1e-4,
            backend="fast",
            command=AxisCommand(feed_velocity=FEED, load=Load.axial(5000.0)),
        )
        runs.append(s.advance(1000))
    spalled, perfect = runs
    assert np.all(np.isfinite(spalled.a))
    # Newton iterations per output period (10 steps)
    assert spalled.iterations.max() <= perfect.iterations.max()
    assert spalled.loaded_balls[:, 0].min() < perfect.loaded_balls[:, 0].min()
