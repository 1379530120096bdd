# SPDX-License-Identifier: Apache-2.0
"""The stress suite of the feed axis and the tools: command fuzz, flood, soak, crash and
corruption, disk full and read-only, service and parameter storms, hostile files, two axes in one
domain. ``ballscrew-stress --all [--quick]`` (or ``python -m ballscrew_ros.stress``); one module
per experiment, each a ``run(Config) -> Outcome`` (runner.py), on the rig of rig.py."""
