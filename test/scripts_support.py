# SPDX-License-Identifier: Apache-2.0
"""Console scripts run as an installed package runs them, wherever the installer put the
script (pip: next to the interpreter; colcon's ament_python: lib/ballscrew_ros/)."""

from __future__ import annotations

import sys
from importlib.metadata import entry_points


def console_script(name: str) -> list[str]:
    """The command line of console script ``name``: its entry point, read from the installed
    package's metadata, called by this interpreter as the generated script calls it."""
    found = entry_points(group="console_scripts", name=name)
    if not found:
        raise AssertionError(
            f"{name}: no such console script in the installed package's "
            "metadata (pip install -e . or colcon build)"
        )
    module, _, attr = next(iter(found)).value.partition(":")
    return [sys.executable, "-c", f"import sys; from {module} import {attr}; sys.exit({attr}())"]
