# SPDX-License-Identifier: Apache-2.0
"""Opening the files a user names: only regular files, and never more than a stated size.

A path may name a device that never ends (``/dev/zero``, ``/dev/urandom``), a FIFO that blocks
until someone writes, a directory, or a regular file far larger than anything the tool reads;
a plain ``read_bytes()`` of any of them grows without bound (or hangs) before a parser sees a
byte. So every text file of the package (parameter files, scenarios, studies, part programs,
metadata.yaml, tables of measurements) is opened here: the file is opened without blocking,
its type is checked on the open descriptor (no race between a check and the open), its size
is compared with the limit of its kind, and the read itself stops one byte past the limit, in
case the file grows while it is read. Errors are the caller's error class, naming the file,
what it is and the limit.

An output folder a user names is checked before the work that fills it (:func:`check_out_dir`):
a file where it should be was found only when the results were written, after the whole run.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO

MiB = 1 << 20
#: parameter, scenario, study and metadata.yaml files (the largest the package writes, a
#: metadata.yaml carrying a whole parameter set, is a few kB)
MAX_YAML_BYTES = 16 * MiB
#: text files read whole: part programs (a production program of 100 000 blocks is a few
#: MB), load-deflection tables
MAX_TEXT_BYTES = 64 * MiB
#: tables of measurements (CSV/TSV): read in a stream, so memory follows the numbers, not the
#: text; the limit stops what no test rig writes in one file (8 channels at 50 kHz for an
#: hour are about 2.5 GB of text)
MAX_TABLE_BYTES = 4096 * MiB
#: one line of a table's header (its column names)
MAX_LINE_BYTES = 1 * MiB

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def open_regular(
    path: str | os.PathLike[str], limit: int, what: str, error: type[Exception] = ValueError
) -> BinaryIO:
    """``path`` opened for binary reading; ``error`` unless it is a regular file of at most
    ``limit`` bytes (``what`` names the kind of file in the message)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{path}: {_kind(info.st_mode)}, not a regular file; expected a {what}")
        if info.st_size > limit:
            raise error(
                f"{path}: {info.st_size} bytes, more than the {limit} bytes a {what} may have"
            )
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(
    path: str | os.PathLike[str], limit: int, what: str, error: type[Exception] = ValueError
) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (see :func:`open_regular`); a
    file that grows past the limit while it is read is refused too."""
    with open_regular(path, limit, what, error) as f:
        try:
            data = f.read(limit + 1)
        except OSError as exc:
            raise error(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise error(
            f"{path}: more than the {limit} bytes a {what} may have (it grew while it was read)"
        )
    return data


def read_text(
    path: str | os.PathLike[str], limit: int, what: str, error: type[Exception] = ValueError
) -> str:
    """:func:`read_regular` decoded as UTF-8 (a leading byte order mark, which Windows editors
    and spreadsheets write, dropped); ``error`` names the offset of a bad byte."""
    data = read_regular(path, limit, what, error)
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        raise error(
            f"{Path(path)}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None


def check_out_dir(path: str | os.PathLike[str], error: type[Exception] = ValueError) -> Path:
    """``path`` as an output folder: an existing folder, or nothing yet (made with its missing
    parents when the results are written); ``error`` naming it, or the parent, when a file or a
    link to nothing is where a folder has to be."""
    out = Path(path)
    there = next(p for p in (out, *out.parents) if os.path.lexists(p))  # "." or "/" at the end
    if not there.is_dir():
        what = "" if there == out else f"{there} "
        raise error(f"--out {out}: {what}exists and is not a folder; choose a folder")
    return out
