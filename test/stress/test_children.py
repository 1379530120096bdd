# SPDX-License-Identifier: Apache-2.0
"""No process the suite starts outlives what started it: a child of the rig or of run_bounded is
killed by the kernel when its starter ends by os._exit (pytest-timeout's thread method) or
SIGKILL, and scripts/reap.py, which scripts/test runs pytest under, kills whatever else a run
left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from domains import domain

ROOT = Path(__file__).resolve().parents[2]
REAP = ROOT / "scripts" / "reap.py"
#: a child in a session of its own that sleeps for ever; the starter prints its pid, then ends
#: without any clean-up (os._exit, as pytest-timeout's thread method does)
STARTER = textwrap.dedent("""
    import os, subprocess, sys
    from ballscrew_ros.stress.children import die_with_parent
    child = subprocess.Popen(
        [sys.executable, "-c", "import time; time.sleep(600)"],
        stdin=subprocess.DEVNULL,  # holds no pipe of the test open
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        preexec_fn=die_with_parent() if sys.argv[1] == "guarded" else None,
    )
    print(child.pid, flush=True)
    os._exit(3)
""")


def running(pid: int) -> bool:
    """``pid`` is a live process (a zombie, killed and not yet collected, is not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def gone_within(pid: int, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while running(pid):
        if time.monotonic() > end:
            return False
        time.sleep(0.02)
    return True


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def started_pid(out: str) -> int:
    return int(out.split()[0])


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=120, env=env())


def test_a_guarded_child_dies_with_its_starter() -> None:
    started = run(sys.executable, "-c", STARTER, "guarded")
    assert started.returncode == 3, started.stderr
    assert gone_within(started_pid(started.stdout), 10.0)


def test_an_unguarded_child_survives_and_reap_kills_it() -> None:
    """The counter-case (what the guard is for), then the reaper: the command's exit code, the
    orphan killed and named."""
    started = run(sys.executable, "-c", STARTER, "unguarded")
    orphan = started_pid(started.stdout)
    try:
        assert not gone_within(orphan, 1.0)  # nothing kills it: it would run for 10 min
    finally:
        os.kill(orphan, signal.SIGKILL)
    reaped = run(sys.executable, str(REAP), sys.executable, "-c", STARTER, "unguarded")
    assert reaped.returncode == 3, reaped.stderr
    assert not running(started_pid(reaped.stdout))
    assert "killed 1 process(es) the run left behind" in reaped.stderr
    assert "time.sleep(600)" in reaped.stderr


#: a command under reap.py: an orphan that ends at once (its parent gone first), then how many
#: zombies reap.py (this command's parent) holds half a second later
ORPHAN_THAT_ENDS = textwrap.dedent("""
    import os, subprocess, sys, time
    from pathlib import Path
    subprocess.Popen([sys.executable, "-c", "import subprocess, sys; "
                      "subprocess.Popen([sys.executable, '-c', 'pass'])"]).wait()
    time.sleep(0.5)
    zombies = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            state, ppid = stat.read_text().rpartition(")")[2].split()[:2]
        except OSError:
            continue
        zombies += int(ppid) == os.getppid() and state == "Z"
    print(zombies)
""")


def test_reap_collects_orphans_that_end_during_the_run() -> None:
    """A long run's ended orphans (every node a test stopped) are collected as they end, not
    held as zombies to the end."""
    done = run(sys.executable, str(REAP), sys.executable, "-c", ORPHAN_THAT_ENDS)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0"]


def test_reap_waits_for_an_orphan_that_ends_by_itself() -> None:
    """What ends within the grace period (a multiprocessing resource tracker once its process is
    gone) is neither killed nor named."""
    code = (
        "import subprocess, sys; subprocess.Popen([sys.executable, '-c', "
        "'import time; time.sleep(0.5)'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)"
    )
    done = run(sys.executable, str(REAP), sys.executable, "-c", code)
    assert done.returncode == 0
    assert "left behind" not in done.stderr


def test_reap_passes_the_exit_code_and_leaves_nothing_when_nothing_was_left() -> None:
    done = run(sys.executable, str(REAP), sys.executable, "-c", "raise SystemExit(5)")
    assert done.returncode == 5
    assert "left behind" not in done.stderr
    killed = run(
        sys.executable, str(REAP), sys.executable, "-c", "import os; os.kill(os.getpid(), 9)"
    )
    assert killed.returncode == 128 + signal.SIGKILL


def test_a_node_of_the_rig_dies_with_the_test_process_that_started_it(tmp_path: Path) -> None:
    """The rig's AxisNode, started by a process that then ends by os._exit: the node (in a
    session of its own, so no group kill reaches it) is gone at once, not left at full speed."""
    code = textwrap.dedent(f"""
        import os, sys
        from pathlib import Path
        from ballscrew_ros.stress.rig import AxisNode
        node = AxisNode({domain(4)}, Path(sys.argv[1]), params={{"speed_factor": 0.0}})
        print(node.proc.pid, flush=True)
        os._exit(3)
    """)
    started = run(sys.executable, "-c", code, str(tmp_path / "node.log"))
    assert started.returncode == 3, started.stderr
    assert gone_within(started_pid(started.stdout), 10.0), (tmp_path / "node.log").read_text()
