# SPDX-License-Identifier: Apache-2.0
"""The stress suite: repeatable hostile and long runs of the node and the tools.

``ballscrew-stress --all`` (or experiment names; ``python -m ballscrew_ros.stress`` is the same
command). Each experiment prints its figures and a pass/fail line; the run ends with one JSON
line. Exit 0 when every experiment passed, 1 otherwise, 2 on bad arguments."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from ballscrew_ros.ros.environment import MAX_LOCAL_DOMAIN
from ballscrew_ros.stress import (
    crash,
    disk,
    flood,
    fuzz,
    hostile,
    namespaces,
    soak,
    storm,
)
from ballscrew_ros.stress.runner import (
    DOMAIN_BASE,
    Config,
    Experiment,
    experiment_domain,
    print_outcome,
    run_isolated,
    summary_line,
)

LIMIT_S = 900.0  # s an experiment may take (the soak: plus its minutes) before it is killed
#: the experiments in the order --all runs them; experiment i runs on ROS_DOMAIN_ID base + i
EXPERIMENTS: dict[str, Experiment] = {
    "fuzz": fuzz.run,
    "flood": flood.run,
    "soak": soak.run,
    "crash": crash.run,
    "disk": disk.run,
    "storm": storm.run,
    "hostile": hostile.run,
    "namespaces": namespaces.run,
}


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-stress", description=__doc__.splitlines()[0])
    ap.add_argument(
        "experiments",
        nargs="*",
        metavar="NAME",
        help=f"experiments to run: {', '.join(EXPERIMENTS)}",
    )
    ap.add_argument("--all", action="store_true", help="run every experiment")
    ap.add_argument(
        "--quick", action="store_true", help="the short variant (CI): seconds instead of minutes"
    )
    ap.add_argument(
        "--soak-minutes",
        type=float,
        default=10.0,
        metavar="N",
        help="length of the soak (default 10; --quick: 20 s)",
    )
    ap.add_argument(
        "--domain-base",
        type=int,
        default=DOMAIN_BASE,
        metavar="ID",
        help=f"first ROS_DOMAIN_ID (default {DOMAIN_BASE}); experiment i uses ID + i, "
        f"wrapped in 0..{MAX_LOCAL_DOMAIN}",
    )
    ap.add_argument(
        "--keep",
        metavar="DIR",
        help="keep the work files (node logs, bags) in DIR instead of a temp folder",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    names = list(EXPERIMENTS) if args.all else args.experiments
    unknown = [n for n in names if n not in EXPERIMENTS]
    if not names or unknown:
        ap.print_usage(sys.stderr)
        print(
            f"{ap.prog}: "
            + (
                f"unknown experiment(s): {', '.join(unknown)}"
                if unknown
                else "name experiments or give --all"
            ),
            file=sys.stderr,
        )
        return 2
    if not args.soak_minutes > 0 or not 0 <= args.domain_base <= MAX_LOCAL_DOMAIN:
        print(
            f"{ap.prog}: --soak-minutes must be > 0 and --domain-base in 0...{MAX_LOCAL_DOMAIN}",
            file=sys.stderr,
        )
        return 2
    # the experiments' children (nodes, tools) print as they go, into the logs an outcome cites
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="ballscrew-stress-") as tmp:
        root = Path(args.keep) if args.keep else Path(tmp)
        for name in names:
            i = list(EXPERIMENTS).index(name)
            workdir = root / name
            workdir.mkdir(parents=True, exist_ok=True)
            config = Config(
                quick=args.quick,
                workdir=workdir,
                domain_id=experiment_domain(args.domain_base, i),
                soak_minutes=args.soak_minutes,
            )
            limit = LIMIT_S + (60.0 * args.soak_minutes if name == "soak" else 0.0)
            out = run_isolated(name, EXPERIMENTS[name], config, limit)
            print_outcome(out)
            sys.stdout.flush()
            outcomes.append(out)
    print(summary_line(outcomes, args.quick))
    return 0 if all(o.passed for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
