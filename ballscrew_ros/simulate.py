# SPDX-License-Identifier: Apache-2.0
"""Offline runs of the model: a scenario (feed, loads, position, duration) through a Session,
and the summary figures the simulator prints. No ROS, no files (cli/sim.py writes them)."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ballscrew_ros.axis.cascade import CascadeSettings
from ballscrew_ros.model.build import DOF_NAMES, preload_summary
from ballscrew_ros.model.drive import DRIVE_DOF_NAMES, motor_current
from ballscrew_ros.model.frequencies import CharacteristicFrequencies, characteristic_frequencies
from ballscrew_ros.node_settings import (
    NodeValues,
    axial_weight,
    cascade_overrides,
    drive_period,
    offline_defaults,
)
from ballscrew_ros.operating_point import (
    DEFAULT_POSITION,
    EXCITATION_KEYS,
    FEED_KEYS,
    LOAD_KEYS,
    MAX_FEED_M_S,
    Load,
    OperatingPoint,
    checked_feed,
)
from ballscrew_ros.params import (
    Integrator,
    ModelParams,
    ParameterError,
    check_typed,
    default_params,
)
from ballscrew_ros.schema import check_fields, flatten, param, spec_field, spec_of
from ballscrew_ros.servo import ServoLimits
from ballscrew_ros.session import (
    MAX_SAMPLE_BYTES,
    MAX_STEPS,
    SAMPLE_ROW_BYTES,
    AxisCommand,
    Samples,
    Session,
    default_limits,
)
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND

#: share of the run discarded as the start-up transient before the steady-state figures
TRANSIENT_SHARE = 0.2
#: output sample period when none is given (10 kHz: well above the 2400 rad/s axial mode)
DEFAULT_OUTPUT_PERIOD = 1e-4


@dataclass(frozen=True)
class Scenario:
    """One offline run (SI units): constant feed, constant + harmonic worktable load."""

    feed_velocity: float = 0.0  # m/s
    load: Load = Load()  # F_0 + A sin ωt on the worktable
    position: float = DEFAULT_POSITION  # ξ at the start
    duration: float = 0.05  # s
    output_period: float | None = None  # s; None = DEFAULT_OUTPUT_PERIOD
    fixed_position: bool = False  # hold ξ (the paper) instead of following travel
    params: ModelParams = field(default_factory=default_params)
    #: the drive's cascade servo in drive.model = servo (None: the node's servo.*)
    cascade: CascadeSettings | None = None
    #: the servo limits (None: the node's shipped limits.*, servo.*; session.default_limits)
    limits: ServoLimits | None = None
    #: the table's weight along the screw [N] on F_0 (the node's axis.gravity_axial; Session)
    axial_weight: float = 0.0

    def command(self) -> AxisCommand:
        """The command the run holds from t = 0."""
        return AxisCommand(feed_velocity=self.feed_velocity, load=self.load)

    def check(self) -> None:
        """What the Session does not check itself (it checks the command and the position)."""
        self.command().check()
        if not self.duration > 0.0 or not math.isfinite(self.duration):
            raise ParameterError(f"duration = {self.duration:g} s must be > 0 and finite")
        if abs(self.feed_velocity) > MAX_FEED_M_S:
            raise ParameterError(
                f"feed velocity = {self.feed_velocity:g} m/s is out of range "
                f"[{-MAX_FEED_M_S:g}, {MAX_FEED_M_S:g}] m/s"
            )
        self._check_size()

    @property
    def sample_period(self) -> float:
        """The output period asked for (the Session rounds it to whole steps); by default
        about DEFAULT_OUTPUT_PERIOD in whole Newmark steps, in servo mode whole drive cycles."""
        step = drive_period(self.params, self.cascade)
        return self.output_period or step * max(1, round(DEFAULT_OUTPUT_PERIOD / step))

    def _check_size(self) -> None:
        """Refuse, before anything is allocated, a run too large to hold or to finish."""
        period, dt = self.sample_period, self.params.integrator.dt
        rows = self.duration / period
        size = rows * SAMPLE_ROW_BYTES
        if size > MAX_SAMPLE_BYTES:
            raise ParameterError(
                f"duration = {self.duration:g} s at an output period of {period:g} s is "
                f"{rows:.3g} samples ({size / 2**30:.3g} GiB); at most "
                f"{MAX_SAMPLE_BYTES / 2**30:g} GiB are kept: shorten the duration or raise "
                "the output period"
            )
        steps = self.duration / dt
        if steps > MAX_STEPS:
            raise ParameterError(
                f"duration = {self.duration:g} s at integrator.dt = {dt:g} s is {steps:.3g} "
                f"Newmark steps (at most {MAX_STEPS:.0e}): shorten the duration or raise dt"
            )


@dataclass(frozen=True)
class ScenarioRun:
    """The keys of a scenario file that are neither the operating point nor the load."""

    duration: float = param(0.0, lo_open=True, unit="s", doc="simulated time")
    dt: float = spec_field(spec_of(Integrator, "dt"))
    output_period: float | None = param(0.0, 1.0, lo_open=True, unit="s")
    fixed_position: bool = param(doc="hold ξ (the paper) instead of following the travel")


#: the schema of each value a scenario file gives at its top level
SCENARIO_SCHEMA: dict[str, type] = {
    **{f.name: cls for cls in (OperatingPoint, ScenarioRun) for f in dataclasses.fields(cls)},
    "force": Load,
}
SCENARIO_KEYS = (*SCENARIO_SCHEMA, "excitation", "params")


def checked_scenario_values(values: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The operating point, load and run values of a scenario (flat: ``amplitude``, ``omega``
    beside ``force``; None = not given), each checked against its Spec and taken as it is
    typed: ``"0.01"`` is no duration, ``"no"`` no bool, ``"500"`` no force."""
    given = {k: v for k, v in values.items() if v is not None}
    out: dict[str, Any] = {}
    for key, value in given.items():
        cls = SCENARIO_SCHEMA.get(key, Load)
        prefix = f"{where}excitation." if key in EXCITATION_KEYS else where
        out.update(
            check_fields(
                cls, {key: value}, prefix, ParameterError, parse_text=False, what="scenario key"
            )
        )
    return out


