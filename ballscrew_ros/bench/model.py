# SPDX-License-Identifier: Apache-2.0
"""The model benchmark (the speed benchmark of issue 7): the compiled fast path against the
numpy reference and scipy's solve_ivp (Radau, LSODA) on one scenario, with cold/warm start and
memory figures.

Scenario: default parameters, ξ = 0.5, 600 rpm (0.16 m/s feed), F_z = 5000 N + 5000 N sin(100 t);
the run starts at the static equilibrium under the constant part. Times are CPU time of the
computing thread (``time.thread_time``; the machine may be shared), best of a few repeats;
RTF = dt / (time per step). ``ballscrew-bench`` (no benchmark named), ``ballscrew-bench model``
or ``python -m ballscrew_ros.bench.model``; a table, then one JSON line.

The JSON line: ``us_per_step`` (dt = 1e-6; ``_dt_1e-5`` and ``_wall_`` variants), ``rtf_dt_*``,
``newton_iters_mean``; ``us_per_step_{kernel,session}_{kinematic,servo}`` and
``servo_over_kinematic_{kernel,session}`` (drive.model, the node's dt and Newton factor),
``us_per_period_session_*`` and ``node_step_over_dt_1e-5_session`` (the servo session's 1 ms
output period at the node's step against dt = 1e-5 with exact Newton);
``us_per_step_kept_factor`` and its error against exact Newton
(``kept_factor_*``); ``us_per_step_numpy``, ``speedup_vs_numpy`` and ``numpy_max_rel`` (the
fast path's agreement, relative to each DOF's range); ``solve_ivp_{radau,lsoda}_*`` (CPU s,
max |Δz_w| nm against the fast path at dt = 1e-6, right-hand sides) and ``speedup_vs_solve_ivp``
(best of the two, same interval, against dt = 1e-6), ``speedup_vs_solve_ivp_dt_1e-5`` (LSODA at
rtol 1e-4, of about dt = 1e-5's error, against dt = 1e-5); ``err_dt_1e-5_nm`` (max |Δz_w| of
dt = 1e-5 against 1e-6); ``cold_start_s``/``warm_start_s`` (a fresh process to its first block,
empty then filled numba cache); ``peak_rss_mb``/``rss_growth_mb`` (the memory run, a Session
with 1 kHz output into preallocated arrays).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.node_settings import node_model_overrides
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Session
from ballscrew_ros.solvers.backend import ReferenceBackend, StepBackend
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.solvers.fast import FastBackend
from ballscrew_ros.solvers.newmark import BlockLoad

FEED_VELOCITY = 0.16  # m/s: 600 rpm at P_h = 16 mm
FORCE_Z = 5000.0  # N, constant
AMPLITUDE_Z = 5000.0  # N, harmonic
OMEGA = 100.0  # rad/s
POSITION = 0.5  # ξ
BLOCK_STEPS = 1000  # steps per call of the fast path in the timed runs
KEPT_FACTOR_STEPS = 100  # refresh period of the modified-Newton option
REPEATS = 5  # best of


@dataclass(frozen=True)
class BenchConfig:
    """What one benchmark run covers (full and --quick)."""

    duration: float  # simulated interval for the fast path, dt and solve_ivp [s]
    reference_steps: int  # numpy reference steps timed (at dt = 1e-6)
    ivp_duration: float  # interval solve_ivp integrates [s]
    memory_duration: float  # simulated length of the memory run [s]
    memory_dt: float  # its Newmark step [s]


FULL = BenchConfig(
    duration=0.2, reference_steps=1000, ivp_duration=0.2, memory_duration=60.0, memory_dt=1e-5
)
QUICK = BenchConfig(
    duration=0.01, reference_steps=100, ivp_duration=0.005, memory_duration=1.0, memory_dt=1e-5
)


#: the imperfect screw of the step-cost figure: a G5 grade's ball scatter, a preload
#: schedule the run crosses and a lead-error table of a few µm (docs/guides/imperfections.md)
IMPERFECT = {
    "imperfections.ball_diameter_sigma": 1.3e-7,
    "imperfections.seed": 1,
    "imperfections.preload_schedule_km": [0.0, 1.0, 2.0],
    "imperfections.preload_schedule_fraction": [1.0, 0.9, 0.7],
    "imperfections.initial_travel_km": 1.0,
    "imperfections.lead_error_position": [0.0, 0.25, 0.5, 0.75, 1.0],
    "imperfections.lead_error": [0.0, 4e-6, 2e-6, 7e-6, 5e-6],
}
#: wavy grooves: two screw orders and one nut order of a few 0.1 µm
WAVY = {
    "imperfections.screw_waviness_order": [12, 30],
    "imperfections.screw_waviness_amplitude": [2e-7, 1e-7],
    "imperfections.nut_waviness_order": [19],
    "imperfections.nut_waviness_amplitude": [1e-7],
}
#: one nut spall, 20 µm deep and 1 mm long, on the left section
SPALL = {
    "imperfections.spall_surface": [0],
    "imperfections.spall_depth": [2e-5],
    "imperfections.spall_length": [1e-3],
}
#: ten spalls: four on the nut (both sections), four on the screw's turns under the nut
#: (POSITION), two on balls
SPALLS = {
    "imperfections.spall_surface": [0, 0, 0, 0, 1, 1, 1, 1, 2, 2],
    "imperfections.spall_depth": [2e-5] * 10,
    "imperfections.spall_length": [1e-3] * 10,
    "imperfections.spall_angle": [0.0, 1.6, 3.1, 4.7, 0.0, 1.6, 3.1, 4.7, 0.0, 0.0],
    "imperfections.spall_axial_position": [POSITION] * 10,
    "imperfections.spall_section": [0, 0, 1, 1, 0, 0, 0, 0, 0, 1],
    "imperfections.spall_ball": [0, 0, 0, 0, 0, 0, 0, 0, 3, 7],
}
#: the step-cost cases of imperfection_figures: name → overrides
IMPERFECT_CASES = {
    "imperfect": IMPERFECT,
    "wavy": WAVY,
    "all_imperfections": {**IMPERFECT, **WAVY},
    "spall": SPALL,
    "spalls": SPALLS,
}


def scenario(
    dt: float,
    drive: str = "kinematic",
    tangent_refresh: int = 0,
    overrides: dict[str, object] | None = None,
) -> tuple[Session, BlockLoad]:
    """The benchmark's session (static equilibrium at t = 0) and its load; ``drive``: the
    drive.model (servo: the motor's cascade follows the same feed command); ``overrides``:
    more model parameters (the imperfect screw)."""
    params = load_params(
        overrides={
            "integrator.dt": dt,
            "drive.model": drive,
            "integrator.tangent_refresh": tangent_refresh,
            **(overrides or {}),
        }
    )
    command = AxisCommand(feed_velocity=FEED_VELOCITY, load=Load.axial(FORCE_Z, AMPLITUDE_Z, OMEGA))
    session = Session(
        params, position=POSITION, backend="fast", command=command, fixed_position=True
    )
    load = BlockLoad(
        force=np.array(command.load.force),
        amplitude=np.array(command.load.amplitude),
        omega=OMEGA,
        feed_acceleration=0.0,
    )
    return session, load


def _best_time(run: Callable[[], object], repeats: int = REPEATS) -> tuple[float, float]:
    """(thread CPU time, wall time) [s] of the repeat of ``run`` with the least CPU time."""
    best = (math.inf, math.inf)
    for _ in range(repeats):
        c0, w0 = time.thread_time(), time.perf_counter()
        run()
        best = min(best, (time.thread_time() - c0, time.perf_counter() - w0))
    return best


def trajectory(
    backend: StepBackend, session: Session, load: BlockLoad, dt: float, n_steps: int, every: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """(t, q) every ``every`` steps over n_steps, and the Newton iterations."""
    state, iters = session.state, 0
    times, qs = [], []
    for _ in range(n_steps // every):
        state, n = backend.advance(session.matrices, state, load, every, dt)
        iters += n
        times.append(state.t)
        qs.append(state.q)
    return np.array(times), np.array(qs), iters


def time_fast(
    backend: StepBackend, session: Session, load: BlockLoad, dt: float, n_steps: int
) -> tuple[float, float]:
    """(CPU, wall) time per step [s] of the fast path, in blocks of BLOCK_STEPS."""
    block = min(BLOCK_STEPS, n_steps)
    n_blocks = max(1, n_steps // block)

    def run() -> None:
        state = session.state
        for _ in range(n_blocks):
            state, _ = backend.advance(session.matrices, state, load, block, dt)

    cpu, wall = _best_time(run)
    return cpu / (n_blocks * block), wall / (n_blocks * block)


def max_relative(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| over the run, relative to each DOF's largest |b| (the strictest scale)."""
    return float(np.max(np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0)))


