# SPDX-License-Identifier: Apache-2.0
"""ballscrew_ros: a nonlinear ball-screw feed-drive model as a virtual CNC feed axis for ROS 2.

Importing it changes nothing in the importer's process: the entry points set up their own
(BLAS threads, plot backend) with :func:`ballscrew_ros.entry.prepare_process`.
"""

from importlib import metadata as _metadata
from pathlib import Path as _Path


def _version() -> str:
    """The version package.xml states, its one place (colcon reads it, setup.py passes it on):
    read there in a source tree, else from the installed distribution's metadata."""
    source = _Path(__file__).resolve().parents[1] / "package.xml"
    if source.is_file():
        import xml.etree.ElementTree as ET

        version = ET.parse(source).getroot().findtext("version")
        if version:
            return version.strip()
    return _metadata.version("ballscrew_ros")


__version__ = _version()