def scenario_from_mapping(data: Mapping[str, Any], source: str = "scenario") -> dict[str, Any]:
    """Scenario YAML → keyword values, every name and value checked against the schema; an
    empty file is an error, as an empty parameter file is (its values were meant to be used)."""
    if not data:
        raise ParameterError(
            f"{source}: no scenario given (the file is empty); name no file to run with the "
            "defaults and the flags"
        )
    unknown = sorted(set(data) - set(SCENARIO_KEYS) - {"ballscrew"}, key=str)
    if unknown:
        raise ParameterError(
            f"{source}: {unknown[0]}: unknown scenario key (known: {', '.join(SCENARIO_KEYS)})"
        )
    flat: dict[str, Any] = {k: data[k] for k in SCENARIO_SCHEMA if k in data}
    if "excitation" in data:
        exc = data["excitation"]
        if not isinstance(exc, Mapping) or set(exc) - set(EXCITATION_KEYS):
            raise ParameterError(
                f"{source}: excitation: expected {{amplitude: [x, y, z], omega}}, got {exc!r}"
            )
        flat.update(exc)
    out = checked_scenario_values(flat, f"{source}: ")
    for key in ("params", "ballscrew"):
        if key in data:
            out["params"] = data[key]
            if isinstance(data[key], Mapping):  # named by the file; build_scenario checks again
                check_typed(
                    flatten(data[key], f"{source}: {key}", ParameterError), f"{source}: {key}."
                )
    return out


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    samples: Samples
    steps: int
    wall_s: float
    frequencies: CharacteristicFrequencies  # the screw's lines at the scenario's feed
    backend: str

    @property
    def ball_passage_hz(self) -> float:
        """f_bp, the passage over a nut point (the line the perfect screw shows)."""
        return self.frequencies.nut_passage_hz


