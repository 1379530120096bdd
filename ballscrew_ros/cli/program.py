# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-program`: run a G-code part program on the axis, offline (`run`) or on a running
feed_axis node (`live`), and print its per-block table and a summary JSON line.

Edges: program units (mm or inch) and F in units/min in the program; the table in mm and µm;
the summary JSON in SI (m, s, m/s, m/s²).

Exit codes: 0 done; 1 the node is not there or stopped answering (live); 2 a program or
parameter that cannot run (line and word named; a LOAD beyond limits.max_force: the shipped
one offline, the node's live); 3 the model left the physical envelope (travel, speed,
contact: the run is stopped there); 130 / 143 live, stopped by SIGINT / SIGTERM (the axis held,
the recording the program started closed, where it stopped printed).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

from ballscrew_ros.axis.settings import node_values
from ballscrew_ros.cli.node_params import add_node_params
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.file_input import MAX_TEXT_BYTES, read_text
from ballscrew_ros.motion.gcode import ProgramError, parse
from ballscrew_ros.motion.program import EnvelopeError, OfflineRun, ProgramRun, run_offline
from ballscrew_ros.node_settings import axial_weight, cascade_overrides, node_defaults
from ballscrew_ros.params import ModelParams, parse_overrides
from ballscrew_ros.session import default_limits
from ballscrew_ros.solvers.backend import BACKENDS, DEFAULT_BACKEND

COLUMNS = (
    ("block", "block", "{:d}", 1),
    ("line", "line", "{:d}", 1),
    ("target mm", "target_m", "{:.3f}", 1e3),
    ("duration s", "duration_s", "{:.3f}", 1),
    ("peak FE µm", "peak_following_error_m", "{:.2f}", 1e6),
    ("z RMS µm", "vibration_rms_m", "{:.4f}", 1e6),
    ("z p2p µm", "vibration_p2p_m", "{:.3f}", 1e6),
    ("loaded balls", "loaded_balls", "{:.1f}", 1),
    ("T peak N·m", "peak_torque_nm", "{:.2f}", 1),
    ("T rms N·m", "rms_torque_nm", "{:.2f}", 1),
)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-program", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="offline through the model, as fast as possible")
    live = sub.add_parser("live", help="on a running feed_axis node (joint_trajectory per block)")
    for p in (run, live):
        p.add_argument("program", metavar="PROGRAM.nc")
        p.add_argument("--axis-letter", default="Z", help="the axis word driven (default Z)")
        p.add_argument("--quiet", action="store_true", help="print only the summary JSON line")
        p.add_argument("--params", metavar="FILE", help="model parameter YAML over the defaults")
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="GROUP.KEY=VALUE",
            help="override a model parameter, or a cascade servo setting servo.* "
            "with --set drive.model=servo (repeatable)",
        )
    run.add_argument("--out", metavar="DIR", help="write the time series, table and PNGs here")
    add_node_params(run)
    run.add_argument(
        "--position",
        type=float,
        help="program zero: the nut's start position ξ = z/L (default: the node's "
        f"start_position, {node_defaults()['start_position']:g} shipped)",
    )
    run.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND)
    live.add_argument(
        "--out",
        metavar="DIR",
        default=".",
        help="where the node records when it is not recording yet (DIR/bag)",
    )
    live.add_argument("--node", default="/feed_axis", help="the node's full name")
    live.add_argument(
        "--timeout",
        type=float,
        default=600.0,
        help="give up when the node does not answer, or its model time stands still, for this "
        "long [s] (a program runs as long as the node runs it)",
    )
    return ap


def format_table(run: ProgramRun) -> str:
    head = [c[0] for c in COLUMNS]
    body = [
        [
            (
                "-"
                if isinstance(r[key], float) and math.isnan(r[key])
                else fmt.format(r[key] * scale if scale != 1 else r[key])
            )
            for _, key, fmt, scale in COLUMNS
        ]
        for r in run.rows
    ]
    width = [
        max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)
    ]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, width))]
    lines += ["  ".join(x.rjust(w) for x, w in zip(b, width)) for b in body]
    return "\n".join(lines)


