# SPDX-License-Identifier: Apache-2.0
"""Labelled fault datasets (issue 26 item 8): bad dataset files, the grid, a nut spall told from
the healthy screw by the manifest's features, the cache, the interrupted CLI, and the same
manifest on a Dask LocalCluster of 2 workers, one of them killed mid-run.

The runs are at dt = 1e-5 s with the fast backend and last 0.2 s of model time."""

from __future__ import annotations

import copy
import csv
import itertools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ballscrew_ros.study.dataset import dataset_tasks, run_dataset
from ballscrew_ros.study.dataset_spec import (
    DatasetError,
    dataset_from_mapping,
    load_dataset,
)
from ballscrew_ros.study.manifest import COLUMNS, write_dataset

ROOT = Path(__file__).resolve().parents[2]
NUT_SPALL = {
    "name": "nut_spall",
    "set": {"spall_surface": [0], "spall_angle": [1.0], "spall_length": [1.0e-3]},
    "severity_key": "spall_depth",
    "severities": [1.0e-6],
}
#: two cases: the healthy screw and a 1 µm nut spall, 0.2 s at 600 rpm without load
SMALL = {
    "name": "small",
    "model": {"integrator": {"dt": 1e-5}},
    "duration": 0.2,
    "discard": 0.02,
    "output_period": 1e-4,
    "envelope_resolution": 5.0,
    "faults": [{"name": "healthy"}, NUT_SPALL],
    "speeds": {"rpm": [600]},
    "loads": [0.0],
}
#: eight cases: both kinds at two speeds and two loads
GRID = {**SMALL, "name": "grid", "speeds": {"rpm": [600, 1200]}, "loads": [0.0, 1000.0]}


def _with(change: dict) -> dict:
    data = copy.deepcopy(SMALL)
    for key, value in change.items():
        if key.startswith("faults[1]."):
            data["faults"][1][key.removeprefix("faults[1].")] = value
        else:
            data[key] = value
    return data


@pytest.mark.parametrize(
    "change, message",
    [
        ({"faultz": []}, r"dataset\.faultz: unknown key"),
        ({"faults": [NUT_SPALL]}, r"faults: no \{name: healthy\} entry"),
        (
            {"faults": [{"name": "healthy", "severities": [1.0]}, NUT_SPALL]},
            r"faults\[0\]\.severities: the healthy kind",
        ),
        ({"faults[1].severities": []}, r"faults\[1\]\.severities: expected a non-empty list"),
        ({"faults[1].severities": [[5e-6]]}, r"faults\[1\]\.severities\[0\]: expected a number"),
        ({"faults[1].severities": [1e-6, 1e-6]}, r"faults\[1\]\.severities: .* repeats"),
        ({"faults[1].severities": [-1e-6]}, r"faults\[1\]\.severities\[0\] = -1e-06 is out of"),
        (
            {
                "faults[1].severity_key": "spall_length",
                "faults[1].set": {"spall_surface": [0], "spall_depth": [-1e-6]},
            },
            r"faults\[1\]\.severities\[0\]: imperfections\.spall_depth\[0\] = -1e-06 m is out of",
        ),
        ({"faults[1].severity_key": "spall_dept"}, r"faults\[1\]\.severity_key: 'spall_dept'"),
        ({"faults[1].set": {"spall_surfce": [0]}}, r"faults\[1\]\.set\.spall_surfce: unknown"),
        (
            {"faults[1].set": {"spall_surface": [0], "spall_depth": [1e-6]}},
            r"faults\[1\]\.set\.spall_depth: the severity key",
        ),
        ({"faults[1].name": "nut spall"}, r"faults\[1\]\.name: 'nut spall'"),
        (
            {
                "faults": [
                    {"name": "healthy"},
                    {"name": "worn", "severity_key": "initial_travel_km", "severities": [10.0]},
                ]
            },
            r"faults\[1\]\.severities\[0\]: worn puts no imperfection in effect",
        ),
        ({"speeds": {"rpm": [600], "feed_m_s": [0.1]}}, r"speeds: give one of"),
        ({"speeds": {"rpm": [0]}}, r"speeds\.rpm\[0\]: 0: at standstill"),
        (
            {"speeds": {"rpm": [600, 3000]}},
            r"speeds\.rpm\[1\] = 3000: a feed of 0\.8 m/s, above the axis' "
            r"limits\.max_speed = 0\.5",
        ),
        ({"loads": [1e9]}, r"loads\[0\] = 1e\+09 N is out of range"),
        (
            {"loads": [1000.0, 1000.0001]},
            r"speeds, loads: two cases would both be "
            r"'healthy_0_600rpm_1000N_seed0'",
        ),
        ({"seeds": [0, 1]}, r"seeds: \[0, 1\]: a seed changes only the ball diameters"),
        ({"envelope_resolution": 1.0}, r"envelope_resolution: record of 0\.2 s is too short"),
        ({"output_period": 1.5e-5}, r"output_period = 1\.5e-05 s: must be a whole multiple"),
        (
            {"output_period": 5e-3, "duration": 1.0},
            r"output_period = 0\.005 s: the screw_passage_hz line of rpm 600 is 103\.8 Hz, "
            r"above the "
            r"sample rate's Nyquist frequency 100 Hz",
        ),
        ({"model": {"integrator": {"dt": -1}}}, r"integrator\.dt"),
    ],
    ids=[
        "unknown_key",
        "no_healthy",
        "healthy_severities",
        "empty_severities",
        "list_severity",
        "repeated_severity",
        "negative_severity",
        "negative_depth",
        "severity_key",
        "set_key",
        "severity_key_set",
        "name",
        "no_effect",
        "two_speed_keys",
        "standstill",
        "too_fast",
        "load",
        "same_id",
        "seeds_without_scatter",
        "resolution",
        "output_period",
        "nyquist",
        "model",
    ],
)
def test_bad_dataset_gives_an_error_naming_the_key(change, message):
    with pytest.raises(DatasetError, match=message):
        dataset_from_mapping(_with(change))