def solve_ivp_run(
    method: str, backend: FastBackend, session: Session, t_eval: np.ndarray, rtol: float = 1e-8
) -> tuple[np.ndarray, float, int]:
    """z_w at t_eval from solve_ivp on M q̈ + C q̇ + K_s q = F_c(q, t) + F_e(t), with the compiled
    F_c and its analytic Jacobian; (z_w, CPU time [s], right-hand-side calls)."""
    model, mat = session.model, session.matrices
    omega_m = model.ball_centre_speed(FEED_VELOCITY)
    inv_m, c, k_s = 1.0 / mat.mass, mat.damping, mat.stiffness
    n = inv_m.size

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, v = y[:n], y[n:]
        f_c, _ = backend.contact_force(q, omega_m * t)
        f = f_c - c @ v - k_s * q
        f[2] += FORCE_Z + AMPLITUDE_Z * math.sin(OMEGA * t)
        return np.concatenate([v, inv_m * f])

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        _, k_t = backend.contact_force(y[:n], omega_m * t, with_tangent=True)
        out = np.zeros((2 * n, 2 * n))
        out[:n, n:] = np.eye(n)
        out[n:, :n] = -inv_m[:, None] * (np.diag(k_s) + k_t)
        out[n:, n:] = -inv_m[:, None] * c
        return out

    y0 = np.concatenate([session.state.q, session.state.v])
    atol = np.concatenate([np.full(n, 1e-13), np.full(n, 1e-10)])  # m (rad), m/s (rad/s)
    t0 = time.thread_time()
    sol = solve_ivp(
        rhs,
        (0.0, float(t_eval[-1])),
        y0,
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        jac=jac,
    )
    cpu = time.thread_time() - t0
    if not sol.success:
        raise RuntimeError(f"solve_ivp {method} failed: {sol.message}")
    return sol.y[2], cpu, int(sol.nfev)


