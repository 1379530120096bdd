# SPDX-License-Identifier: Apache-2.0
"""Issue 26 item 4 through the integrators: the fast path equal to the reference with a
lead-error table, a lead too long by c making the table travel (1 + c)× the nominal distance,
and a periodic lead error showing as the line v/λ in the table's acceleration with the
amplitude (2π v/λ)² A times the nut's averaging of the error (docs/model.md "Lead error")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from backend_support import advance_both, assert_contact_agrees, servo_torque_loads

from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.contact import ball_frames
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import from_dict
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.backend import ReferenceBackend
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import BlockLoad

DT = 1e-5

#: a calibration-like table: a few µm of cumulative error, wavy, across the whole screw
TABLE = {
    "lead_error_position": [0.0, 0.2, 0.45, 0.5, 0.7, 1.0],
    "lead_error": [0.0, 3e-6, -1e-6, 2e-6, 6e-6, 4e-6],
}


def session(
    imperfections: dict | None,
    feed: float,
    position: float = 0.5,
    period: float = 1e-3,
    force: float = 5000.0,
    fixed: bool = False,
    backend: str = "fast",
    **tree,
) -> Session:
    tree = {"integrator": {"dt": DT}, **tree}
    if imperfections is not None:
        tree["imperfections"] = imperfections
    return Session(
        from_dict(tree),
        position=position,
        output_period=period,
        backend=backend,
        fixed_position=fixed,
        command=AxisCommand(feed_velocity=feed, load=Load.axial(force)),
    )


def test_fast_equals_reference_with_a_lead_error():
    """Kinematic mode, 600 rpm, 1000 steps (1.6 mm) with the table's kink at 0.45 m under
    the balls."""
    s = session(TABLE, 0.16, position=0.445, backend="reference")
    assert s.state.origin == pytest.approx(0.445)
    load = BlockLoad(
        force=np.array([0.0, 0.0, 5000.0]),
        amplitude=np.array([0.0, 0.0, 2e3]),
        omega=100.0,
        feed_acceleration=0.0,
    )
    a, b = advance_both(s, [load] * 20, 50, DT, every_block=True)
    assert b.origin == a.origin and a.travel > 1.5e-3
    at = (a.q, a.ball_phase, a.distance, a.origin + a.travel)
    np.testing.assert_allclose(
        FastBackend(s.model).contact(*at).axial_load,
        ReferenceBackend(s.model).contact(*at).axial_load,
        rtol=1e-9,
    )


def test_fast_contact_equals_reference_along_the_screw():
    """F_c and K_t of the compiled kernels against contact.contact_state with a lead error
    (and a worn preload) at nut positions over the whole table and beyond its ends."""
    model = build_model(
        from_dict(
            {"imperfections": {**TABLE, "preload_loss_per_km": 0.2, "initial_travel_km": 1.0}}
        )
    )
    fast = FastBackend(model)
    q = np.array([1e-7, -2e-7, 3e-7, 0.0, 1e-7, -1e-7, 2e-6, -1e-6])
    for k, nut in enumerate(np.linspace(-0.05, 1.05, 45)):
        phase = 0.37 * k * model.spacing
        assert_contact_agrees(model, fast, q, phase, 1e-3 * k, nut)


def test_servo_mode_fast_equals_reference_with_a_lead_error():
    params = from_dict(
        {"imperfections": TABLE, "integrator": {"dt": DT}, "drive": {"model": "servo"}}
    )
    s = Session(
        params, position=0.45, backend="reference", command=AxisCommand(load=Load.axial(-3000.0))
    )
    a, b = advance_both(s, servo_torque_loads(40), 10, DT)
    assert a.travel != 0.0 and a.origin == b.origin == pytest.approx(0.45)


def phase_locked_feed(steps_per_spacing: int) -> float:
    """The feed at which the ball train moves one spacing Δφ in a whole number of steps, so
    samples that many steps apart have the same ball angles."""
    model = build_model(from_dict({}))
    return model.spacing * model.metres_per_rad / (steps_per_spacing * DT)


@pytest.mark.parametrize(
    "fixed, force, tolerance",
    [(True, 5000.0, 1e-6), (False, 0.0, 1e-3)],
    ids=["xi_held", "xi_follows"],
)
def test_lead_too_long_by_c_makes_the_table_travel_one_plus_c_times(fixed, force, tolerance):
    """e = c z: the table's position (nominal travel + z_w) against the perfect screw's, over
    24 ball spacings (47 mm) sampled at the same ball angles after 0.1 s, gains c Δz. With ξ
    held (the shaft's stiffness the same at both positions) under 5000 N to 1e-6 of c Δz
    (5e-7 measured: what is left of the start transient); with ξ following and no load to
    1e-3 (1e-4 measured): the matrices' steps in k_z(ξ) as the nut travels excite a nut
    whose preload the lead error has changed (c × the 48 mm between the sections). Under
    5000 N that is 5e-3 of c Δz (1 nm), docs/notes/lead-error.md."""
    c, steps = 2e-5, 2000
    feed = phase_locked_feed(steps)
    lead = {"lead_error_position": [0.0, 1.0], "lead_error": [0.0, c]}
    runs = [
        session(imp, feed, position=0.3, period=steps * DT, fixed=fixed, force=force).advance(30)
        for imp in (lead, None)
    ]
    shift = runs[0].q[:, 2] - runs[1].q[:, 2]
    # the nominal travel (also with ξ held): the rigid screw's angle × P_h/2π
    travel = runs[0].motor_angle * 0.016 / (2 * math.pi)
    for k in (10, 20, 29):
        gained = shift[k] - shift[5]
        assert gained == pytest.approx(c * (travel[k] - travel[5]), rel=tolerance), k


def nut_averaging(params, wavelength: float) -> float:
    """H(λ) = |Σ w_i exp(2πi z_i/λ)| / Σ w_i over the balls (z_i from the nut centre), averaged
    over a ball spacing: the table follows the stiffness-weighted mean of e over the balls,
    equal stiffness at the preload alone (docs/model.md "Lead error")."""
    model = build_model(params)
    g = params.geometry
    values = []
    for phase in np.linspace(0.0, model.spacing, 8, endpoint=False):
        frames = ball_frames(model, phase)
        z = model.section_start + g.lead * frames.psi / (2 * math.pi)
        values.append(
            abs(np.sum(frames.weight * np.exp(2j * np.pi * z / wavelength))) / frames.weight.sum()
        )
    return float(np.mean(values))


@pytest.mark.slow
@pytest.mark.parametrize(
    "wavelength, feed, bare", [(0.5, 0.16, True), (0.15, 0.32, False)], ids=["long", "short"]
)
def test_periodic_lead_error_is_a_line_at_v_over_lambda(wavelength, feed, bare):
    """e = A sin(2π z/λ) at feed v and no load: the table's axial acceleration has the line
    v/λ (0.32 and 2.13 Hz, far below the axial mode near 380 Hz and the ball passage) with
    the amplitude (2π v/λ)² A H(λ), to 10 %; for λ = 0.5 m (H = 0.94) also the bare
    (2π v/λ)² A, to 10 %; for λ = 0.15 m the two nut sections 48 mm apart halve it
    (H = 0.47). The amplitude from a least-squares fit over whole periods of the line."""
    amp = 5e-6
    z = np.linspace(0.0, 1.0, 401)
    imp = {
        "lead_error_position": list(z),
        "lead_error": list(amp * np.sin(2 * np.pi * z / wavelength)),
    }
    s = session(imp, feed, position=0.12, force=0.0)
    hz = feed / wavelength
    periods = math.floor(0.72 / wavelength)
    settle, period = 0.2, s.output_period
    out = s.advance(int(round((settle + periods / hz) / period)))
    keep = out.t > settle - 1e-9
    t, acc = out.t[keep][: int(round(periods / hz / period))], out.a[keep, 2]
    acc = acc[: t.size]
    basis = np.stack(
        [np.sin(2 * np.pi * hz * t), np.cos(2 * np.pi * hz * t), np.ones_like(t)], axis=1
    )
    coef = np.linalg.lstsq(basis, acc, rcond=None)[0]
    got = math.hypot(coef[0], coef[1])
    expected = (2 * np.pi * hz) ** 2 * amp
    h = nut_averaging(s.params, wavelength)
    assert got == pytest.approx(expected * h, rel=0.10)
    if bare:
        assert got == pytest.approx(expected, rel=0.10)
    else:
        assert got < 0.6 * expected
