# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-study`: run a dynamic study from a YAML file and write its CSV, figures and summary.

    ballscrew-study run STUDY.yaml --out DIR [--workers N] [--dask ADDRESS] [--quiet]
    ballscrew-study check STUDY.yaml

Results are cached in DIR/cache by a hash of each task's parameters: running again, or after an
interruption, computes only what is missing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ballscrew_ros.cli.cached_run import add_run_options, bad_workers, run_cached
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.study.spec import StudyError, load_study
from ballscrew_ros.study.tasks import SweepTask, study_tasks

if TYPE_CHECKING:
    from ballscrew_ros.study.runner import StudyRun


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-study", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a study; writes CSV, PNG and summary.md to --out")
    run.add_argument("study", metavar="STUDY.yaml")
    add_run_options(run, "tasks", "no progress bar or file list")
    check = sub.add_parser("check", help="validate a study file and list its tasks")
    check.add_argument("study", metavar="STUDY.yaml")
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        study = load_study(args.study)
    except StudyError as exc:
        print(f"ballscrew-study: {exc}", file=sys.stderr)
        return 2
    tasks = study_tasks(study)
    if args.command == "check":
        print(f"{study.name}: {study.kind}, {len(study.cases)} cases, {len(tasks)} tasks")
        for t in tasks:
            print(
                f"  {t.case}"
                + (f" ({t.direction}, {len(t.values)} points)" if isinstance(t, SweepTask) else "")
            )
        return 0
    if bad_workers("ballscrew-study", args.workers):
        return 2
    # imported here: matplotlib and the pool are not needed to check a file
    from ballscrew_ros.study.outputs import write_outputs
    from ballscrew_ros.study.runner import run_study

    def work() -> tuple[StudyRun, list[Path]]:
        run = run_study(
            study,
            Path(args.out),
            workers=args.workers,
            dask_address=args.dask,
            progress=not args.quiet and sys.stderr.isatty(),
        )
        return run, write_outputs(run, Path(args.out))

    code, done = run_cached("ballscrew-study", "tasks", work)
    if done is None:
        return code
    run, files = done
    st = run.stats
    if not args.quiet:
        print(
            f"{study.name}: {st.total} tasks ({st.computed} computed, {st.cached} cached) "
            f"in {st.seconds:.1f} s"
        )
        for f in files:
            print(f"  {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
