# SPDX-License-Identifier: Apache-2.0
"""``ballscrew-bench [BENCHMARK] [options]`` (also ``python -m ballscrew_ros.bench``): runs the
benchmark named by the first word with the options after it; without a name, the model
benchmark, so ``ballscrew-bench --quick`` stays what it was."""

from __future__ import annotations

import importlib
import sys

from ballscrew_ros.entry import prepare_process

DEFAULT = "model"
#: name → what it measures; the module is ballscrew_ros.bench.<name>, imported only when run
#: (the node benchmarks load rclpy, the model benchmark scipy)
BENCHMARKS = {
    "model": "fast path vs numpy reference vs solve_ivp, start-up and memory (the default)",
    "node": "the running feed_axis node: publish rates, ticks, RTF, CPU; --axes N for a machine",
    "motion": "following error of feed moves, ruckig's cost per output period",
    "drive": "servo mode: following error for Kv 10/30/60 at 200-5000 mm/min, motor torque",
    "study": "the study runner's sweep with 1 and 2 workers",
    "dataset": "runs per minute of the example fault dataset with 1 and 2 workers",
    "bag": "the bag writer's throughput against rosbags and bare mcap; --memory-minutes",
    "flood": "what a stream of invalid commands costs the node",
    "readback": "ballscrew-program live's read-back of a recording: bulk against rclpy per message",
}


def usage() -> str:
    width = max(map(len, BENCHMARKS))
    rows = "\n".join(f"  {name:<{width}}  {what}" for name, what in BENCHMARKS.items())
    return (
        f"usage: ballscrew-bench [BENCHMARK] [options]   (ballscrew-bench BENCHMARK --help "
        f"for its options)\n\nbenchmarks:\n{rows}\n"
    )


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in BENCHMARKS:
        name, args = args[0], args[1:]
    elif args and not args[0].startswith("-"):  # the default takes no positional argument
        print(f"{usage()}\nballscrew-bench: no benchmark {args[0]!r}", file=sys.stderr)
        return 2
    else:
        name = DEFAULT
        if args[:1] in (["-h"], ["--help"]):
            print(usage())  # the list of benchmarks, then the default's options
    code: int = importlib.import_module(f"ballscrew_ros.bench.{name}").main(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
