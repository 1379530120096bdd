# SPDX-License-Identifier: Apache-2.0
"""The package as colcon and pip see it: package.xml, setup.py entry points, shipped config."""

from __future__ import annotations

import ast
import importlib
import os
import platform
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from domains import domain

ROOT = Path(__file__).resolve().parents[1]


def scripts() -> dict[str, str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "SCRIPTS":
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no SCRIPTS dict")


def test_package_xml_is_format_3_with_ros_dependencies():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "ballscrew_ros"
    deps = {e.text for e in root.findall("exec_depend")}
    for dep in (
        "rclpy",
        "std_msgs",
        "geometry_msgs",
        "sensor_msgs",
        "diagnostic_msgs",
        "rosgraph_msgs",
        "std_srvs",
        "python3-numpy",
        "python3-scipy",
        "python3-yaml",
    ):
        assert dep in deps
    assert root.find("export/build_type").text == "ament_python"
    assert (ROOT / "resource" / "ballscrew_ros").exists()
    assert "lib/ballscrew_ros" in (ROOT / "setup.cfg").read_text()


def test_every_console_script_resolves():
    names = scripts()
    assert "ballscrew-sim" in names
    for name, target in names.items():
        module, func = target.split(":")
        assert callable(getattr(importlib.import_module(module), func)), name


def test_the_stress_script_is_the_module_form():
    """`ballscrew-stress` runs `python -m ballscrew_ros.stress`'s main: same options, same exit
    codes, one name in their messages."""
    assert scripts()["ballscrew-stress"] == "ballscrew_ros.stress.__main__:main"
    r = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.stress", "no-such-experiment"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert "ballscrew-stress: unknown experiment(s): no-such-experiment" in r.stderr


def _built_package(tmp_path: Path) -> Path:
    """The package as setuptools lays it out for pip and colcon (build_py: modules and
    package_data), built from the sources into ``tmp_path``."""
    pytest.importorskip("setuptools", reason="setuptools builds the package (python3-setuptools)")
    subprocess.run(
        [sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(tmp_path)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=300,
    )
    return tmp_path / "ballscrew_ros"


def _source_configs() -> list[Path]:
    return sorted(p.relative_to(ROOT / "config") for p in (ROOT / "config").rglob("*.yaml"))


@pytest.mark.slow
def test_every_config_file_ships_in_the_package(tmp_path):
    """Every YAML under config/ lands, byte for byte, where the code looks for it in an
    installed package (not through the source tree's ballscrew_ros/config symlink)."""
    from ballscrew_ros.node_settings import NODE_CONFIG
    from ballscrew_ros.params import DEFAULT_CONFIG
    from ballscrew_ros.study.defaults import STUDY_DEFAULTS

    built = _built_package(tmp_path)
    shipped = sorted(p.relative_to(built / "config") for p in (built / "config").rglob("*.yaml"))
    assert shipped == _source_configs()
    for rel in shipped:
        assert (built / "config" / rel).read_bytes() == (ROOT / "config" / rel).read_bytes()
    assert not (built / "config").is_symlink()
    for used in (DEFAULT_CONFIG, NODE_CONFIG, STUDY_DEFAULTS):
        assert (built / "config" / used.name).is_file(), used.name


def test_the_version_is_written_once_in_package_xml(monkeypatch):
    """package.xml holds the version; setup.py (what pip and the distribution metadata see) and
    ``ballscrew_ros.__version__`` read it, and no other source file spells it."""
    import ballscrew_ros

    pytest.importorskip("setuptools", reason="setuptools builds the package (python3-setuptools)")
    version = ET.parse(ROOT / "package.xml").getroot().findtext("version").strip()
    assert ballscrew_ros.__version__ == version
    monkeypatch.chdir(ROOT)
    dist = importlib.import_module("distutils.core").run_setup(
        str(ROOT / "setup.py"), stop_after="init"
    )
    assert dist.get_version() == version
    spelled = [
        str(p.relative_to(ROOT))
        for p in [ROOT / "setup.py", *sorted((ROOT / "ballscrew_ros").rglob("*.py"))]
        if f'"{version}"' in p.read_text() or f"'{version}'" in p.read_text()
    ]
    assert not spelled, f"the version {version} is written again in {spelled}"


@pytest.mark.slow
def test_the_built_package_is_marked_typed(tmp_path):
    """py.typed (PEP 561) ships with the modules, so a user's type checker reads the hints."""
    assert (_built_package(tmp_path) / "py.typed").is_file()


def test_share_directory_gets_config_launch_urdf_and_the_marker(monkeypatch):
    """What colcon installs under share/ (setup.py data_files) for ros2 launch and rosdep."""
    pytest.importorskip("setuptools", reason="setuptools builds the package (python3-setuptools)")
    run_setup = importlib.import_module("distutils.core").run_setup
    monkeypatch.chdir(ROOT)  # setup.py globs relative to the working directory
    dist = run_setup(str(ROOT / "setup.py"), stop_after="init")
    installed = {str(Path(d) / Path(f).name) for d, files in dist.data_files for f in files}
    share = "share/ballscrew_ros"
    for rel in _source_configs():
        assert f"{share}/config/{rel}" in installed, rel
    for path in (
        "package.xml",
        *(
            str(p.relative_to(ROOT))
            for p in sorted((ROOT / "launch").glob("*.launch.py"))
            + sorted((ROOT / "urdf").iterdir())
        ),
    ):
        assert f"{share}/{path}" in installed, path
    assert "share/ament_index/resource_index/packages/ballscrew_ros" in installed


def test_requirements_are_pinned():
    for name in ("requirements.txt", "requirements-test.txt", "requirements-ros.txt"):
        for line in (ROOT / name).read_text().splitlines():
            line = line.split("#")[0].strip()
            if line and not line.startswith("-r"):
                assert "==" in line, f"{name}: {line} is not pinned"


def test_ros_children_keep_discovery_local(monkeypatch):
    """What the project starts itself runs with localhost discovery unless the user chose."""
    from ballscrew_ros.ros.environment import DISCOVERY_RANGE, local_ros_env

    monkeypatch.delenv(DISCOVERY_RANGE, raising=False)
    env = local_ros_env(domain(7))
    assert env[DISCOVERY_RANGE] == "LOCALHOST" and env["ROS_DOMAIN_ID"] == str(domain(7))
    monkeypatch.setenv(DISCOVERY_RANGE, "SUBNET")
    assert local_ros_env()[DISCOVERY_RANGE] == "SUBNET"


def _python(code: str, **env: str) -> str:
    """Run ``code`` in a fresh interpreter with no BLAS-thread or plot-backend variables set
    (except those given); returns its stdout."""
    from ballscrew_ros.entry import BLAS_THREAD_VARS

    base = {k: v for k, v in os.environ.items() if k not in (*BLAS_THREAD_VARS, "MPLBACKEND")}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**base, **env},
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


@pytest.mark.slow
def test_importing_the_package_changes_nothing_in_the_process():
    out = _python("""
        import os
        import matplotlib
        matplotlib.use("svg")
        import ballscrew_ros, ballscrew_ros.study.outputs, ballscrew_ros.study.runner
        from ballscrew_ros.entry import BLAS_THREAD_VARS
        print(matplotlib.get_backend(), [v for v in BLAS_THREAD_VARS if v in os.environ])
    """)
    assert out == "svg []"


@pytest.mark.slow
def test_prepare_process_limits_blas_and_picks_agg_unless_the_user_chose():
    code = """
        import os
        import numpy, matplotlib
        from ballscrew_ros.entry import blas_threads, prepare_process
        before = blas_threads()
        prepare_process()
        print(before, blas_threads(), os.environ["OMP_NUM_THREADS"], matplotlib.get_backend())
    """
    before, after, omp, backend = _python(code).split()
    if before == "None":
        pytest.skip("numpy's BLAS here is not OpenBLAS: only the variables act")
    assert (after, omp, backend.lower()) == ("1", "1", "agg")
    before, after, omp, backend = _python(code, OMP_NUM_THREADS="2", MPLBACKEND="svg").split()
    assert (after, omp, backend) == (before, "2", "svg")


def test_prepare_process_fixes_the_mmap_threshold_unless_the_user_chose(monkeypatch):
    # issue 16 D13: a recording frees MiB-sized buffers all the time; glibc's dynamic threshold
    # then serves them from the heap, which they fragment (the stress soak measures the slope)
    from ballscrew_ros import entry

    calls = []
    monkeypatch.setattr(entry, "fix_mmap_threshold", calls.append)
    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_", raising=False)
    entry.prepare_process()
    monkeypatch.setenv("MALLOC_MMAP_THRESHOLD_", "1048576")
    entry.prepare_process()
    assert calls == [entry.MMAP_THRESHOLD]
    monkeypatch.undo()
    if platform.libc_ver()[0] == "glibc":
        assert entry.fix_mmap_threshold(entry.MMAP_THRESHOLD)  # glibc took it


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="malloc_trim is glibc's")
def test_release_free_memory_returns_pages_free_would_keep():
    # issue 16 D13: the mechanism the bag writer's flush loop relies on. 64 KiB blocks (below
    # the mmap threshold: from the heap) each pinned by a small block after it: freeing them
    # leaves holes free() cannot give back; malloc_trim gives their pages back
    out = _python("""
        import ctypes
        from ballscrew_ros.entry import fix_mmap_threshold, release_free_memory
        fix_mmap_threshold(256 * 1024)
        libc = ctypes.CDLL(None)
        libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
        libc.free.argtypes = [ctypes.c_void_p]
        def rss_mb():
            fields = open("/proc/self/statm").read().split()
            return int(fields[1]) * 4096 / 2**20
        big, pins = [], []
        for _ in range(1600):                     # 100 MiB
            big.append(libc.malloc(65536))
            ctypes.memset(big[-1], 1, 65536)
            pins.append(libc.malloc(3000))  # a size the bins rarely hold: it lands after its block
        full = rss_mb()
        for block in big:
            libc.free(block)
        freed = rss_mb()
        released = release_free_memory()
        print(full, freed, rss_mb(), released)
    """)
    full, freed, trimmed, released = out.split()
    full, freed, trimmed = float(full), float(freed), float(trimmed)
    assert released == "True"
    assert full - trimmed > 90, (full, freed, trimmed)
    if full - freed > 30:
        # the pins did not land between the blocks (glibc's layout depends on what the
        # interpreter left in its bins): free() gave the pages back itself
        pytest.skip(
            f"free() returned {full - freed:.0f} MiB itself here: no holes were left "
            "for malloc_trim to give back"
        )
    # free() kept the holes; malloc_trim gave them back
    assert freed - trimmed > 70, (full, freed, trimmed)


def test_every_source_file_names_its_license():
    """package.xml and setup.py say Apache-2.0; LICENSE holds the text; each source says it too."""
    assert "Apache License" in (ROOT / "LICENSE").read_text()
    sources = sorted(
        p for d in ("ballscrew_ros", "test", "launch") for p in (ROOT / d).rglob("*.py")
    )
    missing = [
        str(p.relative_to(ROOT))
        for p in sources + [ROOT / "setup.py"]
        if "SPDX-License-Identifier: Apache-2.0" not in p.read_text().splitlines()[0]
    ]
    assert not missing, f"first line '# SPDX-License-Identifier: Apache-2.0' missing: {missing}"


def test_every_command_line_main_prepares_its_process():
    """Importing the package changes nothing, so each entry point (console scripts, benchmarks)
    calls prepare_process()."""
    mains = [
        p
        for layer in ("cli", "bench")
        for p in sorted((ROOT / "ballscrew_ros" / layer).glob("*.py"))
        if "\ndef main(" in p.read_text()
    ]
    missing = [p.name for p in mains if "    prepare_process()\n" not in p.read_text()]
    assert mains and not missing, f"main() without prepare_process(): {missing}"
