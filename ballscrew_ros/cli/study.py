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

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.study.spec import StudyError, load_study
from ballscrew_ros.study.tasks import study_tasks


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-study", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a study; writes CSV, PNG and summary.md to --out")
    run.add_argument("study", metavar="STUDY.yaml")
    run.add_argument("--out", required=True, metavar="DIR", help="output folder (and its cache)")
    run.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes (default: all cores; 1 runs in-process)",
    )
    run.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run the tasks on this Dask scheduler (e.g. tcp://host:8786)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar or file list")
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
                + (f" ({t.direction}, {len(t.values)} points)" if hasattr(t, "direction") else "")
            )
        return 0
    if args.workers is not None and args.workers < 1:
        print(f"ballscrew-study: --workers {args.workers}: must be ≥ 1", file=sys.stderr)
        return 2
    # imported here: matplotlib and the pool are not needed to check a file
    from ballscrew_ros.study.outputs import write_outputs
    from ballscrew_ros.study.runner import StudyRunError, run_study

    try:
        run = run_study(
            study,
            Path(args.out),
            workers=args.workers,
            dask_address=args.dask,
            progress=not args.quiet and sys.stderr.isatty(),
        )
        files = write_outputs(run, Path(args.out))
    except (StudyRunError, ConvergenceError) as exc:
        print(f"ballscrew-study: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the output folder, or a Dask scheduler out of reach
        print(f"ballscrew-study: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            "ballscrew-study: interrupted; finished tasks are cached, run again to resume",
            file=sys.stderr,
        )
        return 130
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
