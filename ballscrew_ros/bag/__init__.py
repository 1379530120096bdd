# SPDX-License-Identifier: Apache-2.0
"""rosbag2/MCAP bags: writing, reading, info, repair (no rclpy here; see writer.py for the API)."""

from .errors import (
    BagCorruptError,
    BagCrcMismatchError,
    BagDiskFullError,
    BagError,
    BagExistsError,
    BagFormatError,
    BagLockedError,
    BagNeedsRepairError,
    BagNotFoundError,
    BagUnrecoverableError,
    BagWriteDiskFullError,
    BagWriteError,
)
from .qos import DEFAULT_QOS, TopicQos
from .writer import BagWriter

__all__ = [
    "BagCorruptError",
    "BagCrcMismatchError",
    "BagDiskFullError",
    "BagError",
    "BagExistsError",
    "BagFormatError",
    "BagLockedError",
    "BagNeedsRepairError",
    "BagNotFoundError",
    "BagUnrecoverableError",
    "BagWriteDiskFullError",
    "BagWriteError",
    "BagWriter",
    "DEFAULT_QOS",
    "TopicQos",
]
