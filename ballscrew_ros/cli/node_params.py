# SPDX-License-Identifier: Apache-2.0
"""``--node-params FILE`` of the offline tools (ballscrew-program run, ballscrew-sim,
ballscrew-twin): a user's params file of the feed_axis node, read as the node reads it, so that
the offline run takes the servo limits, the cascade servo and the model the node would run with."""

from __future__ import annotations

import argparse

from ballscrew_ros.axis.settings import runtime_settings, structure
from ballscrew_ros.node_settings import NodeValues, offline_defaults, read_node_file
from ballscrew_ros.params import ParameterError

HELP = (
    "the feed_axis node's params file (as ballscrew-axis --ros-args --params-file FILE takes "
    "it, on top of the shipped config/feed_axis.yaml): the run takes the node's limits.*, "
    "servo.* and model.* (with the shipped drive.model = servo and integrator.dt); --params "
    "and --set go on top (default: the shipped limits and servo, config/ballscrew.yaml's model)"
)


def add_node_params(p: argparse.ArgumentParser) -> None:
    p.add_argument("--node-params", metavar="FILE", help=HELP)


def node_values(path: str | None) -> NodeValues:
    """The node parameters of an offline run: the file ``path``'s, with the node's checks of
    the whole set (pose_rate divides publish_rate, the excitation within limits.max_force), or
    without a file the offline defaults. ParameterError names the file and the parameter."""
    if path is None:
        return offline_defaults()
    node = read_node_file(path)
    try:
        structure(dict(node.values))
        runtime_settings(dict(node.values))
    except ValueError as exc:
        raise ParameterError(f"{path}: {exc}") from None
    return node