_START_PROBE = """
import time
t0 = time.perf_counter()
from ballscrew_ros.bench.model import scenario
session, load = scenario(1e-6)
session.backend.advance(session.matrices, session.state, load, 100, 1e-6)
print(time.perf_counter() - t0)
"""


def start_times() -> tuple[float, float]:
    """(cold, warm) [s]: import, model, static start and a first block in a fresh process,
    first with an empty numba cache (compiles), then again with that cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = []
        for _ in range(2):
            res = subprocess.run(
                [sys.executable, "-c", _START_PROBE],
                env=env,
                check=True,
                capture_output=True,
                text=True,
            )
            out.append(float(res.stdout.strip().splitlines()[-1]))
    return out[0], out[1]


_MEMORY_PROBE = """
import json, sys
import numpy as np
from ballscrew_ros.bench.model import scenario
from ballscrew_ros.stress.children import rss_mb

duration, dt = float(sys.argv[1]), float(sys.argv[2])
session, _ = scenario(dt)
n_out = int(round(duration / session.output_period))
# the decimated outputs, preallocated and touched now, so that growth means a leak
t = np.full(n_out, np.nan)
q, v, a, f_c = (np.full((n_out, 8), np.nan) for _ in range(4))
rss = []
chunk = int(round(1.0 / session.output_period))   # one simulated second per call
for start in range(0, n_out, chunk):
    out = session.advance(min(chunk, n_out - start))
    sl = slice(start, start + len(out))
    t[sl], q[sl], v[sl], a[sl], f_c[sl] = out.t, out.q, out.v, out.a, out.contact_force
    rss.append(rss_mb("self"))
peak = rss_mb("self", "VmHWM")
print(json.dumps({"peak_rss_mb": peak, "rss_first_s_mb": rss[0], "rss_last_s_mb": rss[-1],
                  "outputs": n_out}))
