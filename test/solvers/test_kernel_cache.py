# SPDX-License-Identifier: Apache-2.0
"""numba's cache of the compiled kernels follows every source they compile (kernel_cache): an
edit of axis/cascade.py, which the drive kernel compiles into itself, must reach the fast
backend (numba alone keeps the old machine code: seen)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ballscrew_ros
from ballscrew_ros.solvers.kernel_cache import DIGEST_NAME, drop_stale


def cached_files(folder: Path) -> set[str]:
    return {p.name for p in (folder / "__pycache__").glob("*.nb[ic]")}


def test_the_cache_of_the_sources_is_dropped_when_one_of_them_changes(tmp_path):
    kernels, callee = tmp_path / "solvers" / "fast.py", tmp_path / "axis" / "cascade.py"
    for source in (kernels, callee):
        (source.parent / "__pycache__").mkdir(parents=True)
        source.write_text(f"# {source.stem}\n")
    other = tmp_path / "axis" / "__pycache__" / "other.f-1.py311.nbi"  # not one of the sources

    def fill() -> None:
        for name in ("fast._advance-1.py311.nbi", "fast._advance-1.py311.1.nbc"):
            (kernels.parent / "__pycache__" / name).write_text("")
        (callee.parent / "__pycache__" / "cascade.cascade_cycle-7.py311.nbi").write_text("")
        other.write_text("")

    fill()
    assert drop_stale([kernels, callee])  # no digest yet: built from unknown sources
    assert cached_files(kernels.parent) == set()
    assert cached_files(callee.parent) == {other.name}
    assert (kernels.parent / "__pycache__" / DIGEST_NAME).read_text().strip()
    fill()
    assert not drop_stale([kernels, callee])  # the sources it was built from: kept
    assert len(cached_files(kernels.parent)) == 2
    callee.write_text("# cascade, edited\n")
    assert drop_stale([kernels, callee])  # the callee changed: the caller goes too
    assert cached_files(kernels.parent) == set()
    assert cached_files(callee.parent) == {other.name}


PROBE = """
from ballscrew_ros.node_settings import default_cascade
from ballscrew_ros.params import load_params
from ballscrew_ros.session import TORQUE, AxisCommand, Session, default_limits
p = load_params(overrides={"integrator.dt": 5e-5, "drive.model": "servo"})
s = Session(p, output_period=1e-3, backend="fast", limits=default_limits(p),
            cascade=default_cascade())
s.set_command(AxisCommand(mode=TORQUE, torque=2.0))
print(s.advance(5).motor_torque[-1])
"""
TORQUE_LINE = "        limited = max(-t_max, min(t_max, torque_ref))\n"


@pytest.mark.slow
def test_an_edit_of_the_cascade_reaches_the_compiled_drive_kernel(tmp_path):
    """A copy of the package (its cache too, if built), run, its cascade edited (the torque
    loop halves the command), run again: the fast backend steps the edited cascade."""
    package = tmp_path / "ballscrew_ros"
    shutil.copytree(Path(ballscrew_ros.__file__).parent, package)

    def torque() -> float:
        run = subprocess.run(
            [sys.executable, "-c", PROBE],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=900,
            env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"},
        )
        assert run.returncode == 0, run.stderr
        return float(run.stdout.split()[-1])

    assert torque() == pytest.approx(2.0, rel=1e-6)
    cascade = package / "axis" / "cascade.py"
    text = cascade.read_text()
    assert text.count(TORQUE_LINE) == 1
    cascade.write_text(text.replace(TORQUE_LINE, TORQUE_LINE.replace("= max", "= 0.5 * max")))
    assert torque() == pytest.approx(1.0, rel=1e-6)
