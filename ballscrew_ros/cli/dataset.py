# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-dataset`: labelled fault runs from a YAML grid, with a manifest of their features.

    ballscrew-dataset run DATASET.yaml --out DIR [--workers N] [--dask ADDRESS] [--quiet]
    ballscrew-dataset check DATASET.yaml

DIR gets runs/<case>.npz (the table acceleration and the labels) and manifest.csv (a row per
case: labels, RMS, kurtosis, crest factor, envelope amplitudes at the characteristic lines).
Results are cached in DIR/cache by a hash of each run's parameters: running again, or after an
interruption, computes only what is missing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ballscrew_ros.cli.cached_run import add_run_options, bad_workers, run_cached
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.study.dataset_spec import DatasetError, load_dataset

if TYPE_CHECKING:
    from ballscrew_ros.study.dataset import DatasetRun


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-dataset", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run every case; writes runs/*.npz and manifest.csv to --out")
    run.add_argument("dataset", metavar="DATASET.yaml")
    add_run_options(run, "cases", "no progress bar or summary")
    check = sub.add_parser("check", help="validate a dataset file and list its cases")
    check.add_argument("dataset", metavar="DATASET.yaml")
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        dataset = load_dataset(args.dataset)
    except DatasetError as exc:
        print(f"ballscrew-dataset: {exc}", file=sys.stderr)
        return 2
    if args.command == "check":
        print(
            f"{dataset.name}: {len(dataset.cases)} cases, {dataset.duration:g} s each "
            f"at {1.0 / dataset.output_period:g} Hz"
        )
        if dataset.description:
            print(f"  {dataset.description}")
        for c in dataset.cases:
            print(f"  {c.case}: {c.label}")
        return 0
    if bad_workers("ballscrew-dataset", args.workers):
        return 2
    # imported here: the pool and the features are not needed to check a file
    from ballscrew_ros.study.dataset import run_dataset
    from ballscrew_ros.study.manifest import write_dataset

    out = Path(args.out)

    def work() -> DatasetRun:
        run = run_dataset(
            dataset,
            out,
            workers=args.workers,
            dask_address=args.dask,
            progress=not args.quiet and sys.stderr.isatty(),
        )
        write_dataset(out, dataset, run.results)
        return run

    code, run = run_cached("ballscrew-dataset", "runs", work)
    if run is None:
        return code
    st = run.stats
    if not args.quiet:
        print(
            f"{dataset.name}: {st.total} runs ({st.computed} computed, {st.cached} cached) "
            f"in {st.seconds:.1f} s; {out / 'manifest.csv'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