"""


def memory_run(duration: float, dt: float) -> dict[str, float]:
    """Peak RSS [MB] of a fresh process running a Session (fast backend, 1 kHz output kept in
    preallocated arrays) over ``duration`` simulated seconds; its RSS after the first and the
    last simulated second."""
    res = subprocess.run(
        [sys.executable, "-c", _MEMORY_PROBE, str(duration), str(dt)],
        check=True,
        capture_output=True,
        text=True,
    )
    figures: dict[str, float] = json.loads(res.stdout.strip().splitlines()[-1])
    return figures


def _tag(dt: float) -> str:
    """1e-06 → "dt_1e-6", the key suffix of the JSON line."""
    return f"dt_{dt:.0e}".replace("e-0", "e-")


#: dt → (the session, its load, t, q every 1e-5 s) of the fast path's runs
Runs = dict[float, tuple[Session, BlockLoad, np.ndarray, np.ndarray]]


def fast_figures(config: BenchConfig, log: Callable[[str], None]) -> tuple[dict[str, float], Runs]:
    """Speed, iterations and the dt error of the fast path; and the trajectories (every 1e-5 s)."""
    out: dict[str, float] = {}
    runs: Runs = {}
    for dt in (1e-6, 1e-5):
        session, load = scenario(dt)
        n_steps = int(round(config.duration / dt))
        t, q, iters = trajectory(session.backend, session, load, dt, n_steps, int(round(1e-5 / dt)))
        runs[dt] = (session, load, t, q)
        cpu, wall = time_fast(session.backend, session, load, dt, n_steps)
        tag = _tag(dt)
        out[f"us_per_step_{tag}"] = cpu * 1e6
        out[f"us_per_step_wall_{tag}"] = wall * 1e6
        out[f"rtf_{tag}"] = dt / cpu
        out[f"newton_iters_mean_{tag}"] = iters / n_steps
        log(
            f"fast path, {tag}: {cpu * 1e6:.3f} µs/step CPU ({wall * 1e6:.3f} wall), "
            f"RTF {dt / cpu:.2f}, {iters / n_steps:.4f} Newton iterations/step"
        )
    out["us_per_step"] = out["us_per_step_dt_1e-6"]
    out["newton_iters_mean"] = out["newton_iters_mean_dt_1e-6"]
    q5, q6 = runs[1e-5][3], runs[1e-6][3]
    out["err_dt_1e-5_nm"] = float(np.max(np.abs(q5[:, 2] - q6[:, 2]))) * 1e9
    return out, runs


def imperfection_figures(
    config: BenchConfig, perfect_us: float, log: Callable[[str], None]
) -> dict[str, float]:
    """The fast path's step cost at dt = 1e-6 for each of IMPERFECT_CASES (ball scatter, a
    worn preload and a lead error; wavy grooves; all of them), and its ratio to the perfect
    screw's (issue 26: target ≤ 1.2)."""
    out: dict[str, float] = {}
    for name, overrides in IMPERFECT_CASES.items():
        session, load = scenario(1e-6, overrides=overrides)
        cpu, _ = time_fast(session.backend, session, load, 1e-6, int(round(config.duration / 1e-6)))
        ratio = cpu * 1e6 / perfect_us
        log(
            f"fast path, {name} screw: {cpu * 1e6:.3f} µs/step CPU, {ratio:.3f}× the perfect "
            f"screw's"
        )
        out[f"us_per_step_{name}"], out[f"{name}_over_perfect"] = cpu * 1e6, ratio
    return out


def kept_factor_figures(
    config: BenchConfig,
    session: Session,
    load: BlockLoad,
    q6: np.ndarray,
    log: Callable[[str], None],
) -> dict[str, float]:
    """Modified Newton (factor kept KEPT_FACTOR_STEPS steps) against exact Newton, dt = 1e-6."""
    n_steps = int(round(config.duration / 1e-6))
    kept = FastBackend(session.model, tangent_refresh=KEPT_FACTOR_STEPS)
    _, q, iters = trajectory(kept, session, load, 1e-6, n_steps, 10)
    cpu, _ = time_fast(kept, session, load, 1e-6, n_steps)
    out = {
        "us_per_step_kept_factor": cpu * 1e6,
        "rtf_kept_factor_dt_1e-6": 1e-6 / cpu,
        "newton_iters_mean_kept_factor": iters / n_steps,
        "kept_factor_err_nm": float(np.max(np.abs(q[:, 2] - q6[:, 2]))) * 1e9,
        "kept_factor_max_rel": max_relative(q, q6),
    }
    log(
        f"kept factor ({KEPT_FACTOR_STEPS} steps), dt_1e-6: {cpu * 1e6:.3f} µs/step, "
        f"max |Δz_w| {out['kept_factor_err_nm']:.3g} nm, max relative "
        f"{out['kept_factor_max_rel']:.2g} against exact Newton"
    )
    return out


