# SPDX-License-Identifier: Apache-2.0
"""Issue 23 item 9: a bag that cannot be created names the real reason. A read-only mount,
/proc or a path under a regular file report 0 bytes free, and were all called "disk full"."""

from __future__ import annotations

import os
import shutil
import subprocess
import textwrap
from pathlib import Path

import pytest
from bag_support import PYTHON

from ballscrew_ros.bag import BagError, BagWriter


def _open_error(path: Path) -> str:
    with pytest.raises(BagError) as info:
        BagWriter(path).open()
    assert not os.path.exists(path)  # (False for a name too long, where Path.exists raises)
    return str(info.value)


def test_a_path_under_a_regular_file_or_in_proc_is_not_a_full_disk(tmp_path: Path) -> None:
    regular = tmp_path / "file"
    regular.write_text("x")
    assert "Not a directory" in _open_error(regular / "bag")
    message = _open_error(Path("/proc/ballscrew_test_bag"))
    assert "cannot create bag /proc/ballscrew_test_bag" in message
    assert "disk full" not in message
    assert "File name too long" in _open_error(tmp_path / ("b" * 300))


def test_a_read_only_mount_is_called_read_only(tmp_path: Path) -> None:
    """A read-only tmpfs in a mount namespace of its own (unshare -m: nothing outside sees it)."""
    unshare = shutil.which("unshare")
    mount_point = tmp_path / "ro"
    mount_point.mkdir()
    probe = (
        subprocess.run([unshare or "unshare", "-m", "true"], capture_output=True)
        if unshare
        else None
    )
    if probe is None or probe.returncode != 0:
        pytest.skip(
            "no mount namespace here (unshare -m needs CAP_SYS_ADMIN): cannot mount "
            "a read-only file system for the test"
        )
    code = textwrap.dedent(f"""
        from ballscrew_ros.bag import BagWriter, BagError
        try:
            BagWriter({str(mount_point / "bag")!r}).open()
        except BagError as exc:
            print(exc)
    """)
    # small, as read-only mounts often report little or nothing free
    script = 'mount -t tmpfs -o ro,size=4k tmpfs "$1" && exec "$2" -c "$3"'
    out = subprocess.run(
        [unshare, "-m", "sh", "-c", script, "sh", str(mount_point), PYTHON, code],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "cannot create bag" in out.stdout and "Read-only file system" in out.stdout, out
    assert "disk full" not in out.stdout, out
