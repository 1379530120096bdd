# SPDX-License-Identifier: Apache-2.0
"""Issue 23 item 5: every text file a tool reads is read with a bound, and only from a regular
file. /dev/zero as a parameter file, a FIFO as a part program, a directory, a sparse file of
1 GB: a clear message naming the file at once (the test's RLIMIT_AS bound would end a read
that grew without one), never a hang."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from ballscrew_ros.analysis.loaders import LoadError, load_signal
from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.metadata import read_metadata
from ballscrew_ros.file_input import MAX_YAML_BYTES, read_regular
from ballscrew_ros.params import ParameterError, load_params
from ballscrew_ros.yaml_io import YamlInputError, read_yaml_file

MEMORY_BOUND = 3 << 30  # bytes of address space a child may take (the package loads in ~1.5)


def bounded(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """A console module in a child with RLIMIT_AS = MEMORY_BOUND: an unbounded read of an
    endless file ends in MemoryError there, not in a swapping machine."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BOUND, MEMORY_BOUND))

    return subprocess.run(
        [sys.executable, "-m", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limit,
        check=False,
    )


@pytest.fixture()
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.yaml"
    os.mkfifo(path)
    return path


@pytest.fixture()
def sparse(tmp_path: Path) -> Path:
    """A regular file of MAX_YAML_BYTES + 1 bytes (sparse: no disk used)."""
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:
        f.truncate(MAX_YAML_BYTES + 1)
    return path


def test_dev_zero_as_a_parameter_file_is_refused_at_once() -> None:
    with pytest.raises(ParameterError, match=r"/dev/zero: a character device, not a regular"):
        load_params("/dev/zero")
    with pytest.raises(YamlInputError, match="character device"):
        read_yaml_file("/dev/urandom")


def test_a_fifo_is_refused_without_blocking(fifo: Path) -> None:
    # nobody writes the FIFO: a blocking open would hang here (pytest-timeout ends it)
    with pytest.raises(ParameterError, match=r"a FIFO \(named pipe\), not a regular file"):
        load_params(fifo)


def test_a_directory_and_a_file_over_the_limit_are_refused(tmp_path: Path, sparse: Path) -> None:
    with pytest.raises(ParameterError, match="a directory, not a regular file"):
        load_params(tmp_path)
    with pytest.raises(
        ParameterError,
        match=rf"{MAX_YAML_BYTES + 1} bytes, more than the "
        rf"{MAX_YAML_BYTES} bytes a YAML file may have",
    ):
        load_params(sparse)


def test_the_read_itself_is_bounded(tmp_path: Path) -> None:
    """A file that is within the limit when opened but longer when read (it grows) is
    refused after limit + 1 bytes: the read never takes more."""
    path = tmp_path / "grows.txt"
    path.write_bytes(b"x" * 100)
    with pytest.raises(ValueError, match="may have"):
        read_regular(path, 50, "test file")
    assert read_regular(path, 100, "test file") == b"x" * 100


@pytest.mark.slow  # three CLI processes (~7 s)
def test_part_program_scenario_and_study_from_dev_zero_exit_2() -> None:
    for args in (
        ("ballscrew_ros.cli.program", "run", "/dev/zero"),
        ("ballscrew_ros.cli.sim", "run", "--scenario", "/dev/zero"),
        ("ballscrew_ros.cli.study", "run", "/dev/zero", "--out", "/nonexistent/x"),
        ("ballscrew_ros.cli.program", "run", "prog.nc", "--params", "/dev/zero"),
    ):
        r = bounded(*args)
        assert r.returncode == 2, (args, r.returncode, r.stderr[-2000:])
        assert "Traceback" not in r.stderr and "MemoryError" not in r.stderr, r.stderr
        assert "/dev/zero" in r.stderr or "prog.nc" in r.stderr, r.stderr


def test_tables_and_metadata_that_are_no_regular_files(tmp_path: Path, fifo: Path) -> None:
    table = tmp_path / "log.csv"
    os.mkfifo(table)
    with pytest.raises(LoadError, match=r"log.csv: a FIFO"):
        load_signal(table, rate=1000.0)
    bag = tmp_path / "bag"
    bag.mkdir()
    os.symlink("/dev/zero", bag / "metadata.yaml")
    with pytest.raises(BagError, match="character device, not a regular file"):
        read_metadata(bag)


@pytest.mark.parametrize("where", ["file", "under-a-file", "dangling-link"])
def test_an_output_folder_where_a_file_is_is_refused_before_the_work(
    where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # found only when the results were written, after the whole run, as "[Errno 17] File
    # exists" (ballscrew-compare, -twin, -calibrate)
    from ballscrew_ros.cli.calibrate import main as calibrate
    from ballscrew_ros.cli.compare import main as compare
    from ballscrew_ros.cli.twin import main as twin

    (tmp_path / "f").write_text("kept\n")
    (tmp_path / "link").symlink_to(tmp_path / "nothing")
    out, blocker = {
        "file": (tmp_path / "f", ""),
        "under-a-file": (tmp_path / "f" / "sub", f"{tmp_path / 'f'} "),
        "dangling-link": (tmp_path / "link", ""),
    }[where]
    table = tmp_path / "m.csv"
    table.write_text("time,acc\n" + "".join(f"{i / 1e3},{(-1) ** i}\n" for i in range(2000)))
    runs = (
        (compare, ["--measured", str(table), "--channel", "acc", "--out", str(out)]),
        (calibrate, ["resonance", "--measured-hz", "300", "--out", str(out)]),
        (
            twin,
            [
                "--measured",
                str(table),
                "--velocity-col",
                "acc",
                "--accel-col",
                "acc",
                "--out",
                str(out),
            ],
        ),
    )
    for main, argv in runs:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"--out {out}: {blocker}exists and is not a folder" in err, err
    assert (tmp_path / "f").read_text() == "kept\n"