def numpy_figures(
    config: BenchConfig, session: Session, load: BlockLoad, log: Callable[[str], None]
) -> dict[str, float]:
    """The numpy reference on the first steps at dt = 1e-6, and the fast path's agreement."""
    n = config.reference_steps
    c0 = time.thread_time()
    _, q_ref, _ = trajectory(ReferenceBackend(session.model), session, load, 1e-6, n, 1)
    us = (time.thread_time() - c0) / n * 1e6
    _, q_fast, _ = trajectory(session.backend, session, load, 1e-6, n, 1)
    out = {"us_per_step_numpy": us, "numpy_max_rel": max_relative(q_fast, q_ref)}
    log(f"numpy reference: {us:.1f} µs/step; the fast path agrees to {out['numpy_max_rel']:.2g}")
    return out


def solve_ivp_figures(
    config: BenchConfig, runs: Runs, log: Callable[[str], None]
) -> dict[str, float]:
    """Radau and LSODA (rtol 1e-8) against the fast path at dt = 1e-6 over the same interval;
    and LSODA loosened (rtol 1e-4, about the error of dt = 1e-5) against the fast path there."""
    session, _, t6, q6 = runs[1e-6]
    backend = session.backend
    assert isinstance(backend, FastBackend)  # scenario's: its compiled F_c and Jacobian
    n = int(round(config.ivp_duration / 1e-5))
    t_eval = t6[:n]
    out: dict[str, float] = {}
    for method, rtol, key in (
        ("Radau", 1e-8, "radau"),
        ("LSODA", 1e-8, "lsoda"),
        ("LSODA", 1e-4, "lsoda_coarse"),
    ):
        z, cpu, nfev = solve_ivp_run(method, backend, session, t_eval, rtol=rtol)
        out[f"solve_ivp_{key}_s"] = cpu
        out[f"solve_ivp_{key}_err_nm"] = float(np.max(np.abs(z - q6[:n, 2]))) * 1e9
        out[f"solve_ivp_{key}_nfev"] = nfev
        log(
            f"solve_ivp {method} rtol {rtol:g}: {cpu:.3f} s CPU for {t_eval[-1]:.3g} s "
            f"simulated, {nfev} right-hand sides, max |Δz_w| {out[f'solve_ivp_{key}_err_nm']:.3g}"
            f" nm against the fast path at dt = 1e-6"
        )
    return out


def process_figures(config: BenchConfig) -> dict[str, float]:
    """Cold and warm start, and the memory of a long run, each in fresh processes."""
    cold, warm = start_times()
    mem = memory_run(config.memory_duration, config.memory_dt)
    return {
        "cold_start_s": cold,
        "warm_start_s": warm,
        "peak_rss_mb": mem["peak_rss_mb"],
        "rss_growth_mb": mem["rss_last_s_mb"] - mem["rss_first_s_mb"],
        "memory_run_s": config.memory_duration,
        "memory_run_dt": config.memory_dt,
    }


