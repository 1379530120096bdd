"""`ballscrew-sim`: the offline simulator (`run` a scenario, or the `static` equilibrium).

Edges: --feed-mm-min (mm/min), --rpm (screw rpm) and µm in the summary; all else SI.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError, parse_overrides, read_yaml
from ballscrew_ros.simulate import (RunResult, build_scenario, run_scenario,
                                    scenario_from_mapping, static_summary, summarize,
                                    timeseries_columns)
from ballscrew_ros.solvers.errors import ConvergenceError


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--position", type=float, help="nut position ξ = z_nut/L at the start (0–1)")
    for axis in "xyz":
        p.add_argument(f"--force-{axis}", type=float, help=f"constant {axis} force on the worktable [N]")
    p.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE",
                   help="override a parameter of config/ballscrew.yaml (repeatable)")
    p.add_argument("--params", metavar="FILE", help="parameter YAML (partial tree) over the defaults")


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
        run.add_argument(f"--excite-{axis}", type=float,
                         help=f"harmonic {axis} force amplitude A on the worktable [N]")
    run.add_argument("--excite-freq", type=float, help="excitation ω [rad/s] (A sin ωt)")
    run.add_argument("--duration", type=float, help="simulated time [s] (default 0.05)")
    run.add_argument("--dt", type=float, help="Newmark step [s] (default integrator.dt)")
    run.add_argument("--output-period", type=float, help="output sample period [s]")
    run.add_argument("--fixed-position", action="store_true",
                     help="hold ξ constant (the paper) instead of following the travel")
    run.add_argument("--backend", choices=("auto", "fast", "reference"), default="auto")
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
    force = list(values.get("force", (0.0, 0.0, 0.0)))
    amplitude = list(values.get("amplitude", (0.0, 0.0, 0.0)))
    for i, axis in enumerate("xyz"):
        if getattr(args, f"force_{axis}") is not None:
            force[i] = getattr(args, f"force_{axis}")
        if getattr(args, f"excite_{axis}", None) is not None:
            amplitude[i] = getattr(args, f"excite_{axis}")
    values["force"], values["amplitude"] = tuple(force), tuple(amplitude)
    if any(getattr(args, k, None) is not None for k in ("feed_mm_min", "feed_m_s", "rpm")):
        for k in ("feed_mm_min", "feed_m_s", "rpm"):
            values[k] = getattr(args, k)
    for flag, key in (("excite_freq", "omega"), ("position", "position"),
                      ("duration", "duration"), ("dt", "dt"), ("output_period", "output_period")):
        if getattr(args, flag, None) is not None:
            values[key] = getattr(args, flag)
    if getattr(args, "fixed_position", False):
        values["fixed_position"] = True
    return values


def write_outputs(result: RunResult, summary: dict[str, Any], out: Path) -> None:
    """timeseries.csv / .npz, summary.json and z.png (worktable z displacement and acceleration)."""
    out.mkdir(parents=True, exist_ok=True)
    cols = timeseries_columns(result.samples)
    np.savez_compressed(out / "timeseries.npz", **cols)
    names = list(cols)
    np.savetxt(out / "timeseries.csv", np.column_stack([cols[n] for n in names]), delimiter=",",
               header=",".join(names), comments="", fmt="%.10g")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s = result.samples
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    ax1.plot(s.t, s.q[:, 2] * 1e6, lw=0.8)
    ax1.set_ylabel("worktable z displacement [µm]")
    ax2.plot(s.t, (s.feed_acceleration + s.a[:, 2]), lw=0.6, color="tab:red")
    ax2.set_ylabel("worktable z acceleration [m/s²]")
    ax2.set_xlabel("time [s]")
    ax1.set_title(f"feed {result.scenario.feed_velocity * 60e3:.0f} mm/min, "
                  f"F0 = {result.scenario.force[2]:.0f} N, ξ = {result.scenario.position:g}; "
                  f"ball passage {result.ball_passage_hz:.4g} Hz")
    fig.tight_layout()
    fig.savefig(out / "z.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        overrides = parse_overrides(args.set)
        values = _scenario_values(args)
        scenario = build_scenario(values, overrides, args.params)
        if args.command == "static":
            print(json.dumps(static_summary(scenario.params, scenario.position, scenario.force),
                             indent=2))
            return 0
        if args.out and Path(args.out).exists() and any(Path(args.out).iterdir()):
            raise ParameterError(f"--out {args.out}: folder exists and is not empty; "
                                 "choose a new one (nothing is overwritten)")
        bar = None
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm
            bar = tqdm(total=100, unit="%", desc="simulating", file=sys.stderr)
        def progress(share: float) -> None:
            if bar is not None:
                bar.update(round(share * 100) - bar.n)
        result = run_scenario(scenario, backend=args.backend, progress=progress)
        if bar is not None:
            bar.close()
        summary = summarize(result)
        if args.out:
            write_outputs(result, summary, Path(args.out))
            summary["out"] = str(args.out)
        print(json.dumps(summary))
        return 0
    except (ParameterError, ConvergenceError, ValueError, OSError) as exc:
        print(f"ballscrew-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
