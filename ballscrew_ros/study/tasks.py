# SPDX-License-Identifier: Apache-2.0
"""The work of a study as pure task functions: a task in, a typed result of arrays out.

One sweep in one direction is one task (its points continue from each other, MODEL.md §8); each
case of a study (a parameter value, a load) is its own task. Tasks and results are frozen
dataclasses that pickle to a worker process or a Dask worker; :func:`task_key` hashes what
determines the result (the task, the package version and the physics sources), so results can be
cached. Everything is SI: z_w [m], ω [rad/s], t [s].
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np
from scipy.interpolate import CubicHermiteSpline

import ballscrew_ros
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import ModelParams, to_dict
from ballscrew_ros.session import AxisCommand, Samples, Session
from ballscrew_ros.solvers.modal import linear_modes
from ballscrew_ros.study.spec import Axis, SteadyState, Study

#: bump when the layout of a cached result changes (the physics is covered by PHYSICS_SOURCES)
CACHE_VERSION = 3
#: the sources (relative to the package) whose code determines a result: a change in any of them
#: changes every task key, so changed physics never serves a stale cached curve (a dataset's
#: run too: its task function and the table acceleration it takes)
PHYSICS_SOURCES = (
    "model",
    "solvers",
    "session.py",
    "servo.py",
    "params.py",
    "study/tasks.py",
    "study/dataset_run.py",
    "axis/outputs.py",
)
PACKAGE_ROOT = Path(ballscrew_ros.__file__).resolve().parent
#: DOF index of z_w in q
Z_W = 2
#: harmonics of the load frequency reported for a harmonic time history
HARMONICS = 5


@dataclass(frozen=True)
class SweepTask:
    """A stepped-sine sweep in one direction: ``values`` (ω [rad/s] or A [N]) in sweep order.
    No defaults here: the study file's (spec.py) are the only ones."""

    case: str
    direction: str
    params: ModelParams
    axis: Axis
    load: Load
    variable: str
    values: tuple[float, ...]
    steady: SteadyState
    max_change: float
    min_step: float
    samples_per_period: int
    spectrum_orders: float
    backend: str


@dataclass(frozen=True)
class TimeHistoryTask:
    """A run under a constant and/or harmonic load; ``discard`` seconds of start-up dropped."""

    case: str
    params: ModelParams
    axis: Axis
    load: Load
    duration: float
    discard: float
    output_period: float | None
    backend: str


Task = SweepTask | TimeHistoryTask


@dataclass(frozen=True)
class Linearised:
    """What every result reports of its case: the axial mode linearised at the start."""

    linear_omega: float  # ω_n of the axial (z_w) mode [rad/s]
    modal_damping: float  # its modal damping ratio
    zeta: float  # the damping parameter ζ of the case
    backend: str  # the integrator that ran


@dataclass(frozen=True)
class SweepResult(Linearised):
    """One sweep direction: a row per sweep point, in sweep order."""

    value: np.ndarray  # sweep values (ω [rad/s] or A [N])
    omega: np.ndarray  # excitation ω at each point [rad/s]
    amplitude: np.ndarray  # (max − min)/2 of z_w [m]
    mean: np.ndarray  # mean z_w [m]
    converged: np.ndarray  # the steady-state test passed
    periods: np.ndarray  # excitation periods run
    poincare_z: np.ndarray  # (points, 2·window + 1) once-per-period z_w [m], NaN-padded
    poincare_v: np.ndarray  # the same for ż_w [m/s]
    orders: np.ndarray  # harmonic orders of the spectrum columns
    spectrum: np.ndarray  # (points, orders) amplitude of z_w [m]


@dataclass(frozen=True)
class TimeHistoryResult(Linearised):
    """A time history; the Poincaré points and harmonics only under a harmonic load."""

    t: np.ndarray  # [s]
    q: np.ndarray  # (samples, 8) generalised coordinates [m, rad]
    v_z: np.ndarray  # ż_w [m/s]
    a_z: np.ndarray  # z̈_w [m/s²]
    external_force_z: np.ndarray  # [N]
    axial_load: np.ndarray  # (samples, 2) left, right nut section [N]
    loaded_balls: np.ndarray  # (samples, 2)
    spectrum_omega: np.ndarray  # [rad/s]
    spectrum: np.ndarray  # Hann-windowed amplitude of z_w [m]
    ball_passage_hz: float
    poincare_z: np.ndarray | None = None
    poincare_v: np.ndarray | None = None
    harmonics: np.ndarray | None = None  # amplitude of z_w at 1…HARMONICS × ω [m]


