# SPDX-License-Identifier: Apache-2.0
"""The package's error base: every error the package raises on purpose is a `BallscrewError`.

Each error type stays where its module defines it and keeps the built-in base it had before
(`ParameterError` is a `ValueError`, `ConvergenceError` a `RuntimeError`, ...), so callers
that catch the built-in type still work; a caller that means "anything the package refused"
catches `BallscrewError` instead of a bare `ValueError`, which would hide a programming error.
The bag errors (`ballscrew_ros.bag.errors`) are told apart by type, not by their text.
"""

from __future__ import annotations


class BallscrewError(Exception):
    """An input, file or run the package refuses; the message names what and why."""


class CommandError(BallscrewError, ValueError):
    """A command the axis refuses: not finite, outside its limits, or of a mode its drive does
    not have; the message names the field. Nothing changed when it is raised."""
