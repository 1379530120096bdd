# SPDX-License-Identifier: Apache-2.0
"""The compiled fast path against the numpy reference (issue 7): per-step states equal to 1e-9
relative through ball entries, exits and contact loss; the single-DOF switch; substep halving
and the convergence error; the contact summary; and ``ballscrew-bench --quick``."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from backend_support import max_relative
from scripts_support import console_script

from ballscrew_ros.model.build import build_model
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.backend import ReferenceBackend, make_backend
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.solvers.fast import FastBackend, supports
from ballscrew_ros.solvers.newmark import BlockLoad

DT = 1e-5
FEED = 0.16  # m/s: 600 rpm
LOAD = BlockLoad(
    force=np.array([0.0, 0.0, 5000.0]),
    amplitude=np.array([0.0, 0.0, 5000.0]),
    omega=100.0,
    feed_acceleration=0.0,
)
REL = 1e-9
#: the prescribed motion (t, ball phase, travel, feed) is the same arithmetic in both backends,
#: but numba may order or fuse it differently from numpy on another CPU: equal to rounding
KINEMATIC_REL = 1e-12


def start(overrides: dict | None = None) -> Session:
    """A session at the static equilibrium under the constant 5000 N (reference backend)."""
    params = load_params(overrides={"integrator.dt": DT, **(overrides or {})})
    return Session(
        params,
        backend="reference",
        command=AxisCommand(feed_velocity=FEED, load=Load.axial(5000.0)),
    )


def run(backend, session: Session, n_blocks: int, block: int, load: BlockLoad = LOAD):
    """States after each block, and the Newton iterations of each block."""
    state, states, iters = session.state, [], []
    for _ in range(n_blocks):
        state, n = backend.advance(session.matrices, state, load, block, DT)
        states.append(state)
        iters.append(n)
    return states, iters


def assert_same_kinematics(ref, fast, *names: str) -> None:
    """The prescribed quantities of every state agree to KINEMATIC_REL of their largest value."""
    for name in names:
        r = np.array([getattr(s, name) for s in ref], dtype=float)
        f = np.array([getattr(s, name) for s in fast], dtype=float)
        np.testing.assert_allclose(
            f, r, rtol=KINEMATIC_REL, atol=KINEMATIC_REL * np.abs(r).max(), err_msg=name
        )


def assert_same_iterations(fast_iters, ref_iters) -> None:
    """Newton iterations per block equal, but for a step whose convergence test lands within
    rounding of its tolerance (the backends agree to 1e-9, not bit for bit): there the counts may
    be one apart, in at most 1 % of the blocks."""
    diff = np.abs(np.subtract(fast_iters, ref_iters))
    assert diff.max() <= 1 and np.mean(diff > 0) <= 0.01, (sum(fast_iters), sum(ref_iters))


@pytest.fixture(scope="module")
def lift_off():
    """0.2 s, 600 rpm, 5000 N + 5000 N sin(100 t): the left section lifts off. Both backends,
    states compared at every one of the 20 000 steps."""
    session = start()
    ref = run(ReferenceBackend(session.model), session, 20000, 1)
    fast = run(FastBackend(session.model), session, 20000, 1)
    return session, ref, fast


@pytest.mark.slow
def test_states_equal_reference_through_ball_events_and_contact_loss(lift_off):
    session, (ref, ref_iters), (fast, fast_iters) = lift_off
    for name in ("q", "v", "a"):
        assert max_relative(ref, fast, name) < REL, name
    assert_same_kinematics(
        ref, fast, "t", "ball_phase", "excitation_phase", "travel", "feed_velocity"
    )
    assert_same_iterations(fast_iters, ref_iters)
    # the run covers what it claims: ball entries/exits and a section losing every contact
    loaded = np.array(
        [ReferenceBackend(session.model).contact(s.q, s.ball_phase).loaded_balls for s in ref[::50]]
    )
    assert loaded[:, 0].min() == 0 and loaded[:, 0].max() > 40
    assert len(set(loaded[:, 1])) >= 2
    assert ref[-1].ball_phase > 3 * session.model.spacing


@pytest.mark.slow
def test_contact_summary_equals_reference(lift_off):
    session, (ref, _), _ = lift_off
    reference, fast = ReferenceBackend(session.model), FastBackend(session.model)
    for s in ref[::400]:
        a, b = reference.contact(s.q, s.ball_phase), fast.contact(s.q, s.ball_phase)
        assert np.abs(np.subtract(b.loaded_balls, a.loaded_balls)).max() <= 1  # rounding at 0
        scale = np.abs(a.force).max()
        assert np.abs(b.force - a.force).max() <= REL * scale
        np.testing.assert_allclose(b.axial_load, a.axial_load, rtol=REL, atol=REL * scale)
        np.testing.assert_allclose(
            b.mean_contact_angle, a.mean_contact_angle, rtol=REL, equal_nan=True
        )


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides",
    [{}, {"geometry.phase_right": 0.1}, {"recirculation.transition_length": 0.0}],
    ids=["in_phase", "phase_right", "abrupt"],
)
def test_reversal_equals_reference(overrides):
    # decelerating through zero feed: θ_m turns back and the balls enter at the other end
    session = start(overrides)
    load = dataclasses.replace(LOAD, feed_acceleration=-8.0)
    ref, ref_iters = run(ReferenceBackend(session.model), session, 60, 50, load)
    fast, fast_iters = run(FastBackend(session.model), session, 60, 50, load)
    assert ref[-1].feed_velocity < 0 < ref[0].feed_velocity
    for name in ("q", "v", "a"):
        assert max_relative(ref, fast, name) < REL, name
    assert_same_kinematics(ref, fast, "ball_phase")
    assert_same_iterations(fast_iters, ref_iters)


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides",
    [
        {"contact.stiffness_scale": 0.85},
        {"contact.stiffness_scale": 0.85, "preload.interference": 3.2e-6},
    ],
    ids=["scale_force", "scale_interference"],
)
def test_stiffness_scale_and_interference_equal_reference(overrides):
    """Issue 13: the scaled K and the preload from the interference reach the kernels; the
    states equal the reference's to 1e-9 through ball events and the left section lifting off."""
    session = start(overrides)
    assert session.model.k_hertz == pytest.approx(0.85 * build_model(load_params()).k_hertz)
    ref, ref_iters = run(ReferenceBackend(session.model), session, 40, 50)
    fast, fast_iters = run(FastBackend(session.model), session, 40, 50)
    for name in ("q", "v", "a"):
        assert max_relative(ref, fast, name) < REL, name
    assert_same_iterations(fast_iters, ref_iters)
    contact = [FastBackend(session.model).contact(s.q, s.ball_phase) for s in fast[::10]]
    assert min(c.loaded_balls[0] for c in contact) == 0


