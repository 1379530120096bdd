# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-replay <bag> -o <out-bag>`: rerun a recorded feed_axis run offline, as fast as
possible, into a new bag (deterministic: the same bag gives the same messages, bit for bit)."""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.bag import BagError
from ballscrew_ros.entry import prepare_process
from ballscrew_ros.replay import ReplayError, replay
from ballscrew_ros.solvers.backend import BACKENDS


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-replay", description=__doc__.splitlines()[0])
    ap.add_argument("bag", help="a bag recorded by the feed_axis node (record.path)")
    ap.add_argument("-o", "--out", required=True, help="the new bag directory (must not exist)")
    ap.add_argument(
        "--backend", choices=BACKENDS, help="integrator backend (default: the one the run used)"
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        r = replay(args.bag, args.out, backend=args.backend)
    except (ReplayError, BagError) as exc:
        print(f"ballscrew-replay: {exc}", file=sys.stderr)
        return 2
    print(
        f"replayed {r.periods} output periods ({r.model_time:.6f} s of model time) in "
        f"{r.wall_time:.2f} s (RTF {r.model_time / r.wall_time:.2f}); "
        f"wrote {r.messages} messages to {args.out}"
    )
    if r.rejected:  # as the node did not apply them (it logged them when they came)
        more = f" (and {len(r.rejected) - 1} more)" if len(r.rejected) > 1 else ""
        print(f"{len(r.rejected)} command(s) not applied: {r.rejected[0]}{more}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
