# SPDX-License-Identifier: Apache-2.0
"""Errors of the solvers."""

from __future__ import annotations

from ballscrew_ros.errors import BallscrewError


class ConvergenceError(BallscrewError, RuntimeError):
    """Newton did not converge; the message names the time and the state."""
