# SPDX-License-Identifier: Apache-2.0
"""Issue 23 item 15: property-based fuzzing (hypothesis) of the parsers a user's file reaches:
the G-code parser, the schema checks and the YAML loader, the CSV/MAT/WAV loaders and the bag
reader on mutated files. The property: the input is taken or refused with the package's own
error (a message), never another exception, and nothing hangs (pytest-timeout). Every test
has a fixed max_examples, derandomize=True and no example database, so CI runs the same
inputs every time, in a few seconds each; the inputs are small (a few kB), so memory is
bounded by construction."""

from __future__ import annotations

import io
import math
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.io.wavfile
from bag_support import TOPICS, sample_stream, serialized
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballscrew_ros.analysis.loaders import LoadError, load_signal
from ballscrew_ros.bag import BagError, BagWriter
from ballscrew_ros.bag.reader import read_messages
from ballscrew_ros.motion.gcode import ProgramError, parse
from ballscrew_ros.params import ParameterError, load_params
from ballscrew_ros.schema import Spec, check_choice, check_number, check_value, check_vector3
from ballscrew_ros.yaml_io import YamlInputError, load_yaml


def fuzz(examples: int):
    """The settings of every fuzz test: deterministic, a fixed number of examples."""
    return settings(
        max_examples=examples,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
    )


# -- G-code ------------------------------------------------------------------------------------

GCODE_WORDS = st.sampled_from(
    [
        "G0",
        "G1",
        "G4",
        "G20",
        "G21",
        "G90",
        "G91",
        "G5",
        "M0",
        "M2",
        "M30",
        "M3",
        "N10",
        "Z5",
        "Z-3.5",
        "Z1e3",
        "X1",
        "A2",
        "F100",
        "F0",
        "F-5",
        "P0.5",
        "P-1",
        "Q1",
        "(LOAD Z=5000)",
        "(LOAD Z=1e12 AZ=60 FREQ=200)",
        "(LOAD FREQ=-1)",
        "(LOAD Q=1)",
        "(comment",
        ")",
        "(a (b))",
        "; rest",
        "%",
        "Z",
        "G",
        ".5",
        "+",
        "Z.5",
        "Znan",
        "Zinf",
        "F1e400",
        "\t",
        " ",
        "\n",
    ]
)


@fuzz(400)
@given(st.lists(GCODE_WORDS, max_size=40).map(" ".join), st.floats(1.0, 1e6))
def test_gcode_parser_on_programs_of_its_own_words(text: str, max_force: float) -> None:
    try:
        program = parse(text, max_force=max_force)
    except ProgramError:
        return
    for block in program.blocks:
        assert math.isfinite(block.target) and math.isfinite(block.dwell)
        assert abs(block.load.force[2]) <= max_force


@fuzz(300)
@given(st.text(max_size=300), st.sampled_from(["Z", "X", "W", "z", "", "ZZ", "Q"]))
def test_gcode_parser_on_any_text(text: str, axis: str) -> None:
    try:
        parse(text, axis)
    except ProgramError:
        pass


# -- schema checks and YAML ----------------------------------------------------------------------

ANY_VALUE = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=10,
)
BOUNDS = st.one_of(st.none(), st.floats(-1e6, 1e6))


@fuzz(500)
@given(ANY_VALUE, BOUNDS, BOUNDS, st.booleans(), st.booleans())
def test_schema_number_checks(value, lo, hi, lo_open: bool, whole: bool) -> None:
    try:
        number = check_number(
            "field",
            value,
            lo,
            hi,
            lo_open=lo_open,
            whole=whole,
            parse_text=True,
            error=ParameterError,
        )
    except ParameterError as exc:
        assert str(exc).startswith("field")
        return
    assert math.isfinite(number)
    assert lo is None or number >= lo
    assert hi is None or number <= hi


@fuzz(300)
@given(ANY_VALUE, st.sampled_from([bool, int, float, str, list]), st.booleans())
def test_schema_value_vector_and_choice_checks(value, kind: type, optional: bool) -> None:
    spec = Spec(lo=-10.0, hi=10.0, choices=("a", "b") if kind is str else ())
    for check in (
        lambda: check_value("f", kind, spec, value, ParameterError, optional),
        lambda: check_vector3("f", value, spec, ParameterError),
        lambda: check_choice("f", value, ("a", "b"), ParameterError),
    ):
        try:
            check()
        except ParameterError:
            pass


