# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-sim`: the offline simulator (`run` a scenario, or the `static` equilibrium).

Edges: --feed-mm-min (mm/min), --rpm (screw rpm) and µm in the summary; all else SI.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ballscrew_ros.axis.settings import node_values
from ballscrew_ros.cli.node_params import add_node_params
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.operating_point import Load, checked_hz
from ballscrew_ros.params import ParameterError, parse_overrides, read_yaml
from ballscrew_ros.sim_outputs import simulate_to_folder
from ballscrew_ros.simulate import Scenario, build_scenario, scenario_from_mapping, static_summary
from ballscrew_ros.solvers.backend import BACKENDS, DEFAULT_BACKEND


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--position",
        type=float,
        help="nut position ξ = z_nut/L at the start (0–1; default: the node's start_position)",
    )
    for axis in "xyz":
        p.add_argument(
            f"--force-{axis}", type=float, help=f"constant {axis} force on the worktable [N]"
        )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="GROUP.KEY=VALUE",
        help="override a parameter of config/ballscrew.yaml, or a cascade servo "
        "setting servo.* with --set drive.model=servo (repeatable)",
    )
    p.add_argument(
        "--params", metavar="FILE", help="parameter YAML (partial tree) over the defaults"
    )
    add_node_params(p)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-sim", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="time integration of a scenario; writes CSV, NPZ, PNG")
    run.add_argument("--scenario", metavar="FILE", help="scenario YAML (flags override it)")
    feed = run.add_mutually_exclusive_group()
    feed.add_argument("--feed-mm-min", type=float, help="worktable feed [mm/min]")
    feed.add_argument("--feed-m-s", type=float, help="worktable feed [m/s]")
    feed.add_argument("--rpm", type=float, help="screw speed [rpm]")
    for axis in "xyz":
        run.add_argument(
            f"--excite-{axis}",
            type=float,
            help=f"harmonic {axis} force amplitude A on the worktable [N]",
        )
    run.add_argument(
        "--excite-freq",
        type=float,
        help="excitation frequency f [Hz] (A sin 2πft), as the node's "
        "excitation.frequency and a program's FREQ=; a scenario's omega is ω = "
        "2πf [rad/s]",
    )
    run.add_argument(
        "--duration", type=float, help=f"simulated time [s] (default {Scenario.duration:g})"
    )
    run.add_argument("--dt", type=float, help="Newmark step [s] (default integrator.dt)")
    run.add_argument("--output-period", type=float, help="output sample period [s]")
    run.add_argument(
        "--fixed-position",
        action="store_true",
        help="hold ξ constant (the paper) instead of following the travel",
    )
    run.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND)
    run.add_argument("--out", metavar="DIR", help="output folder (default: none written)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    _common(run)
    static = sub.add_parser("static", help="static equilibrium as JSON")
    _common(static)
    return ap


def _scenario_values(args: argparse.Namespace) -> dict[str, Any]:
    values: dict[str, Any] = {}
    if getattr(args, "scenario", None):
        values = scenario_from_mapping(read_yaml(args.scenario), args.scenario)
    force = list(values.get("force", Load().force))  # a flag sets one component
    amplitude = list(values.get("amplitude", Load().amplitude))
    for i, axis in enumerate("xyz"):
        if getattr(args, f"force_{axis}") is not None:
            force[i] = getattr(args, f"force_{axis}")
        if getattr(args, f"excite_{axis}", None) is not None:
            amplitude[i] = getattr(args, f"excite_{axis}")
    values["force"], values["amplitude"] = tuple(force), tuple(amplitude)
    if any(getattr(args, k, None) is not None for k in ("feed_mm_min", "feed_m_s", "rpm")):
        for k in ("feed_mm_min", "feed_m_s", "rpm"):
            values[k] = getattr(args, k)
    if getattr(args, "excite_freq", None) is not None:  # f [Hz] → the scenario's ω [rad/s]
        values["omega"] = checked_hz("--excite-freq", args.excite_freq, ParameterError)
    for flag, key in (
        ("position", "position"),
        ("duration", "duration"),
        ("dt", "dt"),
        ("output_period", "output_period"),
    ):
        if getattr(args, flag, None) is not None:
            values[key] = getattr(args, flag)
    if getattr(args, "fixed_position", False):
        values["fixed_position"] = True
    return values


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        overrides = parse_overrides(args.set)
        values = _scenario_values(args)
        scenario = build_scenario(values, overrides, args.params, node_values(args.node_params))
        if args.command == "static":
            print(
                json.dumps(
                    static_summary(
                        scenario.params,
                        scenario.position,
                        scenario.load.force,
                        scenario.cascade,
                        scenario.axial_weight,
                    ),
                    indent=2,
                )
            )
            return 0
        bar = None
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=100, unit="%", desc="simulating", file=sys.stderr)

        def progress(share: float) -> None:
            if bar is not None:
                bar.update(round(share * 100) - bar.n)

        run = simulate_to_folder(
            scenario, Path(args.out) if args.out else None, args.backend, progress
        )
        if bar is not None:
            bar.close()
        print(json.dumps(run.summary))
        return 0
    except (BallscrewError, OSError) as exc:  # what the package refused, a file it cannot write
        print(f"ballscrew-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