def test_a_dataset_without_its_optional_keys_takes_the_shipped_defaults():
    optional = ("discard", "output_period", "envelope_resolution")
    data = {k: v for k, v in SMALL.items() if k not in optional}
    dataset = dataset_from_mapping({**data, "duration": 1.0})  # a 2.5 Hz bin needs 0.4 s
    assert (dataset.position, dataset.discard, dataset.output_period) == (0.5, 0.0, 1e-4)
    assert (dataset.envelope_resolution, dataset.backend, dataset.description) == (2.5, "fast", "")


def test_a_missing_file_and_bad_yaml_name_the_file(tmp_path):
    with pytest.raises(DatasetError, match="cannot read"):
        load_dataset(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**SMALL, "loads": "heavy"}))
    with pytest.raises(DatasetError, match=r"bad\.yaml: loads: expected a non-empty list"):
        load_dataset(bad)


def test_cases_are_the_product_in_grid_order_with_their_labels():
    two_kinds = {
        "name": "nut_spall",
        "set": {"spall_surface": [0, 0], "spall_length": [1e-3, 2e-3], "spall_section": [0, 1]},
        "severity_key": "spall_depth",
        "severities": [1e-6, 3e-6],
    }
    data = {
        **SMALL,
        "model": {"integrator": {"dt": 1e-5}, "imperfections": {"ball_diameter_sigma": 1e-7}},
        "faults": [{"name": "healthy"}, two_kinds],
        "speeds": {"feed_mm_min": [9600, 19200]},
        "loads": [0.0, 1000.0],
        "seeds": [1, 2],
    }
    ds = dataset_from_mapping(data)
    grid = [("healthy", 0.0), ("nut_spall", 1e-6), ("nut_spall", 3e-6)]
    expected = [
        (f, s, v, load, seed)
        for (f, s), v, load, seed in itertools.product(grid, (0.16, 0.32), (0.0, 1000.0), (1, 2))
    ]
    got = [
        (c.fault, c.severity, round(c.speed.feed_velocity, 12), c.load, c.seed) for c in ds.cases
    ]
    assert got == expected
    assert ds.cases[0].case == "0000_healthy_0_9600mm_min_0N_seed1"
    assert ds.cases[-1].case == "0023_nut_spall_1_19200mm_min_1000N_seed2"
    assert len({c.case for c in ds.cases}) == 24
    assert {c.label for c in ds.cases if c.fault == "healthy"} == {"ball_diameter_scatter"}
    assert {c.label for c in ds.cases if c.fault != "healthy"} == {
        "ball_diameter_scatter+nut_spall"
    }
    last = ds.cases[-1]
    assert last.rpm == pytest.approx(1200.0)
    imp = last.params.imperfections
    # the severity fills every entry of the list key: both spalls of the kind at 3 µm
    assert (imp.spall_depth, imp.spall_section, imp.seed) == ((3e-6, 3e-6), (0, 1), 2)
    assert ds.cases[0].params.imperfections.spall_depth is None
    tasks = dataset_tasks(ds)
    assert [t.case for t in tasks] == [c.case for c in ds.cases]
    assert (tasks[0].duration, tasks[0].backend, tasks[0].position) == (0.2, "fast", 0.5)


