# SPDX-License-Identifier: Apache-2.0
"""ballscrew-calibrate: model parameters from measurements (hammer | slip | resonance | static).

Each subcommand merges what it fits into DIR/params.yaml (a parameter tree that load_params and
--params accept; the first fit into DIR starts from --params START's file, so it can replace
it) and writes DIR/calibration_<kind>.json and .md with the fitted values and their
uncertainties (analysis/calibration_run.py). Units at the edges: --feed-mm-min in mm/min,
--units of the measured files, µm for the static test's displacements; all else SI.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from ballscrew_ros.analysis import calibrate, calibration_run, static_fit
from ballscrew_ros.analysis.loaders import LoadError
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError
from ballscrew_ros.solvers.errors import ConvergenceError

PROG = "ballscrew-calibrate"
L, S, R, St = (
    calibration_run.LogInputs,
    calibration_run.SlipInputs,  # the defaults
    calibration_run.ResonanceInputs,
    calibration_run.StaticInputs,
)


def _common(p: argparse.ArgumentParser, several_logs: bool) -> None:
    p.add_argument(
        "--measured",
        required=several_logs,
        metavar="FILE",
        action="append" if several_logs else "store",
        help="measured log (any format ballscrew-compare reads)"
        + ("; repeat, one per --feed-mm-min" if several_logs else ""),
    )
    p.add_argument("--channel", metavar="NAME", help="column, .mat field or bag topic")
    p.add_argument("--rate", type=float, metavar="HZ", help="sample rate without a time column")
    p.add_argument("--rate-field", metavar="NAME", help=".mat field holding the sample rate")
    p.add_argument(
        "--units",
        choices=("g", "m/s2"),
        default=L.units,
        help="units of the measured channel (default m/s2)",
    )
    p.add_argument("--axis", choices=("x", "y", "z"), default=L.axis, help="bag axis (default z)")
    p.add_argument("--params", metavar="FILE", help="model parameters to start from")
    p.add_argument(
        "--position",
        type=float,
        default=L.position,
        metavar="XI",
        help="nut position ξ of the measurement (default %(default)s)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="kind", required=True)

    h = sub.add_parser(
        "hammer", help="damping ratio from an impulse response or an FRF (half-power bandwidth)"
    )
    _common(h, several_logs=False)
    h.add_argument(
        "--frf",
        metavar="FILE",
        help="a measured FRF table (frequency and magnitude, or real and imag) "
        "instead of --measured",
    )
    h.add_argument("--excitation", metavar="FILE", help="hammer force record (optional)")
    h.add_argument("--excitation-channel", metavar="NAME", help="channel of --excitation")
    h.add_argument("--band", metavar="LO:HI", help="band holding the mode [Hz]")
    h.add_argument(
        "--mass",
        type=float,
        metavar="KG",
        help="mass for c = 2ζmω_p (default: geometry.table_mass)",
    )

    s = sub.add_parser("slip", help="slip factor from logs at several feed speeds")
    _common(s, several_logs=True)
    s.add_argument(
        "--feed-mm-min",
        type=float,
        action="append",
        required=True,
        metavar="V",
        help="feed of each --measured log, in the same order [mm/min]",
    )
    s.add_argument(
        "--resolution",
        type=float,
        default=S.resolution,
        metavar="HZ",
        help="envelope-spectrum bin width (default 0.1 Hz)",
    )
    s.add_argument("--envelope-band", metavar="LO:HI", help="band-pass before the envelope")
    s.add_argument(
        "--window",
        type=float,
        default=S.window,
        metavar="PCT",
        help="search ± PCT %% around each prediction (default 10)",
    )
    s.add_argument(
        "--harmonic",
        type=int,
        default=S.harmonic,
        metavar="K",
        help="fit the K-th harmonic of the passage line (default 1)",
    )

    r = sub.add_parser(
        "resonance",
        help="preload (or a stiffness parameter) that puts the "
        "model's main axial mode at the measured one",
    )
    _common(r, several_logs=False)
    r.add_argument(
        "--measured-hz",
        type=float,
        metavar="F",
        help="the measured resonance, instead of finding it in --measured",
    )
    r.add_argument(
        "--measured-sigma-hz",
        type=float,
        metavar="S",
        help="its uncertainty (default: 0 with --measured-hz; the fit's standard "
        "error with --measured)",
    )
    r.add_argument("--band", metavar="LO:HI", help="band holding the resonance in --measured")
    r.add_argument(
        "--resolution",
        type=float,
        default=R.resolution,
        metavar="HZ",
        help="Welch bin width for --measured (default 2 Hz)",
    )
    r.add_argument(
        "--parameter",
        choices=tuple(calibrate.RESONANCE_PARAMETERS),
        default=R.parameter,
        help="what to fit (default: the preload)",
    )
    r.add_argument(
        "--force-z",
        type=float,
        default=R.force_z,
        metavar="N",
        help="constant axial load during the measurement [N]",
    )

    st = sub.add_parser(
        "static", help="contact stiffness scale and preload from a static load–deflection test"
    )
    st.add_argument(
        "--measured",
        required=True,
        metavar="FILE",
        help="CSV with columns force_n, z_um [µm] and optionally position (ξ), "
        "preload_factor, group",
    )
    st.add_argument("--params", metavar="FILE", help="model parameters to start from")
    st.add_argument(
        "--position",
        type=float,
        default=St.position,
        metavar="XI",
        help="nut position ξ of rows without a position column (default %(default)s)",
    )
    st.add_argument(
        "--relative",
        action="store_true",
        help="only differences were measured: one unknown zero offset for all rows",
    )
    st.add_argument(
        "--preload-as",
        choices=tuple(static_fit.PRELOAD_AS),
        default=St.preload_as,
        help="fit the preload as the interference δ0 (default) or as the force F_p",
    )
    st.add_argument(
        "--noise-um",
        type=float,
        metavar="S",
        help="known gauge noise (1σ) [µm] for the uncertainties (default: from the residuals)",
    )
    st.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    return parser


def run(args: argparse.Namespace) -> int:
    kind = calibration_run.KINDS[args.kind]
    cal, params_path = calibration_run.run_calibration(
        kind(**{f.name: getattr(args, f.name) for f in dataclasses.fields(kind)})
    )
    for line in cal.value_lines() + cal.notes:
        print(line)
    if cal.table is not None:
        print(cal.table)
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
