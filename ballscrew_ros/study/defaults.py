# SPDX-License-Identifier: Apache-2.0
"""The defaults of the optional keys of a study or dataset file: the shipped
config/study_defaults.yaml, read once. A section's defaults are put under the file's own keys
before they are checked, so a default passes the same schema as a value the file gives."""

from __future__ import annotations

import copy
import functools
from pathlib import Path
from typing import Any

from ballscrew_ros.params import read_yaml

STUDY_DEFAULTS = Path(__file__).resolve().parents[1] / "config" / "study_defaults.yaml"
#: the sections of the file: a study's axis, sweep and time_history, a dataset's top level
SECTIONS = ("axis", "sweep", "time_history", "dataset")


@functools.cache
def _shipped() -> dict[str, Any]:
    return read_yaml(STUDY_DEFAULTS)


def file_defaults(section: str) -> dict[str, Any]:
    """The defaults of one of :data:`SECTIONS`, by key: a copy, the file is read once."""
    return copy.deepcopy(_shipped()[section])