def drive_figures(config: BenchConfig, log: Callable[[str], None]) -> dict[str, float]:
    """Step cost of the two drive models at the node's Newmark step and Newton factor
    (config/feed_axis.yaml model.integrator): the kernel alone (blocks of BLOCK_STEPS, 10 DOFs
    against 8) and a whole Session period by period (1 kHz output; servo mode adds the cascade
    at servo.cycle, the cycles of a period in one compiled call); the target of issue 20 is
    servo ≤ 1.3 × kinematic."""
    node = node_model_overrides()
    dt, refresh = node["integrator.dt"], node.get("integrator.tangent_refresh", 0)
    out: dict[str, float] = {}
    n_steps = int(round(config.duration / dt))
    for drive in ("kinematic", "servo"):
        session, load = scenario(dt, drive, refresh)
        if drive == "servo":  # the motor holds the constant load: the axis stays put
            constants = session.model.drive
            assert constants is not None  # drive.model = servo
            load = dataclasses.replace(load, motor_torque=-constants.lead_per_rad * FORCE_Z)
        cpu, _ = time_fast(session.backend, session, load, dt, n_steps)
        out[f"us_per_step_kernel_{drive}"] = cpu * 1e6
        periods = max(1, int(round(config.duration / session.output_period)))
        session.advance(1)  # compiled and warm
        cpu, _ = _best_time(functools.partial(session.advance, periods), repeats=3)
        out[f"us_per_step_session_{drive}"] = cpu / (periods * session.steps_per_output) * 1e6
        log(
            f"drive.model = {drive}, the node's dt {dt:g} s: kernel "
            f"{out[f'us_per_step_kernel_{drive}']:.3f} µs/step, session "
            f"{out[f'us_per_step_session_{drive}']:.3f} µs/step"
        )
        out[f"us_per_period_session_{drive}"] = cpu / periods * 1e6
    for part in ("kernel", "session"):
        out[f"servo_over_kinematic_{part}"] = (
            out[f"us_per_step_{part}_servo"] / out[f"us_per_step_{part}_kinematic"]
        )
    # what the node's step saves: the servo session's output period at dt = 1e-5, exact Newton
    fine, _ = scenario(1e-5, "servo")
    periods = max(1, int(round(config.duration / fine.output_period)))
    fine.advance(1)
    cpu, _ = _best_time(functools.partial(fine.advance, periods), repeats=3)
    out["us_per_period_session_servo_dt_1e-5"] = cpu / periods * 1e6
    out["node_step_over_dt_1e-5_session"] = (
        out["us_per_period_session_servo"] / out["us_per_period_session_servo_dt_1e-5"]
    )
    log(
        f"servo session per 1 ms output period: {out['us_per_period_session_servo']:.0f} µs at "
        f"the node's step, {out['us_per_period_session_servo_dt_1e-5']:.0f} µs at dt 1e-5 s "
        f"({out['node_step_over_dt_1e-5_session']:.2f}×)"
    )
    return out


def run_benchmark(config: BenchConfig, log: Callable[[str], None] = print) -> dict[str, float]:
    """Every figure of the benchmark, as a flat dict (the JSON line)."""
    out, runs = fast_figures(config, log)
    out.update(imperfection_figures(config, out["us_per_step"], log))
    out.update(drive_figures(config, log))
    session, load, _, q6 = runs[1e-6]
    out.update(kept_factor_figures(config, session, load, q6, log))
    out.update(numpy_figures(config, session, load, log))
    out["speedup_vs_numpy"] = out["us_per_step_numpy"] / out["us_per_step"]
    out.update(solve_ivp_figures(config, runs, log))
    # the same simulated interval: at dt = 1e-6 against rtol 1e-8, at dt = 1e-5 against 1e-4
    steps = round(config.ivp_duration / 1e-6)
    out["speedup_vs_solve_ivp"] = min(out["solve_ivp_radau_s"], out["solve_ivp_lsoda_s"]) / (
        out["us_per_step"] * 1e-6 * steps
    )
    out["speedup_vs_solve_ivp_dt_1e-5"] = out["solve_ivp_lsoda_coarse_s"] / (
        out["us_per_step_dt_1e-5"] * 1e-6 * steps / 10
    )
    out.update(process_figures(config))
    out["duration_s"] = config.duration
    return out


def table(figures: dict[str, float]) -> str:
    """The figures as an aligned two-column table."""
    width = max(len(k) for k in figures)
    return "\n".join(f"{k:<{width}}  {v:.6g}" for k, v in figures.items())


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    parser = argparse.ArgumentParser(
        prog="ballscrew-bench [model]",
        description="Fast path vs numpy reference vs solve_ivp on the 600 rpm, 5000 N + "
        "5000 N sin(100 t) scenario; prints a table, then one JSON line.",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="short intervals: proves the benchmark works (CI), in well under "
        "2 minutes; its figures are rough",
    )
    args = parser.parse_args(argv)
    config = QUICK if args.quick else FULL
    try:
        figures = run_benchmark(config, log=lambda line: print(line, file=sys.stderr))
    except subprocess.CalledProcessError as exc:
        last = (exc.stderr or "").strip().splitlines()[-1:] or ["no message"]
        print(
            f"ballscrew-bench: a measuring process failed (exit {exc.returncode}): {last[0]}",
            file=sys.stderr,
        )
        return 1
    except (ConvergenceError, RuntimeError) as exc:
        print(f"ballscrew-bench: {exc}", file=sys.stderr)
        return 1
    print(table(figures))
    print(json.dumps({"quick": args.quick, **figures}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
