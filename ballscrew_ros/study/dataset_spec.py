# SPDX-License-Identifier: Apache-2.0
"""The dataset file: a YAML grid of labelled fault runs, read into validated dataclasses.

A dataset is the product of fault kinds × severities × speeds × loads × seeds; each case is
one run of the base model with the case's imperfections, at a constant feed under a constant
axial load. The model and the feed use the study files' vocabulary (:mod:`.spec`); every error
is a :class:`DatasetError` whose message names the file and the key.

```yaml
name: spalls
model: {integrator: {dt: 1.0e-5}}      # a partial parameter tree, as a study's model:
position: 0.5                           # ξ of the nut, held during the run (default 0.5)
duration: 0.5                           # s recorded, after
discard: 0.02                           # s of start-up dropped
output_period: 1.0e-4                   # s between samples (10 kHz; a multiple of dt)
envelope_resolution: 2.5                # Hz, the bin of the envelope-spectrum features
faults:
  - {name: healthy}                     # required: the case every fault is told from
  - name: nut_spall                     # imperfections keys the kind sets ...
    set: {spall_surface: [0], spall_angle: [1.0], spall_length: [1.0e-3]}
    severity_key: spall_depth           # ... and the one its severities scale
    severities: [5.0e-7, 2.0e-6]        # a number each; a list key gets it in every entry
speeds: {rpm: [600, 1200]}              # or feed_mm_min / feed_m_s: one key
loads: [0.0, 2000.0]                    # F_z on the worktable [N]
seeds: [0]                              # imperfections.seed: the ball-diameter draw
```

A severity is one number. For a key that is a list (``spall_depth``, ``*_waviness_amplitude``)
the number fills every entry: as many as the kind's ``set`` lists have (one per spall), so all
spalls of a kind have the severity's depth. A seed is ``imperfections.seed``: it changes only
the ball diameters drawn with ``imperfections.ball_diameter_sigma``, so more than one seed needs
σ > 0 in ``model:``. The model has no noise: a seed changes nothing else.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ballscrew_ros.analysis.signals import AnalysisError, segment_length
from ballscrew_ros.model.build import build_model
from ballscrew_ros.model.frequencies import characteristic_frequencies
from ballscrew_ros.node_settings import node_defaults
from ballscrew_ros.operating_point import (
    DEFAULT_POSITION,
    FEED_KEYS,
    OperatingPoint,
    axial_load,
    checked_feed,
)
from ballscrew_ros.params import Imperfections, ModelParams, ParameterError, read_yaml, to_dict
from ballscrew_ros.recording import imperfection_label
from ballscrew_ros.schema import (
    check_choice,
    check_number,
    check_spec,
    param,
    spec_field,
    spec_of,
)
from ballscrew_ros.simulate import DEFAULT_OUTPUT_PERIOD
from ballscrew_ros.solvers.backend import BACKENDS
from ballscrew_ros.study.defaults import file_defaults
from ballscrew_ros.study.spec import (
    StudyError,
    checked_mapping,
    checked_model_tree,
    checked_params,
    checked_settings,
    checked_text,
)

#: the fault kind every dataset has: the reference the faults are told from
HEALTHY = "healthy"
FAULT_KEYS = ("name", "set", "severity_key", "severities")
TOP_KEYS = (
    "name",
    "description",
    "model",
    "position",
    "duration",
    "discard",
    "output_period",
    "envelope_resolution",
    "backend",
    "faults",
    "speeds",
    "loads",
    "seeds",
)
#: a fault kind's name is part of the case id and file name
NAME_PATTERN = re.compile(r"[A-Za-z0-9_]+")
#: unit suffix of a speed in the case id
SPEED_SUFFIX = {"rpm": "rpm", "feed_mm_min": "mm_min", "feed_m_s": "m_s"}
IMPERFECTION_KEYS = tuple(f.name for f in fields(Imperfections))


class DatasetError(StudyError):
    """A dataset file is missing, malformed, or has a key that is unknown or out of range."""


@dataclass(frozen=True)
class FaultKind:
    """A named fault: imperfections it sets, and the key its severities scale ("" and (0,)
    for the healthy kind)."""

    name: str
    changes: tuple[tuple[str, Any], ...]
    severity_key: str
    severities: tuple[float, ...]


@dataclass(frozen=True)
class Speed:
    """A feed as the file gives it (``key`` one of FEED_KEYS, ``value`` in its unit) and the
    feed velocity it makes [m/s]."""

    key: str
    value: float
    feed_velocity: float

    @property
    def text(self) -> str:
        return f"{self.value:g}{SPEED_SUFFIX[self.key]}"


@dataclass(frozen=True)
class DatasetCase:
    """One labelled run: its id (the file name's stem), what it is, and the model it runs."""

    case: str
    fault: str
    severity_key: str
    severity: float
    speed: Speed
    load: float  # F_z [N]
    seed: int
    label: str  # the imperfections in effect (recording.imperfection_label)
    params: ModelParams

    @property
    def rpm(self) -> float:
        """The screw speed n = 60 v / P_h [1/min]."""
        return 60.0 * self.speed.feed_velocity / self.params.geometry.lead


@dataclass(frozen=True)
class Dataset:
    """The cases and the run settings they share (the file's top-level keys of the same
    names; the defaults of the optional ones: config/study_defaults.yaml ``dataset``, ξ
    DEFAULT_POSITION, the output period simulate.DEFAULT_OUTPUT_PERIOD)."""

    name: str
    description: str
    cases: tuple[DatasetCase, ...]  # in grid order: faults, severities, speeds, loads, seeds
    position: float = spec_field(spec_of(OperatingPoint, "position"))
    duration: float = param(0.0, 100.0, lo_open=True, unit="s", doc="time recorded")
    discard: float = param(0.0, 100.0, unit="s", doc="start-up dropped before it")
    output_period: float = param(
        0.0, 1.0, lo_open=True, unit="s", doc="between samples, a whole multiple of dt"
    )
    envelope_resolution: float = param(
        0.0, lo_open=True, unit="Hz", doc="the envelope spectrum's bin"
    )
    backend: str = param(choices=BACKENDS, doc="the solver (the backends agree to 1e-9)")


def dataset_defaults() -> dict[str, Any]:
    """The run settings a dataset file may leave out, by key: ξ and the output period shared
    with the scenarios, the rest from config/study_defaults.yaml ``dataset``."""
    return {
        "position": DEFAULT_POSITION,
        "output_period": DEFAULT_OUTPUT_PERIOD,
        **file_defaults("dataset"),
    }


def _list(where: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise DatasetError(f"{where}: expected a non-empty list, got {value!r}")
    if len({repr(v) for v in value}) != len(value):
        raise DatasetError(f"{where}: {value!r} repeats a value (each case once)")
    return value


def _number(
    where: str, value: Any, lo: float | None = None, hi: float | None = None, lo_open: bool = False
) -> float:
    return check_number(where, value, lo, hi, lo_open=lo_open, error=DatasetError)


def _fault(where: str, raw: Any) -> FaultKind:
    data = checked_mapping(where, raw, FAULT_KEYS, DatasetError)
    name = checked_text(f"{where}.name", data.get("name"), DatasetError)
    if not NAME_PATTERN.fullmatch(name):
        raise DatasetError(
            f"{where}.name: {name!r}: letters, digits and _ only (it names the case files)"
        )
    if name == HEALTHY:
        extra = sorted(set(data) - {"name"})
        if extra:
            raise DatasetError(
                f"{where}.{extra[0]}: the {HEALTHY} kind is the base model; it "
                "sets nothing and has no severities"
            )
        return FaultKind(name=name, changes=(), severity_key="", severities=(0.0,))
    for key in ("severity_key", "severities"):
        if key not in data:
            raise DatasetError(f"{where}.{key}: missing")
    changes = checked_mapping(f"{where}.set", data.get("set", {}), IMPERFECTION_KEYS, DatasetError)
    key = check_choice(
        f"{where}.severity_key", data["severity_key"], IMPERFECTION_KEYS, DatasetError
    )
    if key in changes:
        raise DatasetError(f"{where}.set.{key}: the severity key is set by severities")
    severities = tuple(
        _number(f"{where}.severities[{i}]", v, 0.0, lo_open=True)
        for i, v in enumerate(_list(f"{where}.severities", data["severities"]))
    )
    return FaultKind(
        name=name, changes=tuple(changes.items()), severity_key=key, severities=severities
    )


def _severity_changes(fault: FaultKind, severity: float) -> dict[str, Any]:
    """The kind's imperfections with the severity: a list key gets it in every entry (as many
    as the kind's lists have, one when it has none)."""
    changes = dict(fault.changes)
    if fault.severity_key:
        spec = spec_of(Imperfections, fault.severity_key)
        entries = next((len(v) for v in changes.values() if isinstance(v, list)), 1)
        changes[fault.severity_key] = [severity] * entries if spec.sequence else severity
    return {f"imperfections.{k}": v for k, v in changes.items()}


def _speeds(raw: Any, lead: float) -> tuple[Speed, ...]:
    data = checked_mapping("speeds", raw, FEED_KEYS, DatasetError)
    if len(data) != 1:
        raise DatasetError(f"speeds: give one of {', '.join(FEED_KEYS)}, got {sorted(data)}")
    ((key, values),) = data.items()
    max_speed = node_defaults()["limits.max_speed"]
    speeds = []
    for i, value in enumerate(_list(f"speeds.{key}", values)):
        where = f"speeds.{key}[{i}]"
        v = checked_feed(where, key, value, lead, DatasetError)
        if v == 0.0:
            raise DatasetError(f"{where}: 0: at standstill no ball passes a defect")
        if abs(v) > max_speed:  # the run would slow down to it: its label's speed untrue
            raise DatasetError(
                f"{where} = {value:g}: a feed of {v:g} m/s, above the axis' "
                f"limits.max_speed = {max_speed:g} m/s (config/feed_axis.yaml)"
            )
        speeds.append(Speed(key=key, value=float(value), feed_velocity=v))
    return tuple(speeds)


def _seeds(raw: Any, base: ModelParams) -> tuple[int, ...]:
    spec = spec_of(Imperfections, "seed")
    seeds = tuple(
        int(check_spec(f"seeds[{i}]", v, spec, DatasetError, whole=True))
        for i, v in enumerate(_list("seeds", raw))
    )
    if len(seeds) > 1 and base.imperfections.ball_diameter_sigma == 0.0:
        raise DatasetError(
            f"seeds: {list(seeds)}: a seed changes only the ball diameters drawn "
            "with imperfections.ball_diameter_sigma, which is 0 in model: the "
            "cases would be the same"
        )
    return seeds


def _labelled(
    where: str, fault: FaultKind, changes: dict[str, Any], healthy: list[str]
) -> tuple[ModelParams, str]:
    """The model of a fault case and its label; a fault must put in effect more than the
    healthy case has (``healthy``: the base model's imperfections in effect)."""
    params = checked_params(where, changes, DatasetError)
    in_effect = imperfection_label(to_dict(params))["in_effect"]
    if fault.name != HEALTHY and in_effect == healthy:
        raise DatasetError(
            f"{where}: {fault.name} puts no imperfection in effect beyond the {HEALTHY} case's"
        )
    return params, "+".join(in_effect) or "perfect"


def _cases(
    data: Mapping[str, Any], model: dict[str, Any], base: ModelParams
) -> tuple[DatasetCase, ...]:
    faults = [_fault(f"faults[{i}]", f) for i, f in enumerate(_list("faults", data.get("faults")))]
    names = [f.name for f in faults]
    if len(set(names)) != len(names):
        raise DatasetError(f"faults: names must differ, got {names}")
    if HEALTHY not in names:
        raise DatasetError(
            f"faults: no {{name: {HEALTHY}}} entry (the base model, the case "
            "every fault is told from)"
        )
    speeds = _speeds(data.get("speeds"), base.geometry.lead)
    loads = tuple(
        axial_load(f"loads[{i}]", "force", v, DatasetError)
        for i, v in enumerate(_list("loads", data.get("loads")))
    )
    seeds = _seeds(data.get("seeds", [base.imperfections.seed]), base)
    healthy = imperfection_label(to_dict(base))["in_effect"]
    cases = []
    index = itertools.count()
    for i, fault in enumerate(faults):
        for j, severity in enumerate(fault.severities):
            where = f"faults[{i}]" + (f".severities[{j}]" if fault.severity_key else "")
            models = {
                seed: _labelled(
                    where,
                    fault,
                    {**model, **_severity_changes(fault, severity), "imperfections.seed": seed},
                    healthy,
                )
                for seed in seeds
            }
            for speed, load, seed in itertools.product(speeds, loads, seeds):
                params, label = models[seed]
                case = f"{next(index):04d}_{fault.name}_{j}_{speed.text}_{load:g}N_seed{seed}"
                cases.append(
                    DatasetCase(
                        case=case,
                        fault=fault.name,
                        severity_key=fault.severity_key,
                        severity=severity,
                        speed=speed,
                        load=load,
                        seed=seed,
                        label=label,
                        params=params,
                    )
                )
    # an id names its speed and load with 6 digits: values closer than that would share a file
    stems = [c.case.partition("_")[2] for c in cases]
    if len(set(stems)) != len(stems):
        twin = next(s for s in stems if stems.count(s) > 1)
        raise DatasetError(
            f"speeds, loads: two cases would both be {twin!r}: give values that "
            "differ in their first 6 digits"
        )
    return tuple(cases)


def dataset_from_mapping(data: Any) -> Dataset:
    """Validate a parsed dataset file."""
    data = checked_mapping("dataset", data, TOP_KEYS, DatasetError)
    for key in ("name", "duration", "faults", "speeds", "loads"):
        if key not in data:
            raise DatasetError(f"{key}: missing")
    model = checked_model_tree(data.get("model"), DatasetError)
    base = checked_params("model", model, DatasetError)
    run = checked_settings(Dataset, {**dataset_defaults(), **data}, "", DatasetError)
    dt, duration, output_period = base.integrator.dt, run["duration"], run["output_period"]
    if abs(output_period / dt - round(output_period / dt)) > 1e-6 * output_period / dt:
        raise DatasetError(
            f"output_period = {output_period:g} s: must be a whole multiple of "
            f"integrator.dt = {dt:g} s"
        )
    try:  # the features' rule: a record holds at least one spectrum segment
        segment_length(
            round(duration / output_period), 1.0 / output_period, run["envelope_resolution"]
        )
    except AnalysisError as exc:
        raise DatasetError(f"envelope_resolution: {exc}") from None
    cases = _cases(data, model, base)
    _check_lines_sampled(cases, output_period)
    return Dataset(
        name=checked_text("name", data["name"], DatasetError),
        description=str(data.get("description", "")).strip(),
        cases=cases,
        **run,
    )


def _check_lines_sampled(cases: tuple[DatasetCase, ...], output_period: float) -> None:
    """Every characteristic line of the fastest case below the Nyquist frequency, so that the
    envelope spectrum has each line the manifest reports."""
    fastest = max(cases, key=lambda c: abs(c.speed.feed_velocity))
    lines = characteristic_frequencies(
        build_model(fastest.params), fastest.speed.feed_velocity
    ).as_dict()
    name, hz = max(lines.items(), key=lambda item: item[1])
    nyquist = 0.5 / output_period
    if hz >= nyquist:
        raise DatasetError(
            f"output_period = {output_period:g} s: the {name} line of "
            f"{fastest.speed.key} {fastest.speed.value:g} is {hz:.4g} Hz, above "
            f"the sample rate's Nyquist frequency {nyquist:g} Hz"
        )


def load_dataset(path: str | Path) -> Dataset:
    """Read and validate a dataset file; every problem is a DatasetError naming file and key."""
    try:
        data = read_yaml(path)
    except ParameterError as exc:
        raise DatasetError(str(exc)) from None
    try:
        return dataset_from_mapping(data)
    except DatasetError as exc:
        raise DatasetError(f"{path}: {exc}") from None