def test_the_example_dataset_loads():
    ds = load_dataset(ROOT / "config" / "dataset_example.yaml")
    assert len(ds.cases) == 20
    assert {c.fault for c in ds.cases} == {"healthy", "nut_spall", "screw_spall", "ball_spall"}
    assert {c.label for c in ds.cases} == {"perfect", "nut_spall", "screw_spall", "ball_spall"}


def _manifest(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_a_nut_spall_stands_out_and_a_rerun_computes_nothing(tmp_path):
    """The nut spall's envelope line at the nut-passage frequency f_bp is far above the healthy
    screw's (there, the ball passage alone modulates the contact stiffness): measured 2.5e-2
    against 5e-5 m/s²; its RMS is higher too. The run files hold what numpy needs."""
    ds = dataset_from_mapping(SMALL)
    first = run_dataset(ds, tmp_path, workers=1)
    assert (first.stats.computed, first.stats.cached) == (2, 0)
    files = write_dataset(tmp_path, ds, first.results)
    rows = _manifest(tmp_path / "manifest.csv")
    assert list(rows[0]) == list(COLUMNS)
    healthy, spall = rows
    assert (healthy["fault"], spall["fault"], spall["label"]) == (
        "healthy",
        "nut_spall",
        "nut_spall",
    )
    assert float(healthy["nut_passage_hz"]) == pytest.approx(81.50, rel=1e-3)
    env = {r["fault"]: float(r["envelope_nut_passage_m_s2"]) for r in rows}
    assert env["nut_spall"] > 100 * env["healthy"], env
    assert float(spall["rms_m_s2"]) > 10 * float(healthy["rms_m_s2"])
    with np.load(tmp_path / spall["file"], allow_pickle=False) as run:
        assert run["acceleration"].shape == (2000, 3)
        assert (str(run["fault"]), float(run["severity"]), float(run["sample_rate_hz"])) == (
            "nut_spall",
            1e-6,
            1e4,
        )
        np.testing.assert_allclose(np.diff(run["t"]), 1e-4, rtol=1e-9)
    assert len(files) == 3
    again = run_dataset(ds, tmp_path, workers=1)
    assert (again.stats.computed, again.stats.cached) == (0, 2)
    before = (tmp_path / "manifest.csv").read_bytes()
    write_dataset(tmp_path, ds, again.results)  # the same machine's cache: the same bytes
    assert (tmp_path / "manifest.csv").read_bytes() == before


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.cli.dataset", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_cli_check_lists_the_cases_and_reports_a_bad_file(tmp_path):
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(GRID))
    done = _cli("check", str(path))
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == "grid: 8 cases, 0.2 s each at 10000 Hz"
    assert "  0007_nut_spall_0_1200rpm_1000N_seed0: nut_spall" in done.stdout
    path.write_text(yaml.safe_dump({**GRID, "faults": [NUT_SPALL]}))
    bad = _cli("check", str(path))
    assert bad.returncode == 2 and "grid.yaml: faults: no {name: healthy}" in bad.stderr
    assert "Traceback" not in bad.stderr


