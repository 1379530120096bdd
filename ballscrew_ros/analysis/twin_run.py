# SPDX-License-Identifier: Apache-2.0
"""One twin run (what ``ballscrew-twin`` does): the measured run, the static test and the model
parameters loaded, the twin computed (analysis/twin.py), and its files written into a folder:
twin.json, twin_timeseries.csv, the PNGs, report.md and, when anything was fitted, params.yaml.

Units at the edges: ``position_units``, ``velocity_units`` and ``units`` of the measured file;
everything inside and in the outputs is SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ballscrew_ros.analysis import (
    figures,
    identify,
    measured_run,
    metrics,
    reports,
    signals,
    static_fit,
    twin,
)
from ballscrew_ros.analysis.calibrate import write_params
from ballscrew_ros.analysis.metrics import AnalysisOptions
from ballscrew_ros.analysis.motor_channel import motor_entry
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.analysis.twin import TwinRun
from ballscrew_ros.axis.settings import node_values
from ballscrew_ros.file_input import check_out_dir
from ballscrew_ros.node_settings import cascade_overrides
from ballscrew_ros.params import parse_overrides
from ballscrew_ros.schema import check_number
from ballscrew_ros.units import feed_to_mm_min

PARAMS_FILE = "params.yaml"
D = twin.TwinSettings  # the defaults of the run
C = measured_run.RunChannels  # … and of the measured channels


@dataclass(frozen=True)
class TwinInputs:
    """What to drive the twin with and how (the fields are ``ballscrew-twin``'s options)."""

    measured: str
    out: str
    accel: str
    position_channel: str | None = None
    velocity: str | None = None
    position_units: str = C.position_units
    velocity_units: str = C.velocity_units
    force: str | None = None
    motor: str | None = None
    torque_units: str = C.motor_units
    motor_joint: str = C.motor_joint
    units: str = C.accel_units
    axis: str = C.axis
    time_col: str | None = None
    rate: float | None = None
    position: float = D.position
    params: str | None = None
    node_params: str | None = None  # the node's params file (cli/node_params.py)
    dt: float | None = None
    set: list[str] = field(default_factory=list)  # GROUP.KEY=VALUE overrides (and servo.*)
    output_rate: float | None = None
    backend: str = D.backend
    fit: str | None = None
    static_test: str | None = None
    static_relative: bool = False
    frf_band: str | None = None
    resolution: float = D.options.resolution
    max_lag: float = D.max_lag
    motion_cutoff: float = C.cutoff_hz
    band: str | None = None
    envelope_band: str | None = None
    order_resolution: float | None = None


def _channels(inp: TwinInputs) -> measured_run.RunChannels:
    return measured_run.RunChannels(
        accel=inp.accel,
        position=inp.position_channel,
        velocity=inp.velocity,
        force=inp.force,
        accel_units=inp.units,
        position_units=inp.position_units,
        velocity_units=inp.velocity_units,
        time_column=inp.time_col,
        rate=inp.rate,
        axis=inp.axis,
        cutoff_hz=inp.motion_cutoff,
        motor=inp.motor,
        motor_units=inp.torque_units,
        motor_joint=inp.motor_joint,
    )


def _check_numbers(inp: TwinInputs) -> None:
    """AnalysisError naming an option of a rate, lag, cut-off or bin width that is not finite or
    is out of range: a NaN --output-rate or any --motion-cutoff ≤ 0 ended in a ValueError
    traceback, a NaN or negative --max-lag read "no correlation (a constant record?)", and an
    --output-rate ≤ 0 or inf ran at every integrator step, a NaN --order-resolution gave no
    order spectrum, with exit 0."""
    positive = (
        ("--output-rate", inp.output_rate, "Hz"),
        ("--motion-cutoff", inp.motion_cutoff, "Hz"),
        ("--order-resolution", inp.order_resolution, "orders"),
    )
    for option, value, unit in positive:
        if value is not None:
            check_number(option, value, 0.0, lo_open=True, unit=unit, error=AnalysisError)
    check_number("--max-lag", inp.max_lag, 0.0, unit="s", error=AnalysisError)


def run_twin_folder(inp: TwinInputs) -> TwinRun:
    """Load, fit, simulate, compare; write the twin's files into ``inp.out``."""
    node = node_values(inp.node_params)
    model_set, cascade = cascade_overrides(parse_overrides(inp.set), node.values)
    if inp.dt is not None:
        model_set["integrator.dt"] = inp.dt
    params = node.load(inp.params, model_set)
    if not 0 < inp.position < 1:
        raise AnalysisError(f"--position {inp.position:g}: ξ must lie in (0, 1)")
    _check_numbers(inp)
    check_out_dir(inp.out, AnalysisError)
    settings = twin.TwinSettings(
        position=inp.position,
        rate=inp.output_rate,
        backend=inp.backend,
        max_lag=inp.max_lag,
        options=AnalysisOptions(
            resolution=inp.resolution,
            envelope_band=signals.parse_band(inp.envelope_band) if inp.envelope_band else None,
            distance_band=signals.parse_band(inp.band) if inp.band else None,
        ),
        frf_band=signals.parse_band(inp.frf_band) if inp.frf_band else None,
        order_resolution=inp.order_resolution,
        fit=tuple(identify.parse_fit(inp.fit)) if inp.fit else (),
        static_test=static_fit.read_load_test(inp.static_test, relative=inp.static_relative)
        if inp.static_test
        else None,
        cascade=cascade(params),
    )
    result = twin.run_twin(params, measured_run.load_run(inp.measured, _channels(inp)), settings)
    out = Path(inp.out)
    out.mkdir(parents=True, exist_ok=True)
    tree = twin.fitted_tree(result)
    if tree:
        # the starting file with the fitted values merged (a fitted preload force replaces
        # its interference), so that it can replace --params, which may be this very file (an
        # earlier run's params.yaml, a calibration's); never an earlier run's file merged into
        start = Path(inp.params) if inp.params else None
        write_params(out / PARAMS_FILE, tree, start, "ballscrew-twin", merge=False)
    run = TwinRun(
        result=result,
        settings=settings,
        params_source=inp.params or "defaults",
        out=out,
        params_file=PARAMS_FILE if tree else None,
    )
    metrics.write_metrics(out / "twin.json", twin.twin_entry(run))
    twin.write_timeseries(out / "twin_timeseries.csv", result)
    drawn = figures.twin_figures(out, result)
    run.report_path.write_text(reports.twin_markdown(run, drawn))
    return run


def summary_lines(run: TwinRun) -> list[str]:
    """The lines ``ballscrew-twin`` prints for a finished run (the report's path not among
    them)."""
    result = run.result
    c = result.comparison
    lines = [
        f"lag {c.alignment.lag * 1e3:+.3f} ms, NRMSE {c.nrmse:.4g}, "
        f"correlation {c.correlation:.4f} over {result.overlap:.4g} s"
    ]
    for s in result.segments:
        lines.append(
            f"segment {s.segment.t_start:.3f}–{s.segment.t_end:.3f} s at "
            f"{feed_to_mm_min(s.segment.feed_velocity):+.0f} mm/min: "
            f"RMS measured {s.measured.stats.rms:.4g}, simulated {s.simulated.stats.rms:.4g} "
            f"m/s², r = {s.correlation:.3f}"
        )
    if result.static is not None:
        for v in (result.static.stiffness_scale, result.static.preload):
            lines.append(
                f"static test: {v.key} = {v.value:.5g} ± {v.sigma:.2g} (from {v.start:.5g})"
            )
    if result.motor is not None:
        motor = motor_entry(result.motor)
        lines.append(
            f"motor torque: measured mean {motor['measured_mean']:.4g}, simulated "
            f"{motor['simulated_mean']:.4g} N·m, RMS difference {motor['rms_difference']:.4g}"
            " N·m"
        )
        lines += [
            f"  at {s['feed_mm_min']:+.0f} mm/min: measured {s['measured_mean']:.4g}, "
            f"simulated {s['simulated_mean']:.4g} N·m"
            for s in motor["segments"]
        ]
    lines += [
        f"fit {v.key} = {v.value:.5g} ± {v.sigma:.2g} (from {v.start:.5g})" for v in result.fitted
    ]
    return lines