@pytest.mark.slow
def test_single_dof_switch():
    session = start({"shaft.deformable": False})
    ref, ref_iters = run(ReferenceBackend(session.model), session, 50, 20)
    fast, fast_iters = run(FastBackend(session.model), session, 50, 20)
    for name in ("q", "v", "a"):
        assert max_relative(ref, fast, name) < REL, name
    assert_same_iterations(fast_iters, ref_iters)
    inactive = ~session.model.active
    assert all(np.all(s.q[inactive] == 0) and np.all(s.a[inactive] == 0) for s in fast)


@pytest.mark.slow
@pytest.mark.parametrize("tol, halvings", [(1e-12, 1), (1e-14, 3)])
def test_substep_halving_equals_reference(tol, halvings):
    # one Newton correction allowed, and a |Δq| tolerance only a shorter step meets: every
    # step is split into 2**halvings substeps
    session = start({"integrator.max_iterations": 1, "integrator.tol_displacement": tol})
    ref, ref_iters = run(ReferenceBackend(session.model), session, 10, 5)
    fast, fast_iters = run(FastBackend(session.model), session, 10, 5)
    # one correction per substep by construction: the counts are the halvings, not rounding
    assert fast_iters == ref_iters
    assert sum(fast_iters) == 50 * 2**halvings
    for name in ("q", "v", "a"):
        assert max_relative(ref, fast, name) < REL, name
    assert_same_kinematics(ref, fast, "t")


def test_convergence_error_names_time_and_state_like_the_reference():
    session = start(
        {
            "integrator.max_iterations": 1,
            "integrator.tol_displacement": 1e-14,
            "integrator.max_halvings": 2,
        }
    )
    errors = []
    for backend in (ReferenceBackend(session.model), FastBackend(session.model)):
        with pytest.raises(ConvergenceError) as info:
            backend.advance(session.matrices, session.state, LOAD, 5, DT)
        errors.append(str(info.value))
    assert errors[1] == errors[0]
    assert "t = 2.5e-06 s" in errors[1] and "z_w=" in errors[1]