def run_scenario(
    scenario: Scenario,
    backend: str = DEFAULT_BACKEND,
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run the scenario from the static equilibrium under its constant load, at speed."""
    scenario.check()
    p = scenario.params
    start = time.perf_counter()
    session = Session(
        p,
        position=scenario.position,
        output_period=scenario.sample_period,
        backend=backend,
        command=scenario.command(),
        fixed_position=scenario.fixed_position,
        limits=scenario.limits,
        axial_weight=scenario.axial_weight,
        cascade=scenario.cascade,
    )
    n_out = max(1, int(round(scenario.duration / session.output_period)))
    chunk = max(1, n_out // 100)
    parts = []
    done = 0
    while done < n_out:
        n = min(chunk, n_out - done)
        parts.append(session.advance(n))
        done += n
        if progress:
            progress(done / n_out)
    wall = time.perf_counter() - start
    return RunResult(
        scenario=scenario,
        samples=Samples.concat(parts),
        steps=n_out * session.steps_per_output,
        wall_s=wall,
        frequencies=characteristic_frequencies(session.model, scenario.feed_velocity),
        backend=session.backend.name,
    )


def dominant_frequency(x: np.ndarray, rate: float, lo: float, hi: float) -> float:
    """Frequency of the largest periodogram line in [lo, hi] Hz, refined to well below one bin
    by maximising |Σ x e^{−2πift}| (Hann window, mean removed)."""
    x = np.asarray(x, float) - np.mean(x)
    t = np.arange(x.size) / rate
    win = np.hanning(x.size)

    def power(f: float) -> float:
        return float(abs(np.sum(win * x * np.exp(-2j * np.pi * f * t))))

    grid = np.linspace(lo, hi, 400)
    best = grid[int(np.argmax([power(f) for f in grid]))]
    step = grid[1] - grid[0]
    a, b = best - step, best + step
    golden = (math.sqrt(5) - 1) / 2
    for _ in range(60):  # golden-section search on the refined bracket
        c, d = b - golden * (b - a), a + golden * (b - a)
        if power(c) > power(d):
            b = d
        else:
            a = c
    return float(0.5 * (a + b))


def without_harmonics(x: np.ndarray, phase: np.ndarray, orders: int = 8) -> np.ndarray:
    """x less its least-squares fit of sin/cos(k·phase), k = 1…orders: takes the forced
    response to a harmonic load out, so the ball-passage line can be found in what is left."""
    basis = np.column_stack(
        [np.ones_like(phase)]
        + [f(k * phase) for k in range(1, orders + 1) for f in (np.sin, np.cos)]
    )
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    residual: np.ndarray = x - basis @ coef
    return residual


def steady_window(samples: Samples, period: float) -> slice:
    """The last whole number of periods after the transient share; the whole rest if shorter."""
    t = samples.t
    t0 = t[0] + TRANSIENT_SHARE * (t[-1] - t[0])
    available = t[-1] - t0
    if period > 0 and math.isfinite(period) and available >= period:
        t0 = t[-1] - math.floor(available / period) * period
    return slice(int(np.searchsorted(t, t0 - 1e-12)), t.size)


def summarize(result: RunResult) -> dict[str, Any]:
    """The JSON summary of a run (µm at this edge; the rest SI)."""
    s = result.samples
    f_bp = result.ball_passage_hz
    window = steady_window(s, 1.0 / f_bp if f_bp > 0 else math.inf)
    z = s.q[window, 2]
    sc = result.scenario
    z_passage = without_harmonics(z, sc.load.omega * s.t[window]) if sc.load.harmonic else z
    rate = 1.0 / float(np.median(np.diff(s.t))) if len(s) > 1 else 0.0
    periods = (s.t[-1] - s.t[window.start]) * f_bp if f_bp > 0 else 0.0
    measured = (
        dominant_frequency(z_passage, rate, 0.5 * f_bp, 1.5 * f_bp)
        if f_bp > 0 and periods >= 2 and z.size > 16
        else None
    )
    loaded = s.loaded_balls.sum(axis=1)
    simulated = s.t[-1] if len(s) else 0.0
    return {
        "mean_z_um": float(np.mean(z) * 1e6),
        "p2p_z_um": float(np.ptp(z) * 1e6),
        "ball_passage_hz": f_bp,
        "ball_passage_hz_measured": measured,
        "characteristic_hz": result.frequencies.as_dict(),
        "steady_periods": round(periods, 3),
        "loaded_balls_min": int(loaded.min()),
        "loaded_balls_max": int(loaded.max()),
        "loaded_balls_left": [int(s.loaded_balls[:, 0].min()), int(s.loaded_balls[:, 0].max())],
        "loaded_balls_right": [int(s.loaded_balls[:, 1].min()), int(s.loaded_balls[:, 1].max())],
        "steps": result.steps,
        "simulated_s": float(simulated),
        "wall_s": round(result.wall_s, 3),
        "rtf": float(simulated / result.wall_s) if result.wall_s > 0 else None,
        "backend": result.backend,
        "dt": result.scenario.params.integrator.dt,
    }


def static_summary(
    params: ModelParams,
    position: float,
    force: tuple[float, float, float],
    cascade: CascadeSettings | None = None,
    axial_weight: float = 0.0,
) -> dict[str, Any]:
    """The static equilibrium at ξ under F_0 (ball phase 0) and the table's weight along the
    screw ``axial_weight`` [N]: displacements in µm (µrad); in servo mode with the motor held
    at θ_m = 0 (the screw twisted by the load)."""
    session = Session(
        params,
        position=position,
        output_period=drive_period(params, cascade),
        backend="reference",
        command=AxisCommand(load=Load(force=force)),
        cascade=cascade,
        axial_weight=axial_weight,
    )
    q = session.state.q
    contact = session.backend.contact(q, 0.0, 0.0, session.origin)
    out: dict[str, Any] = {"position": position, "force_n": list(force), "z_um": q[2] * 1e6}
    for name, value in zip(DOF_NAMES, q):
        out[f"{name}_{'urad' if name.startswith('theta') else 'um'}"] = float(value * 1e6)
    out.update(
        {
            "loaded_balls": {"left": contact.loaded_balls[0], "right": contact.loaded_balls[1]},
            "axial_load_n": {"left": contact.axial_load[0], "right": contact.axial_load[1]},
            "mean_contact_angle_deg": {
                k: math.degrees(v) for k, v in zip(("left", "right"), contact.mean_contact_angle)
            },
            "preload": preload_summary(session.model),
        }
    )
    return out


#: the drive's columns of a servo-mode run taken from Samples as they are (SI: rad, rad/s, N m,
#: rad/s, 0/1); timeseries_columns adds motor_current and the drive DOFs beside them
DRIVE_COLUMNS = (
    "motor_angle",
    "motor_velocity",
    "motor_torque",
    "velocity_error",
    "torque_saturated",
)


def timeseries_columns(samples: Samples, params: ModelParams) -> dict[str, np.ndarray]:
    """Flat named columns of a run (SI: s, m, m/s, m/s², N, rad, A) for CSV and NPZ, the one
    column set of ballscrew-sim and ballscrew-program. In drive.model = servo also the drive:
    DRIVE_COLUMNS, motor_current = motor_torque / K_t (drive.torque_constant) and the drive
    DOFs θ_m, θ_n (absolute from the start) with the contact DOFs' v_/a_ prefixes; kinematic
    mode has none of them (its motor is no DOF)."""
    servo = params.drive.model == "servo"
    cols: dict[str, np.ndarray] = {
        "t": samples.t,
        "nut_position": samples.nut_position,
        "feed_velocity": samples.feed_velocity,
        "feed_acceleration": samples.feed_acceleration,
    }
    dofs: list[tuple[tuple[str, ...], tuple[np.ndarray, ...]]] = [
        (DOF_NAMES, (samples.q, samples.v, samples.a))
    ]
    if servo:
        dofs.append((DRIVE_DOF_NAMES, (samples.drive_q, samples.drive_v, samples.drive_a)))
    for k, prefix in enumerate(("", "v_", "a_")):
        for names, columns in dofs:
            for i, name in enumerate(names):
                cols[prefix + name] = columns[k][:, i]
    for i, axis in enumerate("xyz"):
        cols[f"contact_force_{axis}"] = samples.contact_force[:, i]
        cols[f"external_force_{axis}"] = samples.external_force[:, i]
    for j, side in enumerate(("left", "right")):
        cols[f"loaded_balls_{side}"] = samples.loaded_balls[:, j]
        cols[f"axial_load_{side}"] = samples.axial_load[:, j]
        cols[f"contact_angle_{side}"] = samples.mean_contact_angle[:, j]
    cols["newton_iterations"] = samples.iterations
    if servo:
        cols.update({name: getattr(samples, name) for name in DRIVE_COLUMNS})
        cols["motor_current"] = motor_current(samples.motor_torque, params.drive.torque_constant)
    return cols


def build_scenario(
    values: Mapping[str, Any],
    overrides: Mapping[str, Any],
    params_file: str | None = None,
    node: NodeValues | None = None,
) -> Scenario:
    """Scenario from merged scenario-file and flag values; ``overrides`` are ``--set`` items
    (model parameters, and the cascade servo's servo.* with drive.model = servo: refused
    without it, as ballscrew-program run does). ``node``: the node parameters the run takes
    (its limits, cascade servo, model.* under the scenario's params and --set, start position,
    the table's weight along the screw; default :func:`node_settings.offline_defaults`)."""
    node = node or offline_defaults()
    tree = values.get("params")
    if tree is not None and not isinstance(tree, Mapping):
        raise ParameterError("scenario: params: expected a mapping of parameter groups")
    flat = flatten(tree or {}, "scenario: params", ParameterError)
    check_typed(flat, "scenario: params.")  # a file's values, not --set texts
    if "dt" in values:
        flat["integrator.dt"] = values["dt"]
    model_set, cascade = cascade_overrides(overrides, node.values)
    flat.update(model_set)
    params = node.load(params_file, flat)
    kw = checked_scenario_values(
        {k: values.get(k) for k in (*SCENARIO_SCHEMA, *EXCITATION_KEYS) if k != "dt"}, "scenario: "
    )
    feeds = [k for k in FEED_KEYS if k in kw]
    if len(feeds) > 1:
        raise ParameterError(
            f"scenario: give one of {', '.join(FEED_KEYS)}, not {', '.join(feeds)}"
        )
    feed = (
        checked_feed(
            f"scenario: {feeds[0]}",
            feeds[0],
            kw.pop(feeds[0]),
            params.geometry.lead,
            ParameterError,
        )
        if feeds
        else 0.0
    )
    load = Load(**{k: kw.pop(k) for k in LOAD_KEYS if k in kw})
    start = Scenario(
        params=params,
        feed_velocity=feed,
        load=load,
        position=node.values["start_position"],
        cascade=cascade(params),
        limits=default_limits(params, node=node.values),
        axial_weight=axial_weight(node.values, params),
    )
    return replace(start, **kw)
