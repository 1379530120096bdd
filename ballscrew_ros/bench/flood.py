# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-bench flood`: what a stream of invalid commands costs the node.

Starts `ballscrew-axis` (speed_factor 1, /diagnostics every second) and runs the stress suite's
flood (ballscrew_ros/stress/flood.py) with NaN cmd_vel: the imu rate this subscriber receives and
the RTF and tick p99 from /diagnostics for ``--seconds`` quietly, then for as long again under
``--rate`` Hz of NaN commands; prints both, the node's rejected and lost command counts, and the
ratio of the RTFs; the last line is one JSON object. Figures on a loaded machine are
pessimistic: compare the ratio. Also ``python -m ballscrew_ros.bench.flood``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.stress.flood import Window, flood
from ballscrew_ros.stress.rig import AxisNode, Probe


def print_window(name: str, w: Window) -> None:
    print(
        f"{name:>22}: imu {w.received_imu_hz:7.1f} Hz  rtf {w.rtf:.3f}  tick p99 "
        f"{w.tick_p99_ms:8.2f} ms  rejected {w.rejected}  lost {w.lost}"
    )


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(prog="ballscrew-bench flood", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0, help="each phase [s, wall]")
    ap.add_argument("--rate", type=float, default=2000.0, help="NaN cmd_vel per second [Hz]")
    ap.add_argument("--domain", type=int, default=29, help="ROS_DOMAIN_ID")
    ap.add_argument(
        "--dt",
        type=float,
        help="model.integrator.dt [s] (default: the node's; a "
        "servo drive needs servo.cycle a whole multiple of it)",
    )
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ballscrew-flood-") as tmp:
        params = {"diagnostics_period": 1.0}
        if args.dt is not None:
            params["model.integrator.dt"] = args.dt
        axis = AxisNode(args.domain, Path(tmp) / "node.log", params)
        probe = Probe(args.domain, "flood_bench")
        try:
            f = flood(axis, probe, "nan", args.rate, args.seconds, quiet_s=args.seconds)
        except RuntimeError as exc:
            print(f"ballscrew-bench flood: {exc}", file=sys.stderr)
            return 1
        finally:
            probe.close()
            axis.stop()
    print_window("quiet", f.quiet)
    print_window(f"{args.rate:g} Hz NaN cmd_vel", f.flooded)
    print(f"rtf under flood / quiet: {f.rtf_ratio:.3f}")
    print(
        json.dumps(
            {
                "quiet": dataclasses.asdict(f.quiet),
                "flood": dataclasses.asdict(f.flooded),
                "rtf_ratio": f.rtf_ratio,
                "sent": f.sent,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