def test_nan_state_raises_convergence_error():
    session = start()
    bad = dataclasses.replace(session.state, q=np.full(8, np.nan))
    with pytest.raises(ConvergenceError, match="did not converge"):
        FastBackend(session.model).advance(session.matrices, bad, LOAD, 10, DT)


def test_kept_factor_option_converges_to_the_same_rule():
    # modified Newton: a different iterate, within the Newton tolerance of the exact one
    session = start()
    exact, _ = run(FastBackend(session.model), session, 20, 50)
    kept, _ = run(FastBackend(session.model, tangent_refresh=100), session, 20, 50)
    q_e, q_k = np.array([s.q for s in exact]), np.array([s.q for s in kept])
    assert np.abs(q_k - q_e).max() < session.params.integrator.tol_displacement


def test_kept_factor_falls_back_to_a_fresh_factor_and_substeps():
    # one correction allowed and a fast, large load (3000 rad/s, 9 kN): the kept factor goes
    # stale and fails (dozens of steps here are redone on a fresh factor), steps are split,
    # and the result stays within the Newton tolerance of exact Newton
    tol = 1e-11
    session = start({"integrator.max_iterations": 1, "integrator.tol_displacement": tol})
    load = dataclasses.replace(LOAD, omega=3000.0, amplitude=np.array([0.0, 0.0, 9000.0]))
    exact, _ = run(FastBackend(session.model), session, 20, 50, load)
    kept, iters = run(FastBackend(session.model, tangent_refresh=100), session, 20, 50, load)
    assert sum(iters) > 2 * 1000  # most steps split
    q_e, q_k = np.array([s.q for s in exact]), np.array([s.q for s in kept])
    assert np.abs(q_k - q_e).max() < tol


def test_backend_selection():
    params = load_params()
    assert supports(build_model(params))
    assert make_backend(build_model(params), "auto").name == "fast"
    neighbour = build_model(params.replace({"recirculation.release": "neighbour"}))
    assert not supports(neighbour)
    assert make_backend(neighbour, "auto").name == "reference"
    with pytest.raises(ValueError, match="neighbour"):
        FastBackend(neighbour)


@pytest.mark.slow
def test_session_samples_equal_with_both_backends():
    params = load_params(overrides={"integrator.dt": DT})
    command = AxisCommand(feed_velocity=FEED, load=Load.axial(5000.0, 5000.0, 100.0))
    out = [
        Session(params, backend=name, command=command).advance(20) for name in ("reference", "fast")
    ]
    for name in ("q", "contact_force", "axial_load"):
        ref, fast = getattr(out[0], name), getattr(out[1], name)
        assert np.abs(fast - ref).max() <= REL * np.abs(ref).max(), name
    # a ball count flips only where a ball's deformation is within rounding of zero
    assert np.abs(out[1].loaded_balls - out[0].loaded_balls).max() <= 1
    assert_same_iterations(out[1].iterations, out[0].iterations)


BENCH_KEYS = (
    "us_per_step",
    "rtf_dt_1e-5",
    "rtf_dt_1e-6",
    "newton_iters_mean",
    "speedup_vs_numpy",
    "speedup_vs_solve_ivp",
    "err_dt_1e-5_nm",
    "cold_start_s",
    "warm_start_s",
    "peak_rss_mb",
)


@pytest.mark.slow
def test_bench_quick_prints_the_json_keys():
    res = subprocess.run(
        [*console_script("ballscrew-bench"), "--quick"], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr
    figures = json.loads(res.stdout.strip().splitlines()[-1])
    for key in BENCH_KEYS:
        assert key in figures and np.isfinite(figures[key]), key
    assert figures["numpy_max_rel"] < REL  # the benchmark's own agreement check
    assert figures["us_per_step"] > 0 and figures["peak_rss_mb"] > 0
    table = res.stdout.strip().splitlines()[:-1]
    assert any(line.split()[0] == "us_per_step" for line in table)


@pytest.mark.slow
def test_bench_module_help():
    res = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.bench", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0 and "--quick" in res.stdout
