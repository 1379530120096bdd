# SPDX-License-Identifier: Apache-2.0
"""``ballscrew-bench``: the speed benchmark (issue 7); a table, then one JSON line."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from ballscrew_ros.bench import FULL, QUICK, run_benchmark, table
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.solvers.errors import ConvergenceError


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    parser = argparse.ArgumentParser(
        prog="ballscrew-bench",
        description="Fast path vs numpy reference vs solve_ivp on the 600 rpm, 5000 N + "
                    "5000 N sin(100 t) scenario; prints a table, then one JSON line.")
    parser.add_argument("--quick", action="store_true",
                        help="short intervals: proves the benchmark works (CI), in well under "
                             "2 minutes; its figures are rough")
    args = parser.parse_args(argv)
    config = QUICK if args.quick else FULL
    try:
        figures = run_benchmark(config, log=lambda line: print(line, file=sys.stderr))
    except subprocess.CalledProcessError as exc:
        last = (exc.stderr or "").strip().splitlines()[-1:] or ["no message"]
        print(f"ballscrew-bench: a measuring process failed (exit {exc.returncode}): {last[0]}",
              file=sys.stderr)
        return 1
    except (ConvergenceError, RuntimeError) as exc:
        print(f"ballscrew-bench: {exc}", file=sys.stderr)
        return 1
    print(table(figures))
    print(json.dumps({"quick": args.quick, **figures}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
