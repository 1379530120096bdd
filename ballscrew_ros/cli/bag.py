"""`ballscrew-bag`: `info <bag>` prints what `ros2 bag info` would; `repair <bag> [-o OUT]`
rebuilds a bag cut off by a kill or power loss, or one whose metadata.yaml is missing."""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.info import format_info
from ballscrew_ros.bag.reader import bag_info
from ballscrew_ros.bag.repair import repair
from ballscrew_ros.entry import prepare_process


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-bag", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="duration, start/end, messages and topics of a bag")
    info.add_argument("bag", help="bag directory")
    rep = sub.add_parser("repair", help="rebuild summary, indexes and metadata.yaml")
    rep.add_argument("bag", help="bag directory (or an .mcap file with -o)")
    rep.add_argument("-o", "--output", metavar="OUT",
                     help="write the repaired bag here (default: in place, keeping <file>.orig)")
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        if args.command == "info":
            sys.stdout.write(format_info(bag_info(args.bag)))
        else:
            report = repair(args.bag, args.output)
            print(f"repaired {report.output}: {report.message_count} messages on "
                  f"{report.topic_count} topics; dropped a cut-off tail of "
                  f"{report.dropped_bytes} bytes")
            if report.backup is not None:
                print(f"the original file is kept as {report.backup}")
    except BagError as exc:
        print(f"ballscrew-bag: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