def write_outputs(out: Path, result: OfflineRun, run: ProgramRun, params: ModelParams) -> None:
    """Time series (NPZ: ballscrew-sim's columns, with the drive's in servo mode, and the
    set-point and following error), the table (CSV), the summary (JSON) and two PNGs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ballscrew_ros.simulate import timeseries_columns

    s = result.samples
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        out / "timeseries.npz",
        allow_pickle=False,
        **timeseries_columns(s, params),
        setpoint=s.setpoint,
        following_error=s.following_error(),
    )
    with open(out / "blocks.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(run.rows[0]) if run.rows else ["block"])
        w.writeheader()
        w.writerows(run.rows)
    (out / "summary.json").write_text(json.dumps(run.summary, indent=2) + "\n")
    zero = result.zero
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    a1.plot(s.t, (s.setpoint - zero) * 1e3, lw=0.8, label="commanded")
    a1.plot(s.t, (s.nut_position + s.q[:, 2] - zero) * 1e3, lw=0.8, ls="--", label="actual")
    a1.set_ylabel("travel [mm]")
    a1.legend()
    a2.plot(s.t, s.following_error() * 1e6, lw=0.6, color="tab:red")
    a2.set_ylabel("following error [µm]")
    a2.set_xlabel("model time [s]")
    fig.tight_layout()
    fig.savefig(out / "position.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(s.t, s.q[:, 2] * 1e6, lw=0.6)
    for start in result.starts:
        if math.isfinite(start):
            ax.axvline(start, color="grey", lw=0.5)
    ax.set_ylabel("worktable z_w [µm]")
    ax.set_xlabel("model time [s] (lines: block starts)")
    fig.tight_layout()
    fig.savefig(out / "vibration.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        text = read_text(args.program, MAX_TEXT_BYTES, "part program", ProgramError)
        # offline: the node's parameters (--node-params, else the shipped); live: the node's own
        node = node_values(getattr(args, "node_params", None))
        program = parse(
            text,
            args.axis_letter,
            max_force=(node.values["limits.max_force"] if args.command == "run" else None),
        )
        model_set, cascade = cascade_overrides(parse_overrides(args.set), node.values)
        params = node.load(args.params, model_set)
        cascade_settings = cascade(params)
        for w in program.warnings:
            print(f"ballscrew-program: warning: {w}", file=sys.stderr)
        if args.command == "run":
            if args.out:
                from ballscrew_ros.sim_outputs import check_out_folder  # matplotlib: with --out

                check_out_folder(Path(args.out))
            result = run_offline(
                program,
                params,
                position=node.values["start_position"] if args.position is None else args.position,
                output_period=1.0 / node.values["publish_rate"],
                backend=args.backend,
                limits=default_limits(params, node=node.values),
                cascade=cascade_settings,
                axial_weight=axial_weight(node.values, params),
            )
            run = result.run
            if args.out:
                write_outputs(Path(args.out), result, run, params)
        else:
            from ballscrew_ros.ros.program_client import LiveError, LiveInterrupted, run_live

            try:
                live = run_live(
                    program, params, Path(args.out).resolve(), node=args.node, wait=args.timeout
                )
            except LiveInterrupted as exc:
                print(f"ballscrew-program: {exc}", file=sys.stderr)
                return exc.exit_code
            except LiveError as exc:
                print(f"ballscrew-program: {exc}", file=sys.stderr)
                return 1
            run = live.run
            run.summary["bag"] = str(live.bag)
        if not args.quiet:
            print(format_table(run))
        print(json.dumps(run.summary))
        return 0
    except EnvelopeError as exc:
        print(f"ballscrew-program: error: {exc}", file=sys.stderr)
        return 3
    except (BallscrewError, OSError) as exc:  # what the message names, a file it cannot write
        print(f"ballscrew-program: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
