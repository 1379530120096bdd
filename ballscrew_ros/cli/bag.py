# SPDX-License-Identifier: Apache-2.0
"""`ballscrew-bag`: `info <bag>` prints what `ros2 bag info` would; `repair <bag> [-o OUT]`
rebuilds a bag cut off by a kill or power loss, damaged in places, or one whose metadata.yaml
is missing or malformed. Bad input (a missing, damaged or unrecoverable bag) exits 2."""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.info import format_info
from ballscrew_ros.bag.reader import bag_info, verify
from ballscrew_ros.bag.repair import RepairReport, repair
from ballscrew_ros.entry import prepare_process


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ballscrew-bag", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    info = sub.add_parser(
        "info", help="duration, start/end, messages and topics of a bag (every chunk's CRC checked)"
    )
    info.add_argument("bag", help="bag directory (or its .mcap file)")
    rep = sub.add_parser("repair", help="rebuild summary, indexes and metadata.yaml")
    rep.add_argument("bag", help="bag directory (or an .mcap file with -o)")
    rep.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        help="write the repaired bag here (default: in place, keeping <file>.orig)",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    prepare_process()
    args = parser().parse_args(argv)
    try:
        if args.command == "info":
            info = bag_info(args.bag)
            verify(args.bag)  # a damaged chunk is an error here, not a number in a table
            sys.stdout.write(format_info(info))
        else:
            print(repair_text(repair(args.bag, args.output)), end="")
    except BagError as exc:
        print(f"ballscrew-bag: {exc}", file=sys.stderr)
        return 2
    return 0


def repair_text(report: RepairReport) -> str:
    """What a repair kept and what it lost."""
    kept = f"{report.message_count} messages"
    if report.expected_messages is not None and report.expected_messages != report.message_count:
        kept += f" of the {report.expected_messages} recorded"
    tail = (
        f"; dropped a cut-off tail of {report.dropped_bytes} bytes" if report.dropped_bytes else ""
    )
    lines = [f"repaired {report.output}: {kept} on {report.topic_count} topics{tail}"]
    if report.damaged:
        n = len(report.damaged)
        where = ", ".join(f"{start}-{end}" for start, end in report.damaged[:5])
        more = f" and {n - 5} more" if n > 5 else ""
        lines.append(
            f"skipped {report.damaged_bytes} damaged bytes in {n} "
            f"place{'s' if n != 1 else ''} (byte offsets {where}{more}); "
            "the messages there are lost"
        )
    if report.backup is not None:
        lines.append(f"the original file is kept as {report.backup}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
