# SPDX-License-Identifier: Apache-2.0
"""``--node-params FILE`` of the offline tools (ballscrew-program run, ballscrew-sim,
ballscrew-twin): a user's params file of the feed_axis node, read as the node reads it, so that
the offline run takes the servo limits, the cascade servo and the model the node would run with."""

from __future__ import annotations

import argparse

HELP = (
    "the feed_axis node's params file (as ballscrew-axis --ros-args --params-file FILE takes "
    "it, on top of the shipped config/feed_axis.yaml): the run takes the node's limits.*, "
    "servo.* and model.* (with the shipped drive.model = servo and integrator.dt); --params "
    "and --set go on top (default: the shipped limits and servo, config/ballscrew.yaml's model)"
)


def add_node_params(p: argparse.ArgumentParser) -> None:
    p.add_argument("--node-params", metavar="FILE", help=HELP)
