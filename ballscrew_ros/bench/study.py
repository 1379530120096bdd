# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the study runner: wall time of a 60-frequency stepped-sine sweep, up and down
(two tasks), with 1 worker (in-process) and with 2 (process pool), and the scaling ratio.

    ballscrew-bench study [--quick] [--points N] [--backend auto|fast|reference]

(or ``python -m ballscrew_ros.bench.study``).

Prints a table and one JSON line. Each run starts from an empty cache. The 8-DOF model at
ξ = 0.5, A_z = 3 kN, 600 rpm, dt = 1e-5 s, ω over 2000–2885 rad/s (MODEL.md §8 procedure).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
from pathlib import Path
from typing import Any

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.solvers.backend import BACKENDS, DEFAULT_BACKEND
from ballscrew_ros.study.runner import run_study
from ballscrew_ros.study.spec import study_from_mapping
from ballscrew_ros.study.tasks import SweepResult

OMEGA_START, OMEGA_STOP = 2000.0, 2885.0  # rad/s


def bench_study(points: int, backend: str) -> dict[str, Any]:
    """The study file of the benchmark, as a mapping."""
    return {
        "name": "bench_sweep",
        "kind": "sweep",
        "backend": backend,
        "model": {"integrator": {"dt": 1e-5}},
        "axis": {"position": 0.5, "screw_speed_rpm": 600},
        "load": {"amplitude": 3000.0},
        "sweep": {
            "start": OMEGA_START,
            "stop": OMEGA_STOP,
            "step": (OMEGA_STOP - OMEGA_START) / (points - 1),
            "directions": ["up", "down"],
        },
    }


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(prog="ballscrew-bench study", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="12 frequencies instead of 60")
    ap.add_argument("--points", type=int, help="frequencies per sweep (default 60)")
    ap.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND)
    args = ap.parse_args(argv)
    points = args.points or (12 if args.quick else 60)
    if points < 2:
        print("ballscrew-bench study: --points must be ≥ 2", file=sys.stderr)
        return 2
    study = study_from_mapping(bench_study(points, args.backend))
    load_before = os.getloadavg()[0]
    times: dict[int, tuple[float, float]] = {}
    backend = ""
    for workers in (1, 2):
        cpu0 = cpu_seconds()
        with tempfile.TemporaryDirectory(prefix="study_bench_") as tmp:
            run = run_study(study, Path(tmp), workers=workers)
        times[workers] = (run.stats.seconds, cpu_seconds() - cpu0)
        backend = str(run.results[0].backend)
        n_points = sum(int(r.value.size) for r in run.results if isinstance(r, SweepResult))
    ratio = times[1][0] / times[2][0]
    print(
        f"stepped-sine sweep, {points} frequencies up and down ({n_points} points), "
        f"backend {backend}; load average {load_before:.1f} on {os.cpu_count()} cores"
    )
    print(f"{'workers':>8} {'wall [s]':>10} {'s/point':>9} {'CPU [s]':>9} {'CPU/wall':>9}")
    for w, (wall, cpu) in times.items():
        print(f"{w:>8} {wall:>10.2f} {wall / n_points:>9.3f} {cpu:>9.2f} {cpu / wall:>9.2f}")
    print(
        f"scaling ratio t(1)/t(2) = {ratio:.2f}  (CPU/wall is the cores the run really got; "
        "on a shared machine it bounds the scaling)"
    )
    print(
        json.dumps(
            {
                "bench": "study_sweep",
                "frequencies": points,
                "points": n_points,
                "backend": backend,
                "load_average": round(load_before, 2),
                "wall_s_1_worker": round(times[1][0], 3),
                "wall_s_2_workers": round(times[2][0], 3),
                "cpu_s_1_worker": round(times[1][1], 3),
                "cpu_s_2_workers": round(times[2][1], 3),
                "scaling": round(ratio, 3),
            }
        )
    )
    return 0


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (the pool's workers) [s]."""
    own, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


if __name__ == "__main__":
    sys.exit(main())
