# SPDX-License-Identifier: Apache-2.0
"""ballscrew-twin: the model driven by a measured run's motion and force, compared with its
measured acceleration (per segment of constant feed and over the run), parameters fitted.

Writes DIR/twin.json, DIR/twin_timeseries.csv (simulated next to measured, one time base),
PNGs, DIR/report.md and, with --fit, DIR/params.yaml. Units at the edges: --position-units,
--velocity-units, --units of the measured file; everything inside and in the outputs is SI.
The run itself is analysis/twin_run.py's: this module parses, calls it and prints.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from ballscrew_ros.analysis import measured_run
from ballscrew_ros.analysis.loaders import LoadError
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.analysis.twin_run import TwinInputs, run_twin_folder, summary_lines
from ballscrew_ros.cli.node_params import add_node_params
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError
from ballscrew_ros.solvers.backend import BACKENDS
from ballscrew_ros.solvers.errors import ConvergenceError

PROG = "ballscrew-twin"
D = TwinInputs  # the defaults


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument(
        "--measured",
        required=True,
        metavar="FILE",
        help="the measured run: any format ballscrew-compare reads (a table's "
        "columns, or a bag's topics)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    m = p.add_mutually_exclusive_group(required=True)
    m.add_argument(
        "--position-col",
        "--position-topic",
        dest="position_channel",
        metavar="NAME",
        help="worktable position: a column, or a sensor_msgs/JointState topic (position[0])",
    )
    m.add_argument(
        "--velocity-col",
        "--velocity-topic",
        dest="velocity",
        metavar="NAME",
        help="feed velocity: a column, or a JointState topic (velocity[0])",
    )
    p.add_argument(
        "--position-units",
        choices=tuple(measured_run.POSITION_UNITS),
        default=D.position_units,
        help="units of the position (default %(default)s; a bag's JointState is in m: give m)",
    )
    p.add_argument(
        "--velocity-units",
        choices=tuple(measured_run.VELOCITY_UNITS),
        default=D.velocity_units,
        help="units of the velocity (default %(default)s)",
    )
    p.add_argument(
        "--force-col",
        "--force-topic",
        dest="force",
        metavar="NAME",
        help="axial force on the table [N]: a column, or a "
        "geometry_msgs/WrenchStamped topic (optional)",
    )
    p.add_argument(
        "--torque-col",
        "--torque-topic",
        dest="motor",
        metavar="NAME",
        help="measured motor torque or current to compare with the servo drive's "
        "(needs --set drive.model=servo): a column, or a sensor_msgs/JointState "
        "topic (the effort of --motor-joint)",
    )
    p.add_argument(
        "--torque-units",
        choices=measured_run.MOTOR_UNITS,
        default=D.torque_units,
        help="units of the motor channel: N m, or A for a current (torque = "
        "drive.torque_constant × current)",
    )
    p.add_argument(
        "--motor-joint",
        default=D.motor_joint,
        metavar="NAME",
        help="the joint whose effort a JointState motor topic gives "
        "(default feed_axis_motor_joint)",
    )
    p.add_argument(
        "--accel-col",
        "--accel-topic",
        dest="accel",
        required=True,
        metavar="NAME",
        help="worktable acceleration along the axis: a column, or a sensor_msgs/Imu topic",
    )
    p.add_argument(
        "--units",
        choices=("g", "m/s2"),
        default=D.units,
        help="units of the acceleration (default %(default)s)",
    )
    p.add_argument(
        "--axis",
        choices=("x", "y", "z"),
        default=D.axis,
        help="axis of a bag's acceleration and force vectors (default %(default)s)",
    )
    p.add_argument("--time-col", metavar="NAME", help="time column of a table [s]")
    p.add_argument("--rate", type=float, metavar="HZ", help="sample rate of a table without one")
    p.add_argument(
        "--position",
        type=float,
        default=D.position,
        metavar="XI",
        help="nut position ξ where the log's position is zero (default %(default)s)",
    )
    p.add_argument("--params", metavar="FILE", help="model parameter YAML to start from")
    add_node_params(p)
    p.add_argument("--dt", type=float, metavar="S", help="integrator step (default: the params')")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="GROUP.KEY=VALUE",
        help="override a model parameter, or a cascade servo setting servo.* with "
        "--set drive.model=servo (repeatable), as ballscrew-program run",
    )
    p.add_argument(
        "--output-rate",
        type=float,
        metavar="HZ",
        help="rate of the simulated run and of the analysis (default: the "
        "acceleration's, rounded to whole integrator steps)",
    )
    p.add_argument("--backend", choices=BACKENDS, default=D.backend)
    p.add_argument(
        "--fit",
        metavar="LIST",
        help="parameters to identify: damping, preload, stiffness_scale, slip "
        "(comma-separated; or dotted parameter keys); drive.friction_viscous "
        "and drive.friction_coulomb from the measured motor torque "
        "(--torque-col, servo mode)",
    )
    p.add_argument(
        "--static-test",
        metavar="CSV",
        help="a load–deflection test (columns force_n, z_um, optional position, "
        "preload_factor, group; as ballscrew-calibrate static): "
        "contact.stiffness_scale and the preload are fitted to it first",
    )
    p.add_argument(
        "--static-relative",
        action="store_true",
        help="the static test's rows share one unknown zero offset",
    )
    p.add_argument(
        "--frf-band",
        metavar="LO:HI",
        help="FRF fit band [Hz] (default: around the measured axial resonance)",
    )
    p.add_argument(
        "--resolution",
        type=float,
        default=D.resolution,
        metavar="HZ",
        help="Welch and FRF bin width (default %(default)s Hz)",
    )
    p.add_argument(
        "--max-lag",
        type=float,
        default=D.max_lag,
        metavar="S",
        help="largest lag the alignment may find (default %(default)s s)",
    )
    p.add_argument(
        "--motion-cutoff",
        type=float,
        default=D.motion_cutoff,
        metavar="HZ",
        help="zero-phase low-pass of the motion before differentiating (default %(default)s Hz)",
    )
    p.add_argument(
        "--band",
        metavar="LO:HI",
        help="band of the spectral distance [Hz], as ballscrew-compare's (default: 0 to Nyquist)",
    )
    p.add_argument(
        "--envelope-band",
        metavar="LO:HI",
        help="band-pass before the envelope (and the envelope order spectrum) [Hz]",
    )
    p.add_argument(
        "--order-resolution",
        type=float,
        metavar="ORDERS",
        help="order bin width (default: 4 bins over the run's screw revolutions)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    done = run_twin_folder(
        TwinInputs(**{f.name: getattr(args, f.name) for f in dataclasses.fields(TwinInputs)})
    )
    for line in summary_lines(done):
        print(line)
    print(f"report: {done.report_path}")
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
