# SPDX-License-Identifier: Apache-2.0
"""What `ballscrew-study run` and `ballscrew-dataset run` share: the runner's options (the output
folder and its cache, local workers or a Dask scheduler, quiet) and the run's exit codes (1 for
failed tasks or an unreachable folder or scheduler, 130 on Ctrl-C: what finished is cached)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TypeVar

from ballscrew_ros.solvers.errors import ConvergenceError

T = TypeVar("T")


def add_run_options(run: argparse.ArgumentParser, unit: str, quiet_help: str) -> None:
    """--out, --workers, --dask and --quiet on a ``run`` subcommand whose work is ``unit``s."""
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
        help=f"run the {unit} on this Dask scheduler (e.g. tcp://host:8786)",
    )
    run.add_argument("--quiet", action="store_true", help=quiet_help)


def bad_workers(prog: str, workers: int | None) -> bool:
    """Whether --workers is below 1 (said on stderr)."""
    if workers is not None and workers < 1:
        print(f"{prog}: --workers {workers}: must be ≥ 1", file=sys.stderr)
        return True
    return False


def run_cached(prog: str, unit: str, work: Callable[[], T]) -> tuple[int, T | None]:
    """(0, what ``work`` gave), or (exit code, None) with the reason on stderr."""
    from ballscrew_ros.study.runner import StudyRunError

    try:
        return 0, work()
    except (StudyRunError, ConvergenceError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
    except OSError as exc:  # the output folder, or a Dask scheduler out of reach
        print(f"{prog}: {exc}", file=sys.stderr)
    except KeyboardInterrupt:
        print(
            f"{prog}: interrupted; finished {unit} are cached, run again to resume",
            file=sys.stderr,
        )
        return 130, None
    return 1, None