@pytest.mark.slow
def test_interrupted_dataset_resumes_where_it_stopped(tmp_path):
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump({**GRID, "duration": 0.5}))
    out = tmp_path / "out"
    cache = out / "cache"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ballscrew_ros.cli.dataset",
            "run",
            str(path),
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    while proc.poll() is None and not list(cache.glob("*.npz")):
        time.sleep(0.05)  # waits for an event, asserts nothing about time
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err
    assert "run again to resume" in err and "Traceback" not in err
    assert not list(cache.glob(".*.tmp")), "an interrupted write left its temporary file"
    assert not (out / "manifest.csv").exists()
    done = len(list(cache.glob("*.npz")))
    assert 1 <= done < 8
    again = _cli("run", str(path), "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert f"8 runs ({8 - done} computed, {done} cached)" in again.stdout
    assert len(_manifest(out / "manifest.csv")) == 8


def _assert_same_manifest(a: Path, b: Path) -> None:
    """Texts equal, numbers to 1e-9 relative."""
    rows_a, rows_b = _manifest(a), _manifest(b)
    assert len(rows_a) == len(rows_b) == 8
    for ra, rb in zip(rows_a, rows_b, strict=True):
        for key in COLUMNS:
            try:
                x, y = float(ra[key]), float(rb[key])
            except ValueError:
                assert ra[key] == rb[key], key
                continue
            assert x == pytest.approx(y, rel=1e-9, abs=0.0), (ra["case"], key)


@pytest.mark.slow
def test_dask_local_cluster_makes_the_same_manifest_and_survives_a_killed_worker(tmp_path):
    """Two Dask workers write the 1-worker manifest; one of them killed (SIGKILL) after the
    first result: Dask reschedules its run (the nanny restarts the dead worker) and the same
    run completes, every case computed once."""
    distributed = pytest.importorskip("distributed")
    ds = dataset_from_mapping(GRID)
    local = run_dataset(ds, tmp_path / "local", workers=1)
    write_dataset(tmp_path / "local", ds, local.results)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = run_dataset(ds, tmp_path / "dask", dask_address=cluster.scheduler_address)
        write_dataset(tmp_path / "dask", ds, remote.results)
        assert remote.stats.computed == 8
        _assert_same_manifest(
            tmp_path / "local" / "manifest.csv", tmp_path / "dask" / "manifest.csv"
        )

        out = tmp_path / "killed"
        runs: list = []  # the run, or what it raised

        def run() -> None:
            try:
                runs.append(run_dataset(ds, out, dask_address=cluster.scheduler_address))
            except Exception as exc:  # raised again below, in the test's thread
                runs.append(exc)

        worker = threading.Thread(target=run)
        worker.start()
        while worker.is_alive() and not list((out / "cache").glob("*.npz")):
            time.sleep(0.02)
        with distributed.Client(cluster.scheduler_address) as client:
            victim = sorted(client.scheduler_info()["workers"])[0]
            pid = client.run(os.getpid, workers=[victim])[victim]
        done_at_kill = len(list((out / "cache").glob("*.npz")))
        os.kill(pid, signal.SIGKILL)
        worker.join(timeout=600)
        assert done_at_kill < 8, "the run had finished before the kill"
        (run,) = runs
        if isinstance(run, Exception):
            raise run
        assert (run.stats.computed, run.stats.failed) == (8, [])
        write_dataset(out, ds, run.results)
    _assert_same_manifest(tmp_path / "local" / "manifest.csv", out / "manifest.csv")


@pytest.mark.slow
def test_the_dataset_benchmark_reports_runs_per_minute():
    done = subprocess.run(
        [sys.executable, "-m", "ballscrew_ros.bench", "dataset", "--quick"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    assert (result["bench"], result["runs"]) == ("dataset", 8)
    assert result["runs_per_min_1_worker"] > 0 and result["runs_per_min_2_workers"] > 0
    assert "8 runs of 0.5 s at 10000 Hz" in done.stdout