YAML_PIECES = st.sampled_from(
    [
        "geometry:",
        "preload:",
        "  axial_preload: 2000",
        "  axial_preload: 1e400",
        "  lead: -1",
        "  table_mass: 1e-30",
        "  balls_per_section: 1",
        "  screw_length: 0.05",
        "ballscrew:",
        "  interference: 1e-5",
        "integrator: {dt: 1e-4}",
        "&a [1]",
        "*a",
        "[[[[",
        "- x",
        "? a",
        "  : b",
        "!!python/object:os.system",
        "'\\x00'",
        "key: value",
        "  unknown: 1",
        "\t",
        "",
    ]
)


@fuzz(300)
@given(st.lists(YAML_PIECES, max_size=12).map("\n".join))
def test_parameter_files_of_mutated_lines(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.yaml"
        path.write_text(text)
        try:
            load_params(path)
        except ParameterError:
            pass


@fuzz(300)
@given(st.binary(max_size=400) | st.text(max_size=400))
def test_yaml_loader_on_any_bytes(data) -> None:
    try:
        load_yaml(data, "fuzz")
    except YamlInputError:
        pass


# -- loaders and the bag reader on mutated files -----------------------------------------------


def _csv() -> bytes:
    t = np.arange(200) / 1000.0
    return (
        "time,accel\n"
        + "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t, np.sin(2 * np.pi * 50 * t)))
    ).encode()


def _mat() -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"acc": np.sin(np.arange(200) / 7.0), "fs": 1000.0})
    return buf.getvalue()


def _wav() -> bytes:
    buf = io.BytesIO()
    scipy.io.wavfile.write(buf, 8000, (np.sin(np.arange(400) / 3.0) * 2e4).astype(np.int16))
    return buf.getvalue()


@cache
def _bag() -> dict[str, bytes]:
    """The files of a small bag (metadata.yaml and the MCAP file), made once."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bag"
        with BagWriter(path, chunk_size=2048) as writer:
            for topic, msgtype in TOPICS.items():
                writer.add_topic(topic, msgtype)
            for topic, ns, msg in sample_stream(20):
                writer.write(topic, serialized(msg), ns)
        return {f.name: f.read_bytes() for f in path.iterdir()}


@st.composite
def mutated(draw, original: bytes) -> bytes:
    """``original`` with a few bytes overwritten, a stretch deleted or inserted, or cut off."""
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["set", "delete", "insert", "cut"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if kind == "set" and data:
            data[at] = draw(st.integers(0, 255))
        elif kind == "delete":
            del data[at : at + draw(st.integers(1, 64))]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        else:
            del data[at:]
    return bytes(data)


def _load_mutated(name: str, data: bytes, **kw) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        path.write_bytes(data)
        try:
            sig = load_signal(path, **kw)
        except LoadError:
            return
        assert sig.values.size > 0 and np.all(np.isfinite(sig.values)) and sig.rate > 0


@fuzz(150)
@given(mutated(_csv()))
def test_csv_loader_on_mutated_files(data: bytes) -> None:
    _load_mutated("log.csv", data, channel="accel")


@fuzz(150)
@given(mutated(_mat()))
def test_mat_loader_on_mutated_files(data: bytes) -> None:
    _load_mutated("log.mat", data, channel="acc", rate_field="fs")


@fuzz(150)
@given(mutated(_wav()))
def test_wav_loader_on_mutated_files(data: bytes) -> None:
    _load_mutated("log.wav", data)


@pytest.mark.slow  # 120 mutated bags (~6 s)
@fuzz(120)
@given(st.data())
def test_bag_reader_on_mutated_files(data) -> None:
    files = dict(_bag())
    name = data.draw(st.sampled_from(sorted(files)))
    files[name] = data.draw(mutated(files[name]))
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        bag.mkdir()
        for file, content in files.items():
            (bag / file).write_bytes(content)
        try:
            for message in read_messages(bag):
                assert message.topic in TOPICS
        except BagError:
            pass
        try:
            load_signal(bag, "/axis/imu")
        except LoadError:
            pass