Result = SweepResult | TimeHistoryResult
#: result class by name, as the cache stores it
RESULT_TYPES: dict[str, type[Result]] = {c.__name__: c for c in (SweepResult, TimeHistoryResult)}


class CachedTask(Protocol):
    """What :func:`task_key` and the result cache read of a task (a study's, a dataset's): a
    frozen dataclass with a case label and the model parameters."""

    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    @property
    def case(self) -> str: ...

    @property
    def params(self) -> ModelParams: ...


def task_key(task: CachedTask, sources: str | None = None) -> str:
    """Hash of everything that determines the result: the task (not the label, not the backend:
    the backends agree to 1e-9), the axis defaults its Session takes from the node's file (the
    speed and acceleration limits, the cascade servo: config/feed_axis.yaml ``limits.*``,
    ``servo.*``), the package version and ``sources`` (default: the digest of this package's
    :data:`PHYSICS_SOURCES`)."""
    desc = {
        f.name: getattr(task, f.name)
        for f in dataclasses.fields(task)
        if f.name not in ("case", "backend")
    }
    desc["params"] = to_dict(task.params)
    desc["axis_defaults"] = {
        name: value
        for name, value in node_defaults().items()
        if name.startswith(("limits.", "servo."))
    }
    desc.update(
        type=type(task).__name__,
        version=CACHE_VERSION,
        package=ballscrew_ros.__version__,
        sources=physics_digest() if sources is None else sources,
    )
    text = json.dumps(desc, sort_keys=True, default=_jsonable)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


@functools.cache
def physics_digest() -> str:
    """:func:`source_digest` of this package, once per process."""
    return source_digest(PACKAGE_ROOT)


def source_digest(root: Path) -> str:
    """SHA-256 over the Python sources of :data:`PHYSICS_SOURCES` under the package folder
    ``root`` (path and bytes of each file, in a fixed order)."""
    digest = hashlib.sha256()
    for name in PHYSICS_SOURCES:
        path = root / name
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for file in files:
            digest.update(file.relative_to(root).as_posix().encode() + b"\0")
            digest.update(file.read_bytes() + b"\0")
    return digest.hexdigest()


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return dataclasses.asdict(obj)  # type: ignore[arg-type]
    raise TypeError(f"cannot hash {type(obj).__name__}")


def study_tasks(study: Study) -> list[Task]:
    """The tasks of a study, in the order of its cases (and up before down)."""
    tasks: list[Task] = []
    for case in study.cases:
        if study.sweep is not None:
            sw = study.sweep
            ascending = sw.values(case.grid)
            for direction in sw.directions:
                values = ascending if direction == "up" else ascending[::-1]
                tasks.append(
                    SweepTask(
                        case=case.label,
                        direction=direction,
                        params=case.params,
                        axis=case.axis,
                        load=case.load,
                        variable=sw.variable,
                        values=values,
                        steady=sw.steady,
                        max_change=sw.max_change,
                        min_step=sw.min_step,
                        samples_per_period=sw.samples_per_period,
                        spectrum_orders=sw.spectrum_orders,
                        backend=study.backend,
                    )
                )
        else:
            th = study.time_history
            assert th is not None
            tasks.append(
                TimeHistoryTask(
                    case=case.label,
                    params=case.params,
                    axis=case.axis,
                    load=case.load,
                    duration=th.duration,
                    discard=th.discard,
                    output_period=th.output_period,
                    backend=study.backend,
                )
            )
    return tasks


def run_task(task: Task) -> Result:
    """Compute one task (in whatever process runs it)."""
    if isinstance(task, SweepTask):
        return run_sweep(task)
    return run_time_history(task)


# -- shared pieces --------------------------------------------------------------------------
def _command(axis: Axis, load: Load) -> AxisCommand:
    return AxisCommand(feed_velocity=axis.feed_velocity, load=load)


def linear_summary(session: Session) -> tuple[float, float]:
    """(ω_n [rad/s], modal damping ratio) of the axial (z_w) mode linearised at the session's
    current state; MODEL.md §8 asks for the modal ratio next to ζ."""
    state = session.state
    modes = linear_modes(
        session.model,
        session.matrices,
        state.q,
        state.ball_phase,
        distance=state.distance,
        nut_position=state.origin + state.travel,
    )
    mode = modes.dominant_index(Z_W)
    return float(modes.omega[mode]), modes.damping_ratio(mode, session.matrices.damping)


