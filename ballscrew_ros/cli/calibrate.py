"""ballscrew-calibrate: model parameters from measurements (hammer | slip | resonance | static).

Each subcommand merges what it fits into DIR/params.yaml (a parameter tree that load_params and
--params accept; the first fit into DIR starts from --params START's file, so it can replace it) and writes DIR/calibration_<kind>.json and .md with the fitted
values and their uncertainties. Units at the edges: --feed-mm-min in mm/min, --units of the
measured files, µm for the static test's displacements; all else SI.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

from ballscrew_ros.analysis import calibrate, loaders, signals, static_fit
from ballscrew_ros.analysis.loaders import LoadError
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError, load_params
from ballscrew_ros.solvers.errors import ConvergenceError

PROG = "ballscrew-calibrate"
MM_MIN = 1e-3 / 60.0    # 1 mm/min in m/s
PARAMS_FILE = "params.yaml"


def _common(p: argparse.ArgumentParser, several_logs: bool) -> None:
    p.add_argument("--measured", required=several_logs, metavar="FILE",
                   action="append" if several_logs else "store",
                   help="measured log (any format ballscrew-compare reads)"
                        + ("; repeat, one per --feed-mm-min" if several_logs else ""))
    p.add_argument("--channel", metavar="NAME", help="column, .mat field or bag topic")
    p.add_argument("--rate", type=float, metavar="HZ", help="sample rate without a time column")
    p.add_argument("--rate-field", metavar="NAME", help=".mat field holding the sample rate")
    p.add_argument("--units", choices=("g", "m/s2"), default="m/s2",
                   help="units of the measured channel (default m/s2)")
    p.add_argument("--axis", choices=("x", "y", "z"), default="z", help="bag axis (default z)")
    p.add_argument("--params", metavar="FILE", help="model parameters to start from")
    p.add_argument("--position", type=float, default=0.5, metavar="XI",
                   help="nut position ξ of the measurement (default 0.5)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="kind", required=True)

    h = sub.add_parser("hammer", help="damping ratio from an impulse response or an FRF "
                                      "(half-power bandwidth)")
    _common(h, several_logs=False)
    h.add_argument("--frf", metavar="FILE",
                   help="a measured FRF table (frequency and magnitude, or real and imag) "
                        "instead of --measured")
    h.add_argument("--excitation", metavar="FILE", help="hammer force record (optional)")
    h.add_argument("--excitation-channel", metavar="NAME", help="channel of --excitation")
    h.add_argument("--band", metavar="LO:HI", help="band holding the mode [Hz]")
    h.add_argument("--mass", type=float, metavar="KG",
                   help="mass for c = 2ζmω_p (default: geometry.table_mass)")

    s = sub.add_parser("slip", help="slip factor from logs at several feed speeds")
    _common(s, several_logs=True)
    s.add_argument("--feed-mm-min", type=float, action="append", required=True, metavar="V",
                   help="feed of each --measured log, in the same order [mm/min]")
    s.add_argument("--resolution", type=float, default=0.1, metavar="HZ",
                   help="envelope-spectrum bin width (default 0.1 Hz)")
    s.add_argument("--envelope-band", metavar="LO:HI", help="band-pass before the envelope")
    s.add_argument("--window", type=float, default=10.0, metavar="PCT",
                   help="search ± PCT %% around each prediction (default 10)")
    s.add_argument("--harmonic", type=int, default=1, metavar="K",
                   help="fit the K-th harmonic of the passage line (default 1)")

    r = sub.add_parser("resonance", help="preload (or a stiffness parameter) that puts the "
                                         "model's main axial mode at the measured one")
    _common(r, several_logs=False)
    r.add_argument("--measured-hz", type=float, metavar="F",
                   help="the measured resonance, instead of finding it in --measured")
    r.add_argument("--measured-sigma-hz", type=float, metavar="S",
                   help="its uncertainty (default: 0 with --measured-hz; the fit's standard "
                        "error with --measured)")
    r.add_argument("--band", metavar="LO:HI", help="band holding the resonance in --measured")
    r.add_argument("--resolution", type=float, default=2.0, metavar="HZ",
                   help="Welch bin width for --measured (default 2 Hz)")
    r.add_argument("--parameter", choices=tuple(calibrate.RESONANCE_PARAMETERS),
                   default="preload.axial_preload", help="what to fit (default: the preload)")
    r.add_argument("--force-z", type=float, default=0.0, metavar="N",
                   help="constant axial load during the measurement [N]")

    st = sub.add_parser("static", help="contact stiffness scale and preload from a static "
                                       "load–deflection test")
    st.add_argument("--measured", required=True, metavar="FILE",
                    help="CSV with columns force_n, z_um [µm] and optionally position (ξ), "
                         "preload_factor, group")
    st.add_argument("--params", metavar="FILE", help="model parameters to start from")
    st.add_argument("--position", type=float, default=0.5, metavar="XI",
                    help="nut position ξ of rows without a position column (default 0.5)")
    st.add_argument("--relative", action="store_true",
                    help="only differences were measured: one unknown zero offset for all rows")
    st.add_argument("--preload-as", choices=tuple(static_fit.PRELOAD_AS),
                    default="interference",
                    help="fit the preload as the interference δ0 (default) or as the force F_p")
    st.add_argument("--noise-um", type=float, metavar="S",
                    help="known gauge noise (1σ) [µm] for the uncertainties (default: from the "
                         "residuals)")
    st.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    return parser


def _load(args: argparse.Namespace, path: str) -> loaders.Signal:
    return loaders.load_signal(path, args.channel, rate=args.rate, rate_field=args.rate_field,
                               units=args.units, axis=args.axis)


def hammer(args: argparse.Namespace) -> dict[str, Any]:
    params = load_params(args.params)
    band = signals.parse_band(args.band) if args.band else None
    if (args.frf is None) == (args.measured is None):
        raise AnalysisError("give either --measured (an impulse response) or --frf")
    if args.frf:
        hp = calibrate.half_power_damping(*loaders.load_frf(args.frf), band)
        source = Path(args.frf).name
    else:
        resp = _load(args, args.measured)
        force = None
        if args.excitation:
            exc = loaders.load_signal(args.excitation, args.excitation_channel, rate=args.rate,
                                      rate_field=args.rate_field, units="N", axis=args.axis)
            force = signals.resample(exc.values, exc.rate, resp.rate)
        hp = calibrate.hammer_damping(signals.remove_offset(resp.values), resp.rate, force, band)
        source = resp.source
    mass = args.mass if args.mass is not None else params.geometry.table_mass
    c = calibrate.damping_coefficient(hp.zeta, mass, hp.peak_hz)
    model_zeta = calibrate.model_zeta_for(params, hp.zeta, args.position)
    scale = model_zeta / hp.zeta
    return {
        "kind": "hammer", "source": source,
        "fitted": {"modal_zeta": hp.zeta, "modal_zeta_sigma": hp.zeta_sigma,
                   "damping_coefficient_n_s_per_m": c,
                   "damping_coefficient_sigma": c * hp.zeta_sigma / hp.zeta,
                   "damping.zeta": model_zeta, "damping.zeta_sigma": hp.zeta_sigma * scale},
        "details": {"peak_hz": hp.peak_hz, "half_power_hz": [hp.lower_hz, hp.upper_hz],
                    "zeta_sdof_fit": hp.zeta_fit, "peak_sdof_fit_hz": hp.peak_fit_hz,
                    "mass_kg": mass, "position": args.position,
                    "note": "damping.zeta sets c_z = 2ζ√(k_eq m); the value here gives the "
                            "model's main axial mode the measured modal damping"},
        "params": {"damping": {"zeta": model_zeta}},
    }


def slip(args: argparse.Namespace) -> dict[str, Any]:
    params = load_params(args.params)
    if len(args.measured) != len(args.feed_mm_min):
        raise AnalysisError(f"{len(args.measured)} --measured logs but "
                            f"{len(args.feed_mm_min)} --feed-mm-min values: give one each")
    if args.harmonic < 1 or not 0 < args.window < 100:
        raise AnalysisError("--harmonic must be ≥ 1 and --window in (0, 100)")
    band = signals.parse_band(args.envelope_band) if args.envelope_band else None
    points = []
    for path, feed in zip(args.measured, args.feed_mm_min):
        if not (math.isfinite(feed) and feed != 0):
            raise AnalysisError(f"--feed-mm-min {feed!r}: a slip log needs a non-zero feed")
        sig = _load(args, path)
        points.append(calibrate.slip_point(signals.remove_offset(sig.values), sig.rate,
                                           feed * MM_MIN, params, args.resolution,
                                           args.window / 100.0, band, args.harmonic))
    fit = calibrate.fit_slip(points, params.contact.slip_factor)
    return {
        "kind": "slip", "sources": [Path(p).name for p in args.measured],
        "fitted": {"contact.slip_factor": fit.slip, "contact.slip_factor_sigma": fit.sigma,
                   "ratio_measured_to_predicted": fit.ratio},
        "details": {"start_slip_factor": fit.start_slip, "harmonic": args.harmonic,
                    "points": [{"feed_mm_min": pt.feed_velocity / MM_MIN,
                                "predicted_hz": pt.predicted_hz, "measured_hz": pt.measured_hz,
                                "sigma_hz": pt.sigma_hz,
                                "error_percent": 100 * (pt.measured_hz / pt.predicted_hz - 1)}
                               for pt in fit.points]},
        "params": {"contact": {"slip_factor": fit.slip}},
    }


def resonance(args: argparse.Namespace) -> dict[str, Any]:
    params = load_params(args.params)
    if args.measured_hz is not None:
        if not (math.isfinite(args.measured_hz) and args.measured_hz > 0):
            raise AnalysisError("--measured-hz must be a positive frequency")
        f_meas, sigma, source = args.measured_hz, 0.0, "--measured-hz"
    elif args.measured:
        if not args.band:
            raise AnalysisError("--band LO:HI is needed to find the resonance in --measured")
        sig = _load(args, args.measured)
        f_meas, sigma = calibrate.resonance_peak(signals.remove_offset(sig.values), sig.rate,
                                                 args.resolution, signals.parse_band(args.band))
        source = sig.source
    else:
        raise AnalysisError("give --measured FILE --band LO:HI, or --measured-hz F")
    if args.measured_sigma_hz is not None:
        sigma = args.measured_sigma_hz
    fit = calibrate.fit_resonance(params, f_meas, sigma, args.parameter, args.position,
                                  args.force_z)
    group, key = fit.parameter.split(".")
    fitted: dict[str, Any] = {fit.parameter: fit.value, f"{fit.parameter}_sigma": fit.sigma}
    if fit.parameter == "material.youngs_modulus":
        fitted["stiffness_scale"] = fit.value / fit.start_value
    return {
        "kind": "resonance", "source": source, "fitted": fitted,
        "details": {"start_value": fit.start_value, "measured_hz": fit.measured_hz,
                    "measured_sigma_hz": fit.measured_sigma_hz,
                    "model_start_hz": fit.model_start_hz, "model_fit_hz": fit.model_fit_hz,
                    "model_ball_phase_spread_hz": fit.model_spread_hz,
                    "sensitivity_hz_per_unit": fit.sensitivity, "position": args.position,
                    "force_z_n": args.force_z},
        "params": {group: {key: fit.value}},
    }


def static(args: argparse.Namespace) -> dict[str, Any]:
    params = load_params(args.params)
    if args.noise_um is not None and not (math.isfinite(args.noise_um) and args.noise_um > 0):
        raise AnalysisError("--noise-um must be a positive number of µm")
    test = static_fit.read_load_test(args.measured, args.position, args.relative)
    fit = static_fit.fit_static(params, test, args.preload_as, args.noise_um)
    key = static_fit.PRELOAD_AS[fit.preload_as]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    static_fit.plot_fit(params, test, fit, out / "static_fit.png")
    return {
        "kind": "static", "source": test.source,
        "fitted": {"contact.stiffness_scale": fit.stiffness_scale,
                   "contact.stiffness_scale_sigma": fit.stiffness_scale_sigma,
                   key: fit.preload, f"{key}_sigma": fit.preload_sigma},
        "details": {"preload_as": fit.preload_as, "axial_preload_n": fit.axial_preload_n,
                    "interference_um": fit.interference_m * 1e6,
                    "correlation_scale_preload": fit.correlation, "rms_um": fit.rms_um,
                    "start_stiffness_scale": fit.start_stiffness_scale,
                    "start_preload": fit.start_preload,
                    "offsets_um": {g: {"offset": v, "sigma": e}
                                   for g, (v, e) in fit.offsets_um.items()},
                    "rows": [dataclasses.asdict(r) for r in fit.rows]},
        "params": fit.params_tree(),
        "table": static_fit.residual_table(fit),
    }


def _markdown(result: dict[str, Any], params_path: Path) -> str:
    lines = [f"# Calibration: {result['kind']}", "",
             f"Source: {result.get('source') or ', '.join(result.get('sources', []))}", "",
             "| quantity | value | uncertainty (1σ) |", "|---|---|---|"]
    fitted = result["fitted"]
    for name, value in fitted.items():
        if name.endswith("_sigma"):
            continue
        sigma = fitted.get(f"{name}_sigma")
        lines.append(f"| {name} | {value:.6g} | {'–' if sigma is None else f'{sigma:.3g}'} |")
    if "table" in result:
        lines += ["", "```", result["table"], "```"]
    lines += ["", "Details:", ""]
    for name, value in result["details"].items():
        lines.append(f"- {name}: {json.dumps(value)}")
    lines += ["", f"Parameters written (merged) to `{params_path.name}`: "
                  f"`{json.dumps(result['params'])}`"]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    result = {"hammer": hammer, "slip": slip, "resonance": resonance,
              "static": static}[args.kind](args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    params_path = out / PARAMS_FILE
    calibrate.write_params(params_path, result["params"],
                           Path(args.params) if args.params else None)
    (out / f"calibration_{args.kind}.json").write_text(
        json.dumps(result, indent=2, default=float) + "\n")
    (out / f"calibration_{args.kind}.md").write_text(_markdown(result, params_path))
    for name, value in result["fitted"].items():
        if not name.endswith("_sigma"):
            sigma = result["fitted"].get(f"{name}_sigma")
            print(f"{name} = {value:.6g}" + (f" ± {sigma:.3g}" if sigma is not None else ""))
    if "table" in result:
        print(result["table"])
    print(f"parameters: {params_path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (LoadError, AnalysisError, ParameterError, ConvergenceError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
