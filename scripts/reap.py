#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Run a command and, when it ends however it ends, kill every process it left behind.

    python3 scripts/reap.py COMMAND [ARGS...]     (scripts/test runs pytest so)

pytest-timeout's thread method ends a hung run with os._exit: no fixture or atexit clean-up
runs, and what a test started in a session of its own (a node, a recorder, a bash tutorial)
would go on running, a node at full speed, for as long as the machine is up. This process makes
itself the subreaper of everything below it (prctl PR_SET_CHILD_SUBREAPER: orphans are
re-parented here, not to init), waits for the command, gives the orphans GRACE s to end by
themselves, then SIGKILLs each one until none is left and names them on stderr. The exit code is
the command's. Linux only, as the ROS wheels."""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

PR_SET_CHILD_SUBREAPER = 36  # prctl(2)
GRACE = 2.0  # s for what the command left to end by itself before it is killed


def children() -> dict[int, str]:
    """The live processes whose parent is this one (pid → command line); zombies left out."""
    found = {}
    me = os.getpid()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        state, ppid = stat.rpartition(")")[2].split()[:2]  # the name may hold spaces
        if int(ppid) == me and state != "Z":
            found[int(entry.name)] = cmdline.replace(b"\0", b" ").decode(errors="replace")
    return found


def reap_all() -> list[str]:
    """Give the orphans GRACE s to end by themselves (a multiprocessing resource tracker ends
    once the pipe of the process it served closes), then SIGKILL every one left (each
    orphan's own children come up to us in turn) and collect the exit statuses; the command
    lines killed."""
    end = time.monotonic() + GRACE
    while children() and time.monotonic() < end:
        time.sleep(0.05)
        _collect()
    killed = []
    while left := children():
        for pid, cmdline in left.items():
            try:
                os.kill(pid, signal.SIGKILL)
                killed.append(cmdline.strip()[:160])
            except ProcessLookupError:
                pass
        time.sleep(0.05)
        _collect()
    _collect()
    return killed


def _collect() -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def main(argv: list[str]) -> int:
    if not argv:
        print("usage: reap.py COMMAND [ARGS...]", file=sys.stderr)
        return 2
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_CHILD_SUBREAPER)")
    proc = subprocess.Popen(argv)
    status = None
    while status is None:
        try:
            # every orphan that ends meanwhile is collected here too (no zombies pile up)
            pid, st = os.waitpid(-1, 0)
        except KeyboardInterrupt:  # Ctrl-C reaches the command too: let it finish its way
            continue
        if pid == proc.pid:
            status = st
    code = os.waitstatus_to_exitcode(status)
    killed = reap_all()
    if killed:
        print(f"reap.py: killed {len(killed)} process(es) the run left behind:", file=sys.stderr)
        for cmdline in killed:
            print(f"  {cmdline}", file=sys.stderr)
    return code if code >= 0 else 128 - code  # killed by a signal: the shell's convention


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