def half_amplitude(z: np.ndarray) -> float:
    """(max − min)/2, each extreme refined by a parabola through its sample and the two
    neighbours (so a few dozen samples per period suffice)."""
    return 0.5 * (_extreme(z) + _extreme(-z))


def _extreme(z: np.ndarray) -> float:
    i = int(np.argmax(z))
    if 0 < i < z.size - 1:
        y0, y1, y2 = z[i - 1], z[i], z[i + 1]
        curvature = y0 - 2.0 * y1 + y2
        if curvature < 0.0:
            return float(y1 - (y2 - y0) ** 2 / (8.0 * curvature))
    return float(z[i])


def poincare_points(
    t: np.ndarray, z: np.ndarray, v: np.ndarray, a: np.ndarray, omega: float, phase_end: float
) -> tuple[np.ndarray, np.ndarray]:
    """(z, v) once per excitation period, where ∫ω dt crosses a multiple of 2π; ``phase_end`` is
    the excitation phase at t[-1]. Cubic Hermite interpolation with the sampled derivatives."""
    phase = phase_end - omega * (t[-1] - t)
    m = np.arange(math.ceil(phase[0] / (2 * math.pi)), math.floor(phase[-1] / (2 * math.pi)) + 1)
    t_m = t[-1] - (phase_end - 2 * math.pi * m) / omega
    return CubicHermiteSpline(t, z, v)(t_m), CubicHermiteSpline(t, v, a)(t_m)


def harmonic_spectrum(t: np.ndarray, z: np.ndarray, omega: float, orders: np.ndarray) -> np.ndarray:
    """One-sided amplitude of z at the frequencies orders·ω (a DFT at exact frequencies; the
    window is a whole number of excitation periods, so integer and half orders fall on bins)."""
    x = z - z.mean()
    basis = np.exp(-1j * omega * np.outer(orders, t - t[0]))
    amp: np.ndarray = 2.0 / z.size * np.abs(basis @ x)
    amp[orders == 0] = abs(float(z.mean()))
    return amp


# -- sweeps ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepPoint:
    """The steady state at one sweep value."""

    omega: float
    amplitude: float  # (max − min)/2 of z_w over the last window [m]
    mean: float  # mean z_w [m]
    converged: bool  # the two last windows agreed within the tolerance
    periods: int  # excitation periods run at this point
    poincare_z: np.ndarray
    poincare_v: np.ndarray
    spectrum: np.ndarray  # at spectrum orders · ω


def steady_point(
    session: Session, command: AxisCommand, steady: SteadyState, orders: np.ndarray
) -> SweepPoint:
    """Run ``command`` from the session's state until the steady-state test passes: discard
    ``discard_periods``, then compare consecutive ``window_periods`` windows of (max − min)/2 of
    z_w until they agree within ``tolerance`` or ``max_periods`` have run."""
    session.set_command(command)
    omega = command.load.omega
    per_period = 2.0 * math.pi / omega / session.output_period  # samples per period
    session.advance(max(1, round(steady.discard_periods * per_period)))
    window = max(2, round(steady.window_periods * per_period))
    periods = steady.discard_periods + steady.window_periods
    prev = session.advance(window)
    while True:
        cur = session.advance(window)
        periods += steady.window_periods
        a_prev, a_cur = half_amplitude(prev.q[:, Z_W]), half_amplitude(cur.q[:, Z_W])
        converged = abs(a_cur - a_prev) <= steady.tolerance * max(a_cur, 1e-15)
        if converged or periods + steady.window_periods > steady.max_periods:
            break
        prev = cur
    both = Samples.concat([prev, cur])
    t, z, v = both.t, both.q[:, Z_W], both.v[:, Z_W]
    pz, pv = poincare_points(t, z, v, both.a[:, Z_W], omega, session.state.excitation_phase)
    return SweepPoint(
        omega=omega,
        amplitude=a_cur,
        mean=float(cur.q[:, Z_W].mean()),
        converged=converged,
        periods=periods,
        poincare_z=pz,
        poincare_v=pv,
        spectrum=harmonic_spectrum(t, z, omega, orders),
    )


