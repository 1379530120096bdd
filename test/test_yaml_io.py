# SPDX-License-Identifier: Apache-2.0
"""The one YAML loader (ballscrew_ros/yaml_io.py) and every place that reads YAML through it:
alias bombs, deep nesting and non-UTF-8 bytes are clear errors, fast, in parameter, scenario,
study and metadata.yaml files (issue 16, D4/D5)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ballscrew_ros import yaml_io
from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.metadata import read_metadata
from ballscrew_ros.params import ParameterError, load_params
from ballscrew_ros.study.spec import StudyError, load_study
from ballscrew_ros.yaml_io import MAX_DEPTH, YamlInputError, load_yaml


def alias_bomb(levels: int = 6, width: int = 10) -> str:
    """A flow sequence of a few hundred bytes that expands to width**levels scalars when walked
    or printed (each element an anchor over `width` aliases of the one before)."""
    items = ["&a0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        items.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "[" + ", ".join(items) + "]"


def deep(levels: int) -> str:
    return "a: " + "[" * levels + "]" * levels + "\n"


def test_plain_documents_and_anchors_without_aliases_load() -> None:
    assert load_yaml("a: 1\nb: [1, 2.5, x]\n", "t") == {"a": 1, "b": [1, 2.5, "x"]}
    assert load_yaml("a: &one 1\n", "t") == {"a": 1}
    assert load_yaml("", "t") is None
    assert load_yaml(deep(MAX_DEPTH - 1), "t") is not None


def test_the_c_loader_is_used_where_pyyaml_has_it() -> None:
    if not hasattr(yaml, "CSafeLoader"):
        pytest.skip("this PyYAML is built without libyaml")
    assert issubclass(yaml_io._Loader, yaml.CSafeLoader)


@pytest.mark.parametrize(
    "text, words",
    [
        ("a: " + alias_bomb() + "\n", ["line 1", "aliases (*a0)", "not accepted"]),
        (deep(100), ["line 1", "nested more than 64 levels"]),
        (deep(100_000), ["nest"]),  # libyaml's own limit (1000) may answer first
        ("a: [unclosed\n", ["not valid YAML at line"]),
        ("a: 1" + "0" * 5000 + "\n", ["cannot be converted"]),
        (b"a: \xff\xfe\n", ["not UTF-8", "0xff at offset 3"]),
    ],
)
def test_hostile_text_is_a_short_clear_error(text: str | bytes, words: list[str]) -> None:
    start = time.perf_counter()
    with pytest.raises(YamlInputError) as err:
        load_yaml(text, "f.yaml")
    message = str(err.value)
    assert message.startswith("f.yaml: ")
    for w in words:
        assert w in message
    assert len(message) < 400
    assert time.perf_counter() - start < 5.0  # generous: the bomb expanded takes minutes


def write(path: Path, text: str | bytes) -> Path:
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


@pytest.mark.parametrize(
    "text, words",
    [
        ("geometry:\n  pitch_radius: " + alias_bomb() + "\n", ["aliases"]),
        ("geometry:\n  pitch_radius: " + "[" * 950 + "]" * 950 + "\n", ["nested more than"]),
        (b"preload:\n  axial_preload: 2000 # \xe9\n", ["not UTF-8"]),
    ],
)
def test_parameter_files(tmp_path: Path, text: str | bytes, words: list[str]) -> None:
    path = write(tmp_path / "p.yaml", text)
    with pytest.raises(ParameterError) as err:
        load_params(path)
    assert str(path) in str(err.value) and all(w in str(err.value) for w in words)


@pytest.mark.parametrize(
    "text, words",
    [
        ("name: bomb\nkind: sweep\nload: " + alias_bomb() + "\n", ["aliases"]),
        ("name: deep\nkind: " + "[" * 950 + "]" * 950 + "\n", ["nested more than"]),
        (b"name: caf\xe9\nkind: sweep\n", ["not UTF-8"]),
    ],
)
def test_study_files(tmp_path: Path, text: str | bytes, words: list[str]) -> None:
    path = write(tmp_path / "s.yaml", text)
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert str(path) in str(err.value) and all(w in str(err.value) for w in words)


@pytest.mark.slow
def test_scenario_and_params_files_through_the_simulator_cli(tmp_path: Path) -> None:
    bomb = write(tmp_path / "bomb.yaml", "duration: " + alias_bomb() + "\n")
    nested = write(tmp_path / "deep.yaml", "duration: " + "[" * 950 + "]" * 950 + "\n")
    latin1 = write(tmp_path / "latin1.yaml", b"duration: 0.01 # \xe9t\xe9\n")
    for flag, path, word in (
        ("--scenario", bomb, "aliases"),
        ("--params", bomb, "aliases"),
        ("--scenario", nested, "nested more than"),
        ("--scenario", latin1, "not UTF-8"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "ballscrew_ros.sim", "run", flag, str(path)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 2, proc.stderr
        assert word in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    "text, words",
    [
        (
            "rosbag2_bagfile_information: " + alias_bomb() + "\n",
            ["aliases", "ballscrew-bag repair"],
        ),
        ("rosbag2_bagfile_information: " + "[" * 950 + "]" * 950 + "\n", ["nested more than"]),
        (b"rosbag2_bagfile_information:\n  version: 9 \xff\n", ["not UTF-8"]),
        ("rosbag2_bagfile_information:\n  version: 9\n", ["malformed", "KeyError"]),
    ],
)
def test_metadata_yaml(tmp_path: Path, text: str | bytes, words: list[str]) -> None:
    write(tmp_path / "metadata.yaml", text)
    with pytest.raises(BagError) as err:
        read_metadata(tmp_path)
    assert all(w in str(err.value) for w in words), err.value


def test_exponent_floats_without_a_dot_are_numbers():
    """YAML 1.1 (PyYAML's default) reads ``1e-5`` as a string; a study or scenario file's
    ``integrator.dt: 1e-5`` must be the number every reader means (and rcl reads), a quoted
    one stays a string."""
    doc = load_yaml('dt: 1e-5\nbig: 2E3\nneg: -3e+2\nquoted: "1e-5"\nword: e5\n', "t.yaml")
    assert doc == {"dt": 1e-5, "big": 2000.0, "neg": -300.0, "quoted": "1e-5", "word": "e5"}
    assert all(isinstance(doc[k], float) for k in ("dt", "big", "neg"))
