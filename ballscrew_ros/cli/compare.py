# SPDX-License-Identifier: Apache-2.0
"""ballscrew-compare: a measured accelerometer log against a simulated run (or alone).

Writes metrics.json, four PNGs, report.md and report.html into --out. Units at the edges:
--feed-mm-min in mm/min, --units of the measured file (g or m/s²); everything inside and in the
outputs is SI.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from ballscrew_ros.analysis import signals
from ballscrew_ros.analysis.compare_run import CompareInputs, run_compare, summary_lines
from ballscrew_ros.analysis.loaders import LoadError
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError

PROG = "ballscrew-compare"
D = CompareInputs  # the defaults


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument(
        "--measured",
        required=True,
        metavar="FILE",
        help="measured log: .csv/.tsv/.txt, .mat, .wav, .mcap or a bag folder",
    )
    p.add_argument(
        "--sim",
        metavar="FILE",
        help="simulated run: a bag recorded by the node, or the simulator's output "
        "folder (timeseries.npz/.csv)",
    )
    p.add_argument(
        "--channel",
        metavar="NAME",
        help="measured channel: column name or index, .mat variable or struct field "
        "(bearing.gs), or bag topic",
    )
    p.add_argument(
        "--sim-channel",
        metavar="NAME",
        help="simulated channel (default: the worktable's z acceleration)",
    )
    p.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="sample rate of the measured file when it has no time column (overrides one)",
    )
    p.add_argument("--rate-field", metavar="NAME", help=".mat field holding the sample rate")
    p.add_argument(
        "--units",
        choices=("g", "m/s2"),
        default=D.units,
        help="units of the measured channel (default m/s2)",
    )
    p.add_argument("--time-column", metavar="NAME", help="time column of a table [s]")
    p.add_argument(
        "--axis",
        choices=("x", "y", "z"),
        default=D.axis,
        help="axis of a bag's acceleration vector (default z)",
    )
    p.add_argument(
        "--feed-mm-min",
        type=float,
        metavar="V",
        help="feed speed of the run [mm/min] (default: the simulated run's mean)",
    )
    p.add_argument("--params", metavar="FILE", help="model parameter YAML for the prediction")
    p.add_argument(
        "--bearing",
        "--bearing-geometry",
        dest="bearing",
        metavar="SPEC",
        help="predict for a radial ball bearing instead of the ball screw: "
        "balls=8,ball_mm=5.969,pitch_mm=31.623,angle_deg=0,shaft_hz=25",
    )
    p.add_argument(
        "--bearing-ring",
        choices=("inner", "outer"),
        default=D.bearing_ring,
        help="passage over which ring of --bearing (default inner, the rotating one)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="report folder (created)")
    p.add_argument(
        "--resolution",
        type=float,
        default=D.resolution,
        metavar="HZ",
        help="Welch bin width (default 1 Hz); the record must last 1/HZ or longer",
    )
    p.add_argument(
        "--envelope-resolution",
        type=float,
        metavar="HZ",
        help="envelope-spectrum bin width (default: --resolution)",
    )
    p.add_argument(
        "--peaks", type=int, default=D.peaks, metavar="N", help="peaks listed (default 10)"
    )
    p.add_argument(
        "--offset",
        choices=signals.OFFSET_MODES,
        default=D.offset,
        help="offset removal: mean (DC), linear, gravity (1 g), none (default mean)",
    )
    p.add_argument("--bandpass", metavar="LO:HI", help="band-pass both records first [Hz]")
    p.add_argument(
        "--envelope-band",
        metavar="LO:HI",
        help="band-pass before the envelope, around a carrier resonance [Hz]",
    )
    p.add_argument(
        "--band", metavar="LO:HI", help="band of the spectral distance [Hz] (default: 0 to Nyquist)"
    )
    p.add_argument(
        "--common-rate",
        type=float,
        metavar="HZ",
        help="analysis rate (default: the lower of the two records' rates)",
    )
    p.add_argument(
        "--max-lag",
        type=float,
        metavar="S",
        help="largest time shift the alignment may use [s] (default: any)",
    )
    p.add_argument(
        "--passage-window",
        type=float,
        default=D.passage_window,
        metavar="PCT",
        help="search the passage line within ± PCT %% of the prediction (default 5)",
    )
    p.add_argument(
        "--harmonics",
        type=int,
        default=D.harmonics,
        metavar="N",
        help="predicted harmonics marked on the envelope plot (default 3)",
    )
    p.add_argument(
        "--excitation",
        metavar="FILE",
        help="known excitation (force) record, for the FRF H1 and coherence",
    )
    p.add_argument("--excitation-channel", metavar="NAME", help="channel of --excitation")
    p.add_argument("--frf-band", metavar="LO:HI", help="band searched for the FRF peak [Hz]")
    p.add_argument(
        "--timestamp-refine",
        type=float,
        default=D.timestamp_refine,
        metavar="S",
        help="two bags are aligned by their timestamps first; the cross-correlation "
        "then searches ± S seconds (default 0.1; --max-lag overrides)",
    )
    o = p.add_argument_group("order analysis")
    o.add_argument(
        "--orders",
        action="store_true",
        help="order spectra (computed order tracking) of the envelope and the record, "
        "with the predicted ball-passage order marked",
    )
    o.add_argument(
        "--rpm",
        type=float,
        metavar="RPM",
        help="shaft (screw) speed [1/min] for --orders and, without a feed, the "
        "screw's characteristic lines (default: from --feed-mm-min, the "
        "bearing's shaft_hz or the simulated run)",
    )
    o.add_argument(
        "--speed-channel",
        metavar="NAME",
        help="a column/field/topic of the measured file with the speed over time",
    )
    o.add_argument(
        "--speed-units",
        choices=("rpm", "mm/min", "m/s"),
        default=D.speed_units,
        help="units of --speed-channel: shaft rpm or worktable feed (default mm/min)",
    )
    o.add_argument(
        "--order-resolution",
        type=float,
        default=D.order_resolution,
        metavar="ORDERS",
        help="order-spectrum bin width [orders] (default 0.02)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    result = run_compare(
        CompareInputs(**{f.name: getattr(args, f.name) for f in dataclasses.fields(CompareInputs)})
    )
    for line in summary_lines(result):
        print(line)
    print(f"report: {result.report_path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (LoadError, AnalysisError, ParameterError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