def run_sweep(task: SweepTask) -> SweepResult:
    """The stepped-sine sweep of MODEL.md §8: each point continues from the previous point's
    state; where |ΔA|/A between neighbours exceeds ``max_change`` a midpoint is inserted (down to
    ``min_step``) and the point is recomputed from the previous state."""
    p = task.params
    dt = p.integrator.dt
    omegas = task.values if task.variable == "omega" else (task.load.omega,)
    steps = max(1, int(2.0 * math.pi / max(omegas) / (task.samples_per_period * dt)))

    def command(value: float) -> AxisCommand:  # the variable is omega or the axial amplitude
        return _command(task.axis, task.load.with_axial(task.variable, value))

    session = Session(
        p,
        position=task.axis.position,
        output_period=steps * dt,
        backend=task.backend,
        command=command(task.values[0]),
        fixed_position=True,
    )
    omega_n, modal_damping = linear_summary(session)
    n_bins = int(round(task.spectrum_orders * 2 * task.steady.window_periods))
    orders = np.arange(n_bins + 1) / (2.0 * task.steady.window_periods)
    points: list[SweepPoint] = []
    values: list[float] = []
    pending = list(task.values)
    state = session.state
    while pending:
        value = pending[0]
        session.state = state
        point = steady_point(session, command(value), task.steady, orders)
        if points and task.max_change > 0 and abs(value - values[-1]) >= 2 * task.min_step:
            change = abs(point.amplitude - points[-1].amplitude) / max(
                point.amplitude, points[-1].amplitude, 1e-15
            )
            if change > task.max_change:
                pending.insert(0, 0.5 * (value + values[-1]))
                continue
        points.append(point)
        values.append(value)
        state = session.state
        pending.pop(0)
    n_poincare = 2 * task.steady.window_periods + 1
    return SweepResult(
        value=np.array(values),
        omega=np.array([pt.omega for pt in points]),
        amplitude=np.array([pt.amplitude for pt in points]),
        mean=np.array([pt.mean for pt in points]),
        converged=np.array([pt.converged for pt in points]),
        periods=np.array([pt.periods for pt in points]),
        poincare_z=_padded([pt.poincare_z for pt in points], n_poincare),
        poincare_v=_padded([pt.poincare_v for pt in points], n_poincare),
        orders=orders,
        spectrum=np.array([pt.spectrum for pt in points]),
        linear_omega=omega_n,
        modal_damping=modal_damping,
        zeta=p.damping.zeta,
        backend=session.backend.name,
    )


def _padded(rows: list[np.ndarray], width: int) -> np.ndarray:
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        out[i, : min(width, r.size)] = r[:width]
    return out


# -- time histories -------------------------------------------------------------------------
def run_time_history(task: TimeHistoryTask) -> TimeHistoryResult:
    """z_w and the contact state over ``duration`` after ``discard``; Poincaré points and the
    response spectrum when the load is harmonic."""
    p = task.params
    out_period = task.output_period or p.integrator.dt
    session = Session(
        p,
        position=task.axis.position,
        output_period=out_period,
        backend=task.backend,
        command=_command(task.axis, task.load),
        fixed_position=True,
    )
    omega_n, modal_damping = linear_summary(session)
    if task.discard > 0:
        session.advance(max(1, round(task.discard / session.output_period)))
    s = session.advance(max(2, round(task.duration / session.output_period)))
    z, v = s.q[:, Z_W], s.v[:, Z_W]
    window = np.hanning(z.size)
    spec = np.abs(np.fft.rfft((z - z.mean()) * window)) * 2.0 / window.sum()
    freq = 2.0 * math.pi * np.fft.rfftfreq(z.size, session.output_period)
    poincare_z = poincare_v = harmonics = None
    if task.load.harmonic:
        poincare_z, poincare_v = poincare_points(
            s.t, z, v, s.a[:, Z_W], task.load.omega, session.state.excitation_phase
        )
        # exact harmonics 1…5 of ω (the window should span whole load periods)
        harmonics = harmonic_spectrum(s.t, z, task.load.omega, np.arange(1.0, HARMONICS + 1))
    return TimeHistoryResult(
        t=s.t,
        q=s.q,
        v_z=v,
        a_z=s.a[:, Z_W],
        external_force_z=s.external_force[:, 2],
        axial_load=s.axial_load,
        loaded_balls=s.loaded_balls,
        spectrum_omega=freq,
        spectrum=spec,
        ball_passage_hz=session.model.ball_passage_hz(task.axis.feed_velocity),
        linear_omega=omega_n,
        modal_damping=modal_damping,
        zeta=p.damping.zeta,
        backend=session.backend.name,
        poincare_z=poincare_z,
        poincare_v=poincare_v,
        harmonics=harmonics,
    )
