# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-demo`: the virtual axis driven by a CNC part program, recorded to a bag.

Starts the feed_axis node in a subprocess (localhost discovery; its own ROS_DOMAIN_ID unless one
is set) with recording on, stamped in ROS time (the node clock when the model starts, plus model
time: the bag lies next to any other recording of the day, not at 1970), and runs the shipped
part program config/programs/demo.nc on it live (one joint_trajectory per block,
ballscrew-program's client): a rapid, feeds at 200/400/600/800 mm/min under a 5000 N axial
load, and dwells with a 30 N and a 60 N shaker sine at 170, 200 and 230 Hz (the paper's
harmonic test). Prints the per-block table, the summary JSON line and where the bag is. The
node runs the servo drive (config/feed_axis.yaml), so the table gives each block's peak
following error against the commanded position and its peak and RMS motor torque (from the
node's servo/state); with ``--set model.drive.model:=kinematic`` the torque columns are "-".
Edges: mm and µm in the table, all else SI.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
from datetime import datetime
from pathlib import Path

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import DEFAULT_CONFIG
from ballscrew_ros.ros.environment import local_ros_env

DEFAULT_DOMAINS = range(90, 102)  # the demo's own domain when ROS_DOMAIN_ID is not set
PROGRAM = DEFAULT_CONFIG.parent / "programs" / "demo.nc"
START_POSITION = 0.3  # ξ: program zero
QUICK = 0.1  # --quick: a tenth of every travel and dwell,
QUICK_LEAD = 0.05  # and a shorter rest under each new load [s]


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-demo", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", metavar="DIR", help="run folder (default runs/demo-<timestamp>; never overwritten)"
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="a tenth of every travel and dwell, 50 ms rest per new load (CI)",
    )
    ap.add_argument(
        "--program",
        default=str(PROGRAM),
        metavar="FILE.nc",
        help="part program to run (default: the shipped demo.nc)",
    )
    ap.add_argument(
        "--speed-factor",
        type=float,
        default=1.0,
        help="model time per wall time; 0 = as fast as possible (default 1)",
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="extra node parameter, e.g. model.integrator.dt:=1e-5 (repeatable)",
    )
    return ap


def _domain_env() -> dict[str, str]:
    """The user's ROS_DOMAIN_ID, or one of the demo's own; discovery on this machine."""
    domain = os.environ.get("ROS_DOMAIN_ID") or DEFAULT_DOMAINS[os.getpid() % len(DEFAULT_DOMAINS)]
    return local_ros_env(int(domain))


def _model_overrides(items: list[str]) -> dict[str, str]:
    """The model.* node parameters of --set, as model parameter overrides (for planning)."""
    return {
        name.removeprefix("model."): value
        for name, _, value in (item.partition(":=") for item in items)
        if name.startswith("model.")
    }


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.bag.reader import bag_info
    from ballscrew_ros.cli.program import format_table
    from ballscrew_ros.file_input import MAX_TEXT_BYTES, read_text
    from ballscrew_ros.motion.gcode import ProgramError, parse, scaled
    from ballscrew_ros.params import ParameterError, load_params

    if args.speed_factor < 0 or not math.isfinite(args.speed_factor):
        print(f"ballscrew-demo: --speed-factor {args.speed_factor:g} must be ≥ 0", file=sys.stderr)
        return 2
    try:
        program = parse(read_text(args.program, MAX_TEXT_BYTES, "part program", ProgramError))
        params = load_params(None, _model_overrides(args.set) or None)
    except (OSError, UnicodeDecodeError, ProgramError, ParameterError) as exc:
        print(f"ballscrew-demo: {args.program}: {exc}", file=sys.stderr)
        return 2
    if args.quick:
        program = scaled(program, QUICK)
    out = Path(args.out or f"runs/demo-{datetime.now():%Y%m%d-%H%M%S}")
    if out.exists():
        print(f"ballscrew-demo: {out} exists; refusing to overwrite it", file=sys.stderr)
        return 2
    try:
        out.mkdir(parents=True)
    except OSError as exc:
        print(f"ballscrew-demo: cannot create {out}: {exc.strerror}", file=sys.stderr)
        return 2
    bag = out.resolve() / "bag"
    env = _domain_env()
    cmd = [
        sys.executable,
        "-m",
        "ballscrew_ros.cli.axis",
        "--ros-args",
        "-p",
        f"speed_factor:={args.speed_factor}",
        "-p",
        f"start_position:={START_POSITION}",
        "-p",
        f"record.path:={bag}",
    ]
    for item in args.set:
        cmd += ["-p", item]
    print(f"feed_axis on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; node log: {out / 'axis.log'}")
    from ballscrew_ros.motion.program import LOAD_LEAD
    from ballscrew_ros.ros.program_client import LiveError, run_live

    with open(out / "axis.log", "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            live = run_live(
                program,
                params,
                out.resolve(),
                domain_id=int(env["ROS_DOMAIN_ID"]),
                wait=300.0,
                lead=QUICK_LEAD if args.quick else LOAD_LEAD,
            )
        except (LiveError, ProgramError) as exc:
            print(f"ballscrew-demo: {exc} (see {out / 'axis.log'})", file=sys.stderr)
            return 1
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                proc.wait(60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    print(format_table(live.run))
    print(json.dumps(live.run.summary))
    try:
        info = bag_info(bag)
    except BagError as exc:
        print(f"ballscrew-demo: the recording is not readable: {exc}", file=sys.stderr)
        return 1
    meta = info.metadata
    print(
        f"\nrecorded {meta.message_count} messages on {len(meta.topics)} topics, "
        f"{meta.duration_ns * 1e-9:.3f} s of model time: {bag}"
    )
    print(
        f"open {info.mcap_path} in Foxglove or Lichtblick (Open local file), or: "
        f"ballscrew-bag info {bag}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
