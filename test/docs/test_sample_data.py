# SPDX-License-Identifier: Apache-2.0
"""The shipped sample data (examples/data): at most 2 MiB, its true parameters those the
synthetic run is made with, the bag readable by an independent reader (rosbags' AnyReader), and
examples/make_sample_data.py makes the same files again (to stated tolerances: the model runs
on whatever BLAS and CPU the machine has)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from docs_support import ROOT
from rosbags.highlevel import AnyReader

from ballscrew_ros.analysis import synthetic_run

DATA = ROOT / "examples" / "data"
MAX_BYTES = 2 * 1024 * 1024
TOPICS = {"/worktable/imu": 9600, "/joint_states": 1201, "/table/wrench": 4801}
#: the value a tutorial reads from each topic's message
VALUE = {
    "/worktable/imu": lambda m: m.linear_acceleration.z,
    "/joint_states": lambda m: m.position[0],
    "/table/wrench": lambda m: m.wrench.force.z,
}


def test_sample_data_is_small() -> None:
    size = sum(p.stat().st_size for p in DATA.rglob("*") if p.is_file())
    assert 0 < size <= MAX_BYTES, f"examples/data holds {size} bytes"


def test_true_parameters_are_those_of_the_run() -> None:
    tree = yaml.safe_load((DATA / "true_params.yaml").read_text())
    flat = {f"{group}.{key}": value for group, keys in tree.items() for key, value in keys.items()}
    assert flat == synthetic_run.TRUE


def _values(bag: Path) -> dict[str, np.ndarray]:
    """Per topic, the values a tutorial reads, by an independent reader."""
    out: dict[str, list[float]] = {t: [] for t in TOPICS}
    with AnyReader([bag]) as reader:
        for c, _, raw in reader.messages(connections=reader.connections):
            if c.topic in out:
                out[c.topic].append(VALUE[c.topic](reader.deserialize(raw, c.msgtype)))
    return {t: np.array(v) for t, v in out.items()}


def test_sensor_bag_reads_with_rosbags() -> None:
    values = _values(DATA / "sensor_bag")
    for topic, count in TOPICS.items():
        assert values[topic].size == pytest.approx(count, abs=2), topic
    table = np.genfromtxt(DATA / "measured_run.csv", delimiter=",", names=True)
    assert table.dtype.names == ("time", "acc_g", "pos_mm", "force_n")
    # the CSV's accelerometer is the bag's, in g
    n = min(table.size, values["/worktable/imu"].size)
    np.testing.assert_allclose(
        table["acc_g"][:n] * 9.80665, values["/worktable/imu"][:n], rtol=1e-9, atol=1e-9
    )


@pytest.mark.slow
def test_make_sample_data_makes_the_shipped_files(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "make_sample_data.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "true_params.yaml").read_text() == (DATA / "true_params.yaml").read_text()
    for name, rtol, atol in (("measured_run.csv", 1e-6, 1e-6), ("load_deflection.csv", 0, 2e-4)):
        made, shipped = (
            np.genfromtxt(d / name, delimiter=",", names=True) for d in (tmp_path, DATA)
        )
        assert made.dtype.names == shipped.dtype.names and made.size == shipped.size
        for column in made.dtype.names:
            np.testing.assert_allclose(
                made[column], shipped[column], rtol=rtol, atol=atol, err_msg=f"{name}: {column}"
            )
    made, shipped = _values(tmp_path / "sensor_bag"), _values(DATA / "sensor_bag")
    for topic in TOPICS:
        np.testing.assert_allclose(made[topic], shipped[topic], rtol=1e-6, atol=1e-6)
