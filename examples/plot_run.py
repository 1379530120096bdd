# SPDX-License-Identifier: Apache-2.0
"""Plots a recorded run of the axis (a bag of ballscrew-demo, -program live or the node's
record.path): joint position, following error and the nut's z acceleration over time.

    python examples/plot_run.py BAG OUT.png [--namespace /x_axis]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402


def series(bag: Path, topics: dict[str, Callable[[Any], float]]) -> dict[str, tuple[list, list]]:
    """Each topic's (log time [s] from the bag's start, value) pairs, value = topics[topic](msg)."""
    out: dict[str, tuple[list, list]] = {topic: ([], []) for topic in topics}
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in topics]
        for connection, t_ns, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            out[connection.topic][0].append((t_ns - reader.start_time) * 1e-9)
            out[connection.topic][1].append(topics[connection.topic](msg))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--namespace", default="", help="the axis' namespace, e.g. /x_axis")
    args = ap.parse_args()
    ns = args.namespace.rstrip("/")
    panels = {  # topic: (value of a message, axis label)
        f"{ns}/joint_states": (lambda m: 1e3 * m.position[0], "joint position [mm]"),
        f"{ns}/worktable/following_error": (lambda m: 1e6 * m.data, "following error [µm]"),
        f"{ns}/worktable/imu": (lambda m: m.linear_acceleration.z, "nut z acceleration [m/s²]"),
    }
    data = series(args.bag, {topic: value for topic, (value, _) in panels.items()})
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 6.5))
    for ax, (topic, (_, label)) in zip(axes, panels.items()):
        ax.plot(*data[topic], lw=0.7)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{args.bag}: a recorded run of the virtual feed axis", fontsize=10)
    axes[-1].set_xlabel("time from the start of the recording [s]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
