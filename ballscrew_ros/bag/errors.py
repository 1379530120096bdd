# SPDX-License-Identifier: Apache-2.0
"""The errors of the bag package, told apart by type as mcap's own errors are (`InvalidMagic`,
`EndOfFile`, `CRCValidationError`), so a caller can act on the case without reading the text.

    BagError                          anything refused; the message names the file and the cause
    ├── BagNotFoundError              no bag (or no .mcap file) where one was named
    ├── BagExistsError                something is at the path already: a bag is never overwritten
    ├── BagFormatError                not a ros2/cdr MCAP file (bad magic, another profile)
    ├── BagLockedError                its writer still holds the file's lock (still recording)
    ├── BagUnrecoverableError         a repair kept not one message; nothing was written
    ├── BagDiskFullError              no room: disk full, file size limit or quota
    └── BagNeedsRepairError           `ballscrew-bag repair` rebuilds it: not closed, metadata.yaml
        │                             missing, malformed or disagreeing with the file
        ├── BagCorruptError           damaged bytes; a repair keeps what is intact
        │   └── BagCrcMismatchError   a chunk's CRC does not match its bytes
        └── BagWriteError             a write failed; the file is kept up to its last chunk
            └── BagWriteDiskFullError ... because the disk is full (a BagDiskFullError too)
"""

from __future__ import annotations

import errno

from ballscrew_ros.errors import BallscrewError


class BagError(BallscrewError):
    """A bag could not be written, read or repaired; the message names the file and the cause."""


class BagNotFoundError(BagError):
    """No bag, or no .mcap file, where one was named."""


class BagExistsError(BagError):
    """Something is at the path already; a bag is never overwritten."""


class BagFormatError(BagError):
    """The file is not a ros2 MCAP file with cdr messages (bad magic, another profile)."""


class BagLockedError(BagError):
    """The bag's writer still holds the file's advisory lock: it is still being recorded."""


class BagUnrecoverableError(BagError):
    """A repair kept not one message; nothing was written."""


class BagDiskFullError(BagError):
    """No room for the bag: the disk is full, or a file size limit or quota is reached."""


class BagNeedsRepairError(BagError):
    """The bag was not closed, or its metadata.yaml is missing, malformed or disagrees with the
    file: `ballscrew-bag repair` rebuilds it."""


class BagCorruptError(BagNeedsRepairError):
    """Damaged bytes in the bag file; a repair keeps the messages that are intact."""


class BagCrcMismatchError(BagCorruptError):
    """A chunk's CRC does not match its bytes."""


class BagWriteError(BagNeedsRepairError):
    """A write failed while recording; the file is kept up to its last complete chunk."""


class BagWriteDiskFullError(BagWriteError, BagDiskFullError):
    """A write failed because the disk is full (or a size limit or quota was reached)."""


#: errno values that mean "no room": a full disk, a file size limit, a quota
DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})


def is_disk_full(exc: OSError) -> bool:
    """Whether a failed write ran out of room (a full disk and a file size limit alike)."""
    return exc.errno in DISK_FULL_ERRNOS
