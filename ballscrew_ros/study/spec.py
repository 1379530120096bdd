# SPDX-License-Identifier: Apache-2.0
"""The study file: a YAML description of a dynamic study, read into validated dataclasses.

A study is one *kind* of computation (stepped-sine ``sweep`` or ``time_history``) repeated over
*cases*: each case is the base model, axis and load with a few keys changed, and the cases are
drawn as overlaid curves. The operating point and load use the vocabulary of the scenario files
(:mod:`ballscrew_ros.operating_point`): the feed as one of ``axis.rpm``, ``axis.feed_mm_min``,
``axis.feed_m_s`` (``axis.screw_speed_rpm`` is the older name of ``axis.rpm``), the axial load as
``load.force``, ``load.amplitude``, ``load.omega`` [N, rad/s] (read into the z component of the
one :class:`~ballscrew_ros.operating_point.Load`). Other keys are SI. Every error
is a :class:`StudyError` whose message names the file and the key.

```yaml
name: amplitude_frequency_load
kind: sweep                      # sweep | time_history
model: {integrator: {dt: 1.0e-5}}   # a partial parameter tree (config/ballscrew.yaml)
axis: {position: 0.5, rpm: 600}
load: {force: 0.0, amplitude: 3000.0, omega: 100.0}   # F_z, A_z [N], ω [rad/s]
vary: {key: load.amplitude, values: [1000, 3000, 5000]}   # or cases: [{label, set: {...}}]
sweep: {variable: omega, start: 2000, stop: 2800, step: 50, directions: [up, down]}
```
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.operating_point import (
    DEFAULT_POSITION,
    FEED_KEYS,
    LOAD_KEYS,
    Load,
    OperatingPoint,
    axial_load,
    checked_feed,
)
from ballscrew_ros.params import ModelParams, ParameterError, check_typed, load_params, read_yaml
from ballscrew_ros.schema import (
    SPEC,
    check_choice,
    check_fields,
    check_spec,
    flatten,
    param,
    spec_field,
    spec_of,
)
from ballscrew_ros.solvers.backend import BACKENDS, DEFAULT_BACKEND
from ballscrew_ros.study.defaults import file_defaults

KINDS = ("sweep", "time_history")
DIRECTIONS = ("up", "down")
SWEEP_VARIABLES = ("omega", "amplitude")
#: groups a case may change besides the model's own parameter groups
STUDY_GROUPS = ("axis", "load", "sweep")
#: sweep keys a case may change (its own frequency or load range)
CASE_SWEEP_KEYS = ("start", "stop", "step")


class StudyError(BallscrewError, ValueError):
    """A study file is missing, malformed, or has a key that is unknown or out of range."""


@dataclass(frozen=True)
class Axis:
    """Operating point: ξ (held fixed, as the paper does) and the feed velocity [m/s] (a file
    gives it as one of FEED_KEYS; by default a screw speed, so that it follows the lead)."""

    position: float = spec_field(spec_of(OperatingPoint, "position"))
    feed_velocity: float = spec_field(spec_of(OperatingPoint, "feed_m_s"))


@dataclass(frozen=True)
class Grid:
    """start … stop in steps of step, both ends included (either order; sweeps run both
    ways through ``Sweep.directions``)."""

    start: float = param(0.0, doc="the variable's first value (rad/s or N)")
    stop: float = param(0.0, doc="its last value")
    step: float = param(0.0, lo_open=True, doc="the spacing")

    def values(self) -> tuple[float, ...]:
        lo, hi = sorted((self.start, self.stop))
        n = int(math.floor((hi - lo) / self.step + 1e-9))
        vals = [lo + i * self.step for i in range(n + 1)]
        if hi - vals[-1] > 1e-9 * max(1.0, abs(hi)):
            vals.append(hi)
        return tuple(vals)


@dataclass(frozen=True)
class SteadyState:
    """The steady-state test of MODEL.md §8: discard, then compare consecutive windows."""

    discard_periods: int = param(1, 1e6, doc="excitation periods dropped at each point")
    window_periods: int = param(1, 1e6, doc="periods of each window compared")
    tolerance: float = param(
        0.0, 1.0, lo_open=True, doc="(max − min)/2 of z_w of consecutive windows agrees within it"
    )
    max_periods: int = param(1, 1e6, doc="a point ends here, converged or not")


@dataclass(frozen=True)
class Sweep:
    """A stepped-sine sweep of ``variable`` (ω [rad/s] or the load amplitude A [N])."""

    grid: Grid
    refine: tuple[Grid, ...]  # finer grids near the expected peak
    directions: tuple[str, ...]  # of DIRECTIONS; each one task, a continuation
    steady: SteadyState  # the file's steady_state
    variable: str = param(choices=SWEEP_VARIABLES, doc="ω [rad/s] or the load amplitude A [N]")
    max_change: float = param(0.0, 10.0, doc="> 0: insert points where |ΔA|/A exceeds it")
    min_step: float = param(0.0, lo_open=True, doc="… down to this spacing (the variable's unit)")
    samples_per_period: int = param(8, 10000, doc="output samples per excitation period")
    spectrum_orders: float = param(1.0, 50.0, doc="waterfall up to this multiple of ω")

    def values(self, grid: Grid | None = None) -> tuple[float, ...]:
        """The merged grid, ascending."""
        merged = set((grid or self.grid).values())
        lo, hi = min(merged), max(merged)
        for band in self.refine:
            merged.update(v for v in band.values() if lo <= v <= hi)
        return tuple(sorted(merged))


@dataclass(frozen=True)
class TimeHistory:
    """A run of ``duration`` seconds after ``discard`` seconds of start-up, sampled every
    ``output_period`` (None: every step)."""

    duration: float = param(0.0, 100.0, lo_open=True, unit="s", doc="time recorded")
    discard: float = param(0.0, 100.0, unit="s", doc="start-up dropped before it")
    output_period: float | None = param(0.0, 1.0, lo_open=True, unit="s", doc="null: every step")


@dataclass(frozen=True)
class Case:
    """One curve of the study: its label, the model parameters and its operating point."""

    label: str
    params: ModelParams
    model_overrides: tuple[tuple[str, Any], ...]  # dotted keys over the defaults (for hashing)
    axis: Axis
    load: Load
    grid: Grid | None = None  # the case's own sweep range, if it has one
    value: Any = None  # the value of the study's ``vary.key`` for this case


@dataclass(frozen=True)
class Study:
    name: str
    kind: str
    cases: tuple[Case, ...]
    description: str
    sweep: Sweep | None
    time_history: TimeHistory | None
    vary_key: str  # the parameter the cases differ in (for bifurcation plots); "" for none
    #: default solvers.backend.DEFAULT_BACKEND, every run's (not the study defaults file's)
    backend: str = param(choices=BACKENDS, doc="the solver (the backends agree to 1e-9)")


# -- small checked readers ------------------------------------------------------------------
def checked_mapping(
    where: str, value: Any, known: tuple[str, ...], error: type[StudyError] = StudyError
) -> Mapping[str, Any]:
    """``value`` as a mapping with only ``known`` keys (a study's, or a dataset's, section)."""
    if not isinstance(value, Mapping):
        raise error(f"{where}: expected a mapping, got {value!r}")
    unknown = sorted(set(value) - set(known), key=str)
    if unknown:
        raise error(f"{where}.{unknown[0]}: unknown key (known: {', '.join(known)})")
    return value


def _choice(where: str, value: Any, choices: tuple[str, ...]) -> str:
    return check_choice(where, value, choices, StudyError)


def checked_text(where: str, value: Any, error: type[StudyError] = StudyError) -> str:
    if not isinstance(value, str) or not value.strip():
        raise error(f"{where}: expected a non-empty text, got {value!r}")
    return value.strip()


# -- sections -------------------------------------------------------------------------------
#: ``screw_speed_rpm``: the older name of ``rpm``, kept for existing study files
AXIS_KEYS = ("position", *FEED_KEYS, "screw_speed_rpm")


def _axis_value(where: str, key: str, value: Any, lead: float) -> tuple[str, float]:
    """(Axis field, SI value) of one ``axis`` key."""
    if key == "position":
        return "position", check_spec(where, value, spec_of(OperatingPoint, key), StudyError)
    if key in AXIS_KEYS:
        feed_key = "rpm" if key == "screw_speed_rpm" else key
        return "feed_velocity", checked_feed(where, feed_key, value, lead, StudyError)
    raise StudyError(f"{where}: unknown key (known: {', '.join(AXIS_KEYS)})")


def _load_value(where: str, key: str, value: Any) -> float:
    if key not in LOAD_KEYS:
        raise StudyError(f"{where}: unknown key (known: {', '.join(LOAD_KEYS)})")
    return axial_load(where, key, value, StudyError)


def _grid(where: str, raw: Any) -> Grid:
    data = checked_mapping(where, raw, ("start", "stop", "step"))
    for key in ("start", "stop", "step"):
        if key not in data:
            raise StudyError(f"{where}.{key}: missing")
    grid = Grid(**checked_settings(Grid, data, f"{where}."))
    if len(grid.values()) > 5000:
        raise StudyError(f"{where}: {len(grid.values())} points; at most 5000")
    return grid


SWEEP_KEYS = (
    "variable",
    "start",
    "stop",
    "step",
    "refine",
    "max_change",
    "min_step",
    "directions",
    "steady_state",
    "samples_per_period",
    "spectrum_orders",
)
STEADY_KEYS = tuple(f.name for f in fields(SteadyState))


def checked_settings(
    cls: type, data: Mapping[str, Any], where: str, error: type[StudyError] = StudyError
) -> dict[str, Any]:
    """The ``cls`` fields with a Spec that ``data`` (a file's section over its defaults)
    holds, each checked against it and taken as the file types it."""
    names = {f.name for f in fields(cls) if SPEC in f.metadata}
    return check_fields(
        cls, {k: v for k, v in data.items() if k in names}, where, error, parse_text=False
    )


def _steady(raw: Any) -> SteadyState:
    given = checked_mapping("sweep.steady_state", raw, STEADY_KEYS)
    data = {**file_defaults("sweep")["steady_state"], **given}
    steady = SteadyState(**checked_settings(SteadyState, data, "sweep.steady_state."))
    if steady.max_periods < steady.discard_periods + 2 * steady.window_periods:
        raise StudyError(
            f"sweep.steady_state.max_periods = {steady.max_periods} must be at least "
            "discard_periods + 2 window_periods "
            f"({steady.discard_periods + 2 * steady.window_periods})"
        )
    return steady


def _sweep(raw: Any) -> Sweep:
    data = {**file_defaults("sweep"), **checked_mapping("sweep", raw, SWEEP_KEYS)}
    grid = _grid("sweep", {k: data[k] for k in ("start", "stop", "step") if k in data})
    refine, directions = data["refine"], data["directions"]
    if not isinstance(refine, list):
        raise StudyError(f"sweep.refine: expected a list of {{start, stop, step}}, got {refine!r}")
    if not isinstance(directions, list) or not directions:
        raise StudyError(f"sweep.directions: expected a list of up/down, got {directions!r}")
    sweep = Sweep(
        grid=grid,
        refine=tuple(_grid(f"sweep.refine[{i}]", r) for i, r in enumerate(refine)),
        directions=tuple(
            dict.fromkeys(
                _choice(f"sweep.directions[{i}]", d, DIRECTIONS) for i, d in enumerate(directions)
            )
        ),
        steady=_steady(data["steady_state"]),
        **checked_settings(Sweep, data, "sweep."),
    )
    if sweep.variable == "omega" and min(grid.values()) <= 0.0:
        raise StudyError("sweep.start: the excitation ω must be > 0 rad/s")
    return sweep


def _time_history(raw: Any) -> TimeHistory:
    given = checked_mapping("time_history", raw, tuple(f.name for f in fields(TimeHistory)))
    if "duration" not in given:
        raise StudyError("time_history.duration: missing")
    data = {**file_defaults("time_history"), **given}
    return TimeHistory(**checked_settings(TimeHistory, data, "time_history."))


def axis_defaults() -> dict[str, Any]:
    """A study's ``axis`` when the file leaves it out: ξ shared with the scenarios and the
    default feed key of config/study_defaults.yaml ``axis``."""
    return {"position": DEFAULT_POSITION, **file_defaults("axis")}


def _axis(raw: Any, lead: float) -> Axis:
    """The study's axis: ξ, and the feed of the file's one feed key, else of the default one
    (a screw speed at the base model's lead)."""
    given = checked_mapping("axis", raw, AXIS_KEYS)
    feeds = [key for key in AXIS_KEYS[1:] if key in given]
    if len(feeds) > 1:
        raise StudyError(f"axis: give one of {', '.join(AXIS_KEYS[1:])}, not {', '.join(feeds)}")
    # the file's own feed key stands for the default one
    defaults = {k: v for k, v in axis_defaults().items() if not (feeds and k in AXIS_KEYS[1:])}
    data = {**defaults, **given}
    return Axis(**dict(_axis_value(f"axis.{key}", key, value, lead) for key, value in data.items()))


def checked_model_tree(raw: Any, error: type[StudyError] = StudyError) -> dict[str, Any]:
    """``model:`` as dotted overrides; accepts nested groups or ``group.key`` keys."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise error(f"model: expected a mapping of parameters, got {raw!r}")
    return flatten(raw, "model", error, dotted_ok=True)


def checked_params(
    where: str, overrides: Mapping[str, Any], error: type[StudyError] = StudyError
) -> ModelParams:
    """The defaults with ``overrides`` (dotted keys, a file's typed values)."""
    try:
        check_typed(overrides)  # a file's values, not --set texts
        return load_params(overrides=overrides)
    except ParameterError as exc:
        raise error(f"{where}: {exc}") from None


@dataclass(frozen=True)
class _Base:
    model: dict[str, Any]
    axis: Axis
    load: Load
    grid: Grid | None


def _apply(where: str, base: _Base, changes: Mapping[str, Any], lead: float) -> _Base:
    """The base with ``group.key: value`` changes (axis.*, load.*, sweep.start/stop/step,
    or model parameters)."""
    model, axis, load = dict(base.model), base.axis, base.load
    grid_changes: dict[str, Any] = {}
    for key, value in changes.items():
        at = f"{where}.{key}"
        group, dot, name = str(key).partition(".")
        if not dot or not name:
            raise StudyError(
                f"{at}: expected group.key (e.g. load.amplitude, preload.axial_preload)"
            )
        if group == "axis":
            attr, si = _axis_value(at, name, value, lead)
            axis = replace(axis, **{attr: si})
        elif group == "load":
            load = load.with_axial(name, _load_value(at, name, value))
        elif group == "sweep":
            if name not in CASE_SWEEP_KEYS:
                raise StudyError(
                    f"{at}: a case may change only sweep.{', sweep.'.join(CASE_SWEEP_KEYS)}"
                )
            grid_changes[name] = value
        else:
            model[str(key)] = value
    grid = base.grid
    if grid_changes:
        if grid is None:
            raise StudyError(f"{where}: sweep.* keys need a kind: sweep study")
        merged = {"start": grid.start, "stop": grid.stop, "step": grid.step, **grid_changes}
        grid = _grid(f"{where}.sweep", merged)
    return _Base(model=model, axis=axis, load=load, grid=grid)


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _cases(data: Mapping[str, Any], base: _Base, lead: float) -> tuple[tuple[Case, ...], str]:
    if "vary" in data and "cases" in data:
        raise StudyError("vary, cases: give one of them, not both")
    raw_cases: list[tuple[str, str, Mapping[str, Any], Any]] = []
    vary_key = ""
    if "vary" in data:
        vary = checked_mapping("vary", data["vary"], ("key", "values", "labels"))
        if "key" not in vary or "values" not in vary:
            raise StudyError("vary: needs key and values")
        vary_key = checked_text("vary.key", vary["key"])
        values = vary["values"]
        if not isinstance(values, list) or not values:
            raise StudyError(f"vary.values: expected a non-empty list, got {values!r}")
        labels = vary.get("labels", [f"{vary_key} = {_label(v)}" for v in values])
        if not isinstance(labels, list) or len(labels) != len(values):
            raise StudyError("vary.labels: expected one label per value")
        raw_cases = [
            (f"vary.values[{i}]", str(lab), {vary_key: v}, v)
            for i, (v, lab) in enumerate(zip(values, labels))
        ]
    elif "cases" in data:
        items = data["cases"]
        if not isinstance(items, list) or not items:
            raise StudyError(f"cases: expected a non-empty list, got {items!r}")
        for i, item in enumerate(items):
            item = checked_mapping(f"cases[{i}]", item, ("label", "set"))
            changes = item.get("set", {})
            if not isinstance(changes, Mapping):
                raise StudyError(f"cases[{i}].set: expected a mapping of group.key: value")
            raw_cases.append(
                (
                    f"cases[{i}].set",
                    checked_text(f"cases[{i}].label", item.get("label")),
                    changes,
                    None,
                )
            )
    else:
        raw_cases = [("", "base", {}, None)]
    cases = []
    for where, label, changes, value in raw_cases:
        b = _apply(where, base, changes, lead)
        params = checked_params(where or "model", b.model)
        cases.append(
            Case(
                label=label,
                params=params,
                model_overrides=tuple(sorted(b.model.items())),
                axis=b.axis,
                load=b.load,
                grid=b.grid,
                value=value,
            )
        )
    labels = [c.label for c in cases]
    if len(set(labels)) != len(labels):
        raise StudyError(f"cases: labels must differ, got {labels}")
    return tuple(cases), vary_key


TOP_KEYS = (
    "name",
    "description",
    "kind",
    "model",
    "axis",
    "load",
    "vary",
    "cases",
    "sweep",
    "time_history",
    "backend",
)


def study_from_mapping(data: Any) -> Study:
    """Validate a parsed study file."""
    data = checked_mapping("study", data, TOP_KEYS)
    if "name" not in data:
        raise StudyError("name: missing")
    if "kind" not in data:
        raise StudyError(f"kind: missing (one of {', '.join(KINDS)})")
    kind = _choice("kind", data["kind"], KINDS)
    model = checked_model_tree(data.get("model"))
    lead = checked_params("model", model).geometry.lead
    axis = _axis(data.get("axis", {}), lead)
    load = Load.axial(
        **{
            k: _load_value(f"load.{k}", k, v)
            for k, v in checked_mapping("load", data.get("load", {}), LOAD_KEYS).items()
        }
    )
    sweep = time_history = None
    if kind == "sweep":
        if "sweep" not in data:
            raise StudyError("sweep: missing (a kind: sweep study needs a sweep section)")
        sweep = _sweep(data["sweep"])
    else:
        if "time_history" not in data:
            raise StudyError("time_history: missing (a kind: time_history study needs it)")
        time_history = _time_history(data["time_history"])
    base = _Base(model=model, axis=axis, load=load, grid=sweep.grid if sweep else None)
    cases, vary_key = _cases(data, base, lead)
    for case in cases:
        _check_case(case, sweep, time_history)
    return Study(
        name=checked_text("name", data["name"]),
        kind=kind,
        cases=cases,
        description=str(data.get("description", "")).strip(),
        sweep=sweep,
        time_history=time_history,
        vary_key=vary_key,
        **checked_settings(Study, {"backend": data.get("backend", DEFAULT_BACKEND)}, ""),
    )


def _check_case(case: Case, sweep: Sweep | None, th: TimeHistory | None) -> None:
    dt = case.params.integrator.dt
    where = f"case {case.label!r}"
    if sweep is not None and sweep.variable == "amplitude" and case.load.omega <= 0.0:
        raise StudyError(f"load.omega: {where}: an amplitude sweep needs load.omega > 0")
    if sweep is not None and sweep.variable == "omega" and not any(case.load.amplitude):
        raise StudyError(f"load.amplitude: {where}: a frequency sweep needs a harmonic load")
    if th is not None:
        out = th.output_period or dt
        if abs(out / dt - round(out / dt)) > 1e-6 * out / dt:
            raise StudyError(
                f"time_history.output_period = {out:g} s: {where}: must be a whole "
                f"multiple of integrator.dt = {dt:g} s"
            )


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; every problem is a StudyError naming file and key."""
    try:
        data = read_yaml(path)
    except ParameterError as exc:
        raise StudyError(str(exc)) from None
    try:
        return study_from_mapping(data)
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None
