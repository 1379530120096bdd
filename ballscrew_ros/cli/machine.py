# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-machine`: a three-axis machine, X, Y and Z feed axes in the namespaces /x_axis,
/y_axis, /z_axis with their own parameter files (config/machine/), without ROS launch (the
pip-only equivalent of `ros2 launch ballscrew_ros machine.launch.py`, TF publishers aside).

    ballscrew-machine [--axes x,y,z] [--config-dir DIR] [--one-process] [--ros-args ...]

ROS arguments after --ros-args go to every axis (e.g. -p speed_factor:=0.5). SIGINT/SIGTERM stop
every axis and finalize their recordings.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import ParameterError
from ballscrew_ros.ros.machine import AXES, MACHINE_CONFIG, machine_axes


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="ballscrew-machine", description=__doc__.splitlines()[0], allow_abbrev=False
    )
    ap.add_argument(
        "--axes",
        default=",".join(AXES),
        help="comma-separated axes, each with <axis>_axis.yaml (default x,y,z)",
    )
    ap.add_argument(
        "--config-dir",
        type=Path,
        default=MACHINE_CONFIG,
        help="folder of the <axis>_axis.yaml files (default: the shipped ones)",
    )
    ap.add_argument(
        "--one-process",
        action="store_true",
        help="every axis in this process on one executor (default: a process each)",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    argv = sys.argv[1:] if argv is None else argv
    ours, ros = (
        (argv[: argv.index("--ros-args")], argv[argv.index("--ros-args") + 1 :])
        if "--ros-args" in argv
        else (argv, [])
    )
    args = parser().parse_args(ours)
    try:
        axes = machine_axes([a.strip() for a in args.axes.split(",") if a.strip()], args.config_dir)
    except ParameterError as exc:
        print(f"ballscrew-machine: {exc}", file=sys.stderr)
        return 2
    if not axes:
        print("ballscrew-machine: --axes names no axis", file=sys.stderr)
        return 2
    if args.one_process:
        from ballscrew_ros.ros.machine import run_one_process

        return run_one_process(axes, ros)
    from ballscrew_ros.ros.machine import start_processes, wait_processes

    return wait_processes(start_processes(axes, ros))


if __name__ == "__main__":
    sys.exit(main())
