# SPDX-License-Identifier: Apache-2.0
"""One calibration run (what ``ballscrew-calibrate`` does): a fit of model parameters from
measurements, as a :class:`Calibration`, and its files (params.yaml merged, calibration_<kind>
.json and .md).

Units at the edges: ``feed_mm_min`` in mm/min, ``units`` of the measured files, µm for the
static test's displacements and noise, per cent for ``window``; all else SI.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ballscrew_ros.analysis import calibrate, loaders, signals, static_fit
from ballscrew_ros.analysis.fitting import Fitted, fit_slip
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.file_input import check_out_dir
from ballscrew_ros.operating_point import DEFAULT_POSITION, axial_load
from ballscrew_ros.params import load_params
from ballscrew_ros.schema import check_number
from ballscrew_ros.units import MM_PER_MIN

PARAMS_FILE = "params.yaml"


@dataclass(frozen=True, kw_only=True)
class LogInputs:
    """What every fit from an accelerometer log takes (``ballscrew-calibrate``'s options);
    ``measured``, the log, is each fit's own: one file, or one per feed for the slip."""

    out: str
    channel: str | None = None
    rate: float | None = None
    rate_field: str | None = None
    units: str = "m/s2"
    axis: str = "z"
    params: str | None = None
    position: float = DEFAULT_POSITION


@dataclass(frozen=True, kw_only=True)
class HammerInputs(LogInputs):
    """Damping from an impulse response (``measured``) or a measured FRF table (``frf``)."""

    measured: str | None = None
    frf: str | None = None
    excitation: str | None = None
    excitation_channel: str | None = None
    band: str | None = None
    mass: float | None = None


@dataclass(frozen=True, kw_only=True)
class SlipInputs(LogInputs):
    """The slip factor from logs at several feeds, one ``feed_mm_min`` per ``measured`` log."""

    measured: list[str] = field(default_factory=list)
    feed_mm_min: list[float] = field(default_factory=list)
    resolution: float = 0.1
    envelope_band: str | None = None
    window: float = 10.0
    harmonic: int = 1


@dataclass(frozen=True, kw_only=True)
class ResonanceInputs(LogInputs):
    """The preload (or a stiffness parameter) that puts the main axial mode at the measured one."""

    measured: str | None = None
    measured_hz: float | None = None
    measured_sigma_hz: float | None = None
    band: str | None = None
    resolution: float = 2.0
    parameter: str = "preload.axial_preload"
    force_z: float = 0.0


@dataclass(frozen=True, kw_only=True)
class StaticInputs:
    """Contact stiffness scale and preload from a static load–deflection test (CSV)."""

    measured: str
    out: str
    params: str | None = None
    position: float = DEFAULT_POSITION
    relative: bool = False
    preload_as: str = "interference"
    noise_um: float | None = None


@dataclass(frozen=True)
class Calibration:
    """A fit: the fitted values with their 1σ, the values derived from them (no σ of their
    own), details, the parameter tree to merge, its source(s) and, for the static test, the
    residual table."""

    kind: str
    values: list[Fitted]
    details: dict[str, Any]
    params: dict[str, dict[str, Any]]
    derived: dict[str, float] = field(default_factory=dict)
    source: str | None = None
    sources: list[str] | None = None
    table: str | None = None
    notes: list[str] = field(default_factory=list)  # said after the values

    @property
    def fitted(self) -> dict[str, float]:
        """The document's ``fitted``: each value and its ``<name>_sigma``, then the derived."""
        doc: dict[str, float] = {}
        for v in self.values:
            doc.update({v.key: v.value, f"{v.key}_sigma": v.sigma})
        return doc | self.derived

    def as_dict(self) -> dict[str, Any]:
        """The calibration_<kind>.json document."""
        doc: dict[str, Any] = {"kind": self.kind}
        if self.sources is not None:
            doc["sources"] = self.sources
        else:
            doc["source"] = self.source
        doc.update(fitted=self.fitted, details=self.details, params=self.params)
        if self.table is not None:
            doc["table"] = self.table
        if self.notes:
            doc["notes"] = self.notes
        return doc

    def value_lines(self) -> list[str]:
        """``name = value ± sigma`` for each fitted value, ``name = value`` for each derived."""
        return [f"{v.key} = {v.value:.6g} ± {v.sigma:.3g}" for v in self.values] + [
            f"{name} = {value:.6g}" for name, value in self.derived.items()
        ]


def _load(inp: LogInputs, path: str) -> loaders.Signal:
    return loaders.load_signal(
        path, inp.channel, rate=inp.rate, rate_field=inp.rate_field, units=inp.units, axis=inp.axis
    )


def hammer(inp: HammerInputs) -> Calibration:
    if inp.mass is not None:  # a NaN mass wrote NaN into the JSON, a negative one c < 0
        check_number("--mass", inp.mass, 0.0, lo_open=True, unit="kg", error=AnalysisError)
    params = load_params(inp.params)
    band = signals.parse_band(inp.band) if inp.band else None
    if inp.frf is not None and inp.measured is None:
        hp = calibrate.half_power_damping(*loaders.load_frf(inp.frf), band)
        source = Path(inp.frf).name
    elif inp.measured is not None and inp.frf is None:
        resp = _load(inp, inp.measured)
        force = None
        if inp.excitation:
            exc = loaders.load_signal(
                inp.excitation,
                inp.excitation_channel,
                rate=inp.rate,
                rate_field=inp.rate_field,
                units="N",
                axis=inp.axis,
            )
            force = signals.resample(exc.values, exc.rate, resp.rate)
        hp = calibrate.hammer_damping(signals.remove_offset(resp.values), resp.rate, force, band)
        source = resp.source
    else:
        raise AnalysisError("give either --measured (an impulse response) or --frf")
    mass = inp.mass if inp.mass is not None else params.geometry.table_mass
    zeta = hp.zeta
    c = calibrate.damping_coefficient(zeta.value, mass, hp.peak_hz)
    model_zeta = calibrate.model_zeta_for(params, zeta.value, inp.position)
    scale = model_zeta / zeta.value
    return Calibration(
        kind="hammer",
        source=source,
        values=[
            zeta,
            Fitted("damping_coefficient_n_s_per_m", c, c * zeta.sigma / zeta.value),
            Fitted("damping.zeta", model_zeta, zeta.sigma * scale, params.damping.zeta),
        ],
        details={
            "peak_hz": hp.peak_hz,
            "half_power_hz": [hp.lower_hz, hp.upper_hz],
            "zeta_sdof_fit": hp.zeta_fit,
            "peak_sdof_fit_hz": hp.peak_fit.value,
            "mass_kg": mass,
            "position": inp.position,
            "note": "damping.zeta sets c_z = 2ζ√(k_eq m); the value here gives the "
            "model's main axial mode the measured modal damping",
        },
        params={"damping": {"zeta": model_zeta}},
    )


def slip(inp: SlipInputs) -> Calibration:
    params = load_params(inp.params)
    if len(inp.measured) != len(inp.feed_mm_min):
        raise AnalysisError(
            f"{len(inp.measured)} --measured logs but "
            f"{len(inp.feed_mm_min)} --feed-mm-min values: give one each"
        )
    if inp.harmonic < 1 or not 0 < inp.window < 100:
        raise AnalysisError("--harmonic must be ≥ 1 and --window in (0, 100)")
    band = signals.parse_band(inp.envelope_band) if inp.envelope_band else None
    points = []
    for path, feed in zip(inp.measured, inp.feed_mm_min, strict=True):
        if not (math.isfinite(feed) and feed != 0):
            raise AnalysisError(f"--feed-mm-min {feed!r}: a slip log needs a non-zero feed")
        sig = _load(inp, path)
        points.append(
            calibrate.slip_point(
                signals.remove_offset(sig.values),
                sig.rate,
                feed * MM_PER_MIN,
                params,
                inp.resolution,
                inp.window / 100.0,
                band,
                inp.harmonic,
            )
        )
    fit = fit_slip(
        params.contact.slip_factor,
        [pt.predicted_hz for pt in points],
        [pt.measured_hz for pt in points],
        [pt.sigma_hz for pt in points],
    )
    return Calibration(
        kind="slip",
        sources=[Path(p).name for p in inp.measured],
        values=[fit.slip],
        derived={"ratio_measured_to_predicted": fit.ratio},
        details={
            "start_slip_factor": fit.slip.start,
            "harmonic": inp.harmonic,
            "points": [
                {
                    "feed_mm_min": pt.feed_velocity / MM_PER_MIN,
                    "predicted_hz": pt.predicted_hz,
                    "measured_hz": pt.measured_hz,
                    "sigma_hz": pt.sigma_hz,
                    "error_percent": 100 * (pt.measured_hz / pt.predicted_hz - 1),
                }
                for pt in points
            ],
        },
        params={"contact": {"slip_factor": fit.slip.value}},
    )


def resonance(inp: ResonanceInputs) -> Calibration:
    # a NaN σ was written as the fit's "± nan" (a negative one taken as its size), and a NaN
    # load ended in the model's CommandError traceback
    if inp.measured_sigma_hz is not None:
        check_number(
            "--measured-sigma-hz", inp.measured_sigma_hz, 0.0, unit="Hz", error=AnalysisError
        )
    axial_load("--force-z", "force", inp.force_z, AnalysisError)
    params = load_params(inp.params)
    if inp.measured_hz is not None:
        if not (math.isfinite(inp.measured_hz) and inp.measured_hz > 0):
            raise AnalysisError("--measured-hz must be a positive frequency")
        f_meas, sigma, source = inp.measured_hz, 0.0, "--measured-hz"
    elif inp.measured:
        if not inp.band:
            raise AnalysisError("--band LO:HI is needed to find the resonance in --measured")
        sig = _load(inp, inp.measured)
        f_meas, sigma = calibrate.resonance_peak(
            signals.remove_offset(sig.values),
            sig.rate,
            inp.resolution,
            signals.parse_band(inp.band),
        )
        source = sig.source
    else:
        raise AnalysisError("give --measured FILE --band LO:HI, or --measured-hz F")
    if inp.measured_sigma_hz is not None:
        sigma = inp.measured_sigma_hz
    fit = calibrate.fit_resonance(params, f_meas, sigma, inp.parameter, inp.position, inp.force_z)
    value = fit.fitted
    group, key = value.key.split(".")
    derived = (
        {"stiffness_scale": value.value / value.start}
        if value.key == "material.youngs_modulus" and value.start
        else {}
    )
    return Calibration(
        kind="resonance",
        source=source,
        values=[value],
        derived=derived,
        details={
            "start_value": value.start,
            "measured_hz": fit.measured_hz,
            "measured_sigma_hz": fit.measured_sigma_hz,
            "model_start_hz": fit.model_start_hz,
            "model_fit_hz": fit.model_fit_hz,
            "model_ball_phase_spread_hz": fit.model_spread_hz,
            "sensitivity_hz_per_unit": fit.sensitivity,
            "position": inp.position,
            "force_z_n": inp.force_z,
        },
        params={group: {key: value.value}},
    )


def static(inp: StaticInputs) -> Calibration:
    """The static fit; also writes its figure, OUT/static_fit.png."""
    params = load_params(inp.params)
    if inp.noise_um is not None and not (math.isfinite(inp.noise_um) and inp.noise_um > 0):
        raise AnalysisError("--noise-um must be a positive number of µm")
    test = static_fit.read_load_test(inp.measured, inp.position, inp.relative)
    fit = static_fit.fit_static(params, test, inp.preload_as, inp.noise_um)
    out = Path(inp.out)
    out.mkdir(parents=True, exist_ok=True)
    static_fit.plot_fit(params, test, fit, out / "static_fit.png")
    return Calibration(
        kind="static",
        source=test.source,
        values=[fit.stiffness_scale, fit.preload],
        details={
            "preload_as": fit.preload_as,
            "axial_preload_n": fit.axial_preload_n,
            "interference_um": fit.interference_m * 1e6,
            "correlation_scale_preload": fit.correlation,
            "rms_um": fit.rms_um,
            "start_stiffness_scale": fit.stiffness_scale.start,
            "start_preload": fit.preload.start,
            "offsets_um": {g: {"offset": v, "sigma": e} for g, (v, e) in fit.offsets_um.items()},
            "rows": [dataclasses.asdict(r) for r in fit.rows],
        },
        params=fit.params_tree(),
        table=static_fit.residual_table(fit),
        notes=fit.notes(),
    )


def markdown(cal: Calibration, params_path: Path) -> str:
    """calibration_<kind>.md: the fitted values with their 1σ, the details, what was merged."""
    lines = [
        f"# Calibration: {cal.kind}",
        "",
        f"Source: {cal.source or ', '.join(cal.sources or [])}",
        "",
        "| quantity | value | uncertainty (1σ) |",
        "|---|---|---|",
    ]
    lines += [f"| {v.key} | {v.value:.6g} | {v.sigma:.3g} |" for v in cal.values]
    lines += [f"| {name} | {value:.6g} | – |" for name, value in cal.derived.items()]
    if cal.notes:
        lines += [""] + [f"- {note}" for note in cal.notes]
    if cal.table is not None:
        lines += ["", "```", cal.table, "```"]
    lines += ["", "Details:", ""]
    for name, value in cal.details.items():
        lines.append(f"- {name}: {json.dumps(value)}")
    lines += [
        "",
        f"Parameters written (merged) to `{params_path.name}`: `{json.dumps(cal.params)}`",
    ]
    return "\n".join(lines) + "\n"


def write_calibration(cal: Calibration, out: Path, start: Path | None = None) -> Path:
    """Merge the fit into OUT/params.yaml (the first fit starts from ``start``'s file) and write
    calibration_<kind>.json and .md; returns the parameter file's path."""
    out.mkdir(parents=True, exist_ok=True)
    params_path = out / PARAMS_FILE
    calibrate.write_params(params_path, cal.params, start)
    (out / f"calibration_{cal.kind}.json").write_text(
        json.dumps(cal.as_dict(), indent=2, default=float) + "\n"
    )
    (out / f"calibration_{cal.kind}.md").write_text(markdown(cal, params_path))
    return params_path


#: the inputs of each kind of measurement
FitInputs = HammerInputs | SlipInputs | ResonanceInputs | StaticInputs
KINDS: dict[str, type[FitInputs]] = {
    "hammer": HammerInputs,
    "slip": SlipInputs,
    "resonance": ResonanceInputs,
    "static": StaticInputs,
}


def calibration(inp: FitInputs) -> Calibration:
    """The fit of the kind of measurement ``inp`` describes."""
    match inp:
        case HammerInputs():
            return hammer(inp)
        case SlipInputs():
            return slip(inp)
        case ResonanceInputs():
            return resonance(inp)
        case StaticInputs():
            return static(inp)


def run_calibration(inp: FitInputs) -> tuple[Calibration, Path]:
    """Fit and write the files: (the calibration, the merged parameter file)."""
    check_out_dir(inp.out, AnalysisError)
    cal = calibration(inp)
    return cal, write_calibration(cal, Path(inp.out), Path(inp.params) if inp.params else None)
