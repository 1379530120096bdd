# SPDX-License-Identifier: Apache-2.0
"""Child processes of the suite, each bounded in time and memory: run a command line to its end
(peak RSS from the kernel's rusage), or keep one running and sample its RSS. A child is always
started in its own session so the whole process group can be killed."""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

POLL = 0.02  # s between the checks of a running child
#: a file where every child started records its pid (its process group: each is a session
#: leader), so that the runner can kill what an experiment killed mid-way left behind
PIDS_ENV = "BALLSCREW_STRESS_PIDS"


PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when its parent ends


def die_with_parent(then: Callable[[], None] | None = None) -> Callable[[], None]:
    """A ``preexec_fn`` that has the kernel SIGKILL the child when the thread that started it
    ends, then runs ``then``. A parent ended by os._exit (pytest-timeout's thread method) or
    SIGKILL runs no clean-up of its own, and a child in a session of its own survives it: a
    node left running at speed after its test. The signal is set in the child, so check that
    the parent has not already gone in between (its parent is then another process)."""
    parent = os.getpid()

    def preexec() -> None:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG)")
        if os.getppid() != parent:
            os._exit(1)
        if then is not None:
            then()

    return preexec


def register(pid: int) -> None:
    path = os.environ.get(PIDS_ENV)
    if path:
        with open(path, "a") as f:
            f.write(f"{pid}\n")


def kill_registered(path: Path) -> int:
    """SIGKILL the process group of every pid in ``path`` that still runs as one of ours (a
    session leader running this package: a reused pid is left alone); how many."""
    killed = 0
    if path.is_file():
        for pid in {int(x) for x in path.read_text().split()}:
            try:
                ours = (
                    b"ballscrew_ros" in Path(f"/proc/{pid}/cmdline").read_bytes()
                    and os.getpgid(pid) == pid
                )
            except (OSError, ProcessLookupError):
                ours = False
            if not ours:
                continue
            try:
                os.killpg(pid, signal.SIGKILL)
                killed += 1
            except (ProcessLookupError, PermissionError):
                pass
    return killed


@dataclass
class ChildRun:
    argv: list[str]
    returncode: int | None  # None: killed by the suite (see ``killed``)
    stdout: str
    stderr: str
    wall_s: float
    peak_rss_mb: float  # the child's VmHWM, sampled every POLL s
    killed: str = ""  # why the suite killed it: timeout or memory

    @property
    def traceback(self) -> bool:
        return "Traceback (most recent call last)" in self.stdout + self.stderr

    def clear_error(self) -> str:
        """'' when this is a clear refusal (exit 2, a message on stderr, no traceback), else what
        it was instead."""
        if self.killed:
            return f"killed after {self.wall_s:.1f} s: {self.killed}"
        if self.traceback:
            last = (self.stderr or self.stdout).strip().splitlines()[-1:]
            return f"traceback (exit {self.returncode}): {' '.join(last)[:160]}"
        if self.returncode != 2:
            return f"exit {self.returncode}, expected 2"
        if not self.stderr.strip():
            return "exit 2 without a message on stderr"
        return ""

    def message(self) -> str:
        text = (self.stderr.strip() or self.stdout.strip()).splitlines()
        return text[-1][:200] if text else ""


def module_argv(module: str, *args: str) -> list[str]:
    """This interpreter running ``python -m module args`` (the console scripts' modules)."""
    return [sys.executable, "-m", module, *args]


def rss_mb(pid: int | str, field: str = "VmRSS") -> float:
    """Resident set size of a running process [MB] (0 when it is gone; ``pid`` "self" is this
    one); ``VmHWM`` its peak since its exec (ru_maxrss keeps the forking parent's peak)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        pass
    return 0.0


def kill_group(proc: subprocess.Popen[Any], sig: int = signal.SIGKILL) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def run_bounded(
    argv: list[str],
    timeout: float,
    rss_limit_mb: float = 1500.0,
    env: dict[str, str] | None = None,
    cwd: Path | None = None,
) -> ChildRun:
    """Run ``argv`` to its end, killing it (and its group) past ``timeout`` s or past
    ``rss_limit_mb`` of resident memory; stdout and stderr go through files (no pipe stalls).
    The peak is the child's own high-water mark (/proc VmHWM, reset by exec), sampled while it
    runs: ru_maxrss of a forked child starts at the parent's size, which hides the child's."""
    with (
        open(os.devnull, "rb") as stdin,
        tempfile.TemporaryFile() as out,
        tempfile.TemporaryFile() as err,
    ):
        t0 = time.monotonic()
        proc = subprocess.Popen(
            argv,
            stdin=stdin,
            stdout=out,
            stderr=err,
            env=env,
            cwd=cwd,
            start_new_session=True,
            preexec_fn=die_with_parent(),
        )
        register(proc.pid)
        killed, peak, status = "", 0.0, None
        while status is None:
            peak = max(peak, rss_mb(proc.pid, "VmHWM"))
            pid, st, _ = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                status = st
                break
            elapsed = time.monotonic() - t0
            if elapsed > timeout and not killed:
                killed = f"no exit within {timeout:g} s"
            elif not killed and rss_mb(proc.pid) > rss_limit_mb:
                killed = f"resident memory above {rss_limit_mb:g} MB"
            if killed:
                kill_group(proc)
                _, status, _ = os.wait4(proc.pid, 0)
                break
            time.sleep(POLL)
        wall = time.monotonic() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        kill_group(proc)  # anything it left behind in its group
        out.seek(0)
        err.seek(0)
        return ChildRun(
            argv,
            None if killed else proc.returncode,
            out.read().decode(errors="replace"),
            err.read().decode(errors="replace"),
            wall,
            peak,
            killed,
        )
