# SPDX-License-Identifier: Apache-2.0
"""Benchmark of a labelled fault dataset: runs per minute of config/dataset_example.yaml (20
runs of 0.5 s at 10 kHz) with 1 worker (in-process) and with 2 (process pool).

    ballscrew-bench dataset [--quick] [--file DATASET.yaml]

(or ``python -m ballscrew_ros.bench.dataset``).

Prints a table and one JSON line. Each run starts from an empty cache and includes the pool's
start-up (its workers import the package and load the compiled kernels), as a user's first run
of a dataset does; CPU/wall says how many cores the run really got on a shared machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path

from ballscrew_ros.bench.study import cpu_seconds
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.params import DEFAULT_CONFIG
from ballscrew_ros.study.dataset import run_dataset
from ballscrew_ros.study.dataset_spec import DatasetError, load_dataset

EXAMPLE = DEFAULT_CONFIG.parent / "dataset_example.yaml"
#: cases of a --quick run (the example's first 8: the healthy screw and the shallow nut spall)
QUICK_CASES = 8


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    ap = argparse.ArgumentParser(
        prog="ballscrew-bench dataset", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--quick", action="store_true", help=f"the first {QUICK_CASES} cases only")
    ap.add_argument(
        "--file",
        type=Path,
        default=EXAMPLE,
        metavar="DATASET.yaml",
        help="the dataset to time (default: config/dataset_example.yaml)",
    )
    args = ap.parse_args(argv)
    try:
        dataset = load_dataset(args.file)
    except DatasetError as exc:
        print(f"ballscrew-bench dataset: {exc}", file=sys.stderr)
        return 2
    if args.quick:
        dataset = dataclasses.replace(dataset, cases=dataset.cases[:QUICK_CASES])
    load_before = os.getloadavg()[0]
    times: dict[int, tuple[float, float]] = {}
    for workers in (1, 2):
        cpu0 = cpu_seconds()
        with tempfile.TemporaryDirectory(prefix="dataset_bench_") as tmp:
            run = run_dataset(dataset, Path(tmp), workers=workers)
        times[workers] = (run.stats.seconds, cpu_seconds() - cpu0)
    n = len(dataset.cases)
    print(
        f"{dataset.name}: {n} runs of {dataset.duration:g} s at "
        f"{1.0 / dataset.output_period:g} Hz, dt {dataset.cases[0].params.integrator.dt:g} s, "
        f"backend {run.results[0].backend}; load average {load_before:.1f} on "
        f"{os.cpu_count()} cores"
    )
    print(f"{'workers':>8} {'wall [s]':>10} {'runs/min':>9} {'CPU [s]':>9} {'CPU/wall':>9}")
    for w, (wall, cpu) in times.items():
        print(f"{w:>8} {wall:>10.2f} {60.0 * n / wall:>9.1f} {cpu:>9.2f} {cpu / wall:>9.2f}")
    print(
        json.dumps(
            {
                "bench": "dataset",
                "dataset": dataset.name,
                "runs": n,
                "load_average": round(load_before, 2),
                **{
                    f"runs_per_min_{w}_worker{'s' if w > 1 else ''}": round(60.0 * n / wall, 1)
                    for w, (wall, _) in times.items()
                },
                **{
                    f"cpu_per_wall_{w}_worker{'s' if w > 1 else ''}": round(cpu / wall, 2)
                    for w, (wall, cpu) in times.items()
                },
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
