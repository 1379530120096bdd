# SPDX-License-Identifier: Apache-2.0
"""Every record format the comparison reads, written here and read back; bad input is refused
with a message that names what is wrong."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.io.wavfile
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ballscrew_ros.analysis.loaders import G0, LoadError, load_frf, load_signal

MFPT = (
    Path(__file__).resolve().parents[2]
    / ".."
    / "shared"
    / "data"
    / "mfpt-inner-race"
    / "InnerRaceFault_vload_1.mat"
)
RATE = 2000.0


def tone(n: int = 2000, rate: float = RATE, hz: float = 50.0) -> np.ndarray:
    return np.sin(2 * np.pi * hz * np.arange(n) / rate)


def write_csv(path: Path, header: str, rows: np.ndarray, delimiter: str = ",") -> Path:
    np.savetxt(path, rows, delimiter=delimiter, header=header, comments="", fmt="%.12g")
    return path


# -- tables -----------------------------------------------------------------------------------


def test_csv_time_column_in_g_by_name_and_index(tmp_path: Path) -> None:
    x = tone()
    t = 5.0 + np.arange(x.size) / RATE
    path = write_csv(tmp_path / "log.csv", "time,other,acc", np.column_stack([t, 0 * x, x]))
    sig = load_signal(path, "acc", units="g")
    assert sig.rate == pytest.approx(RATE, rel=1e-9)
    assert sig.start_time == pytest.approx(5.0)
    np.testing.assert_allclose(sig.values, x * G0, atol=1e-9)
    assert sig.source_units == "g" and sig.name == "acc"
    by_index = load_signal(path, "2", units="g")
    np.testing.assert_allclose(by_index.values, sig.values)


def test_tsv_without_header_needs_a_rate(tmp_path: Path) -> None:
    x = tone()
    path = write_csv(tmp_path / "log.tsv", "", x[:, None], delimiter="\t")
    path.write_text(path.read_text().lstrip("\n"))
    with pytest.raises(LoadError, match="no time column"):
        load_signal(path, "0")
    sig = load_signal(path, "0", rate=RATE)
    assert sig.rate == RATE
    np.testing.assert_allclose(sig.values, x, atol=1e-9)


def test_jittered_time_stamps_are_regridded(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    t = np.arange(4000) / RATE + rng.uniform(-0.1, 0.1, 4000) / RATE
    x = np.sin(2 * np.pi * 20 * t)
    path = write_csv(tmp_path / "jitter.csv", "t,a", np.column_stack([t, x]))
    sig = load_signal(path, "a")
    assert sig.rate == pytest.approx(RATE, rel=1e-3)
    np.testing.assert_allclose(sig.values, np.sin(2 * np.pi * 20 * sig.times), atol=2e-3)


def test_a_gap_is_bridged_but_a_wild_time_stamp_is_refused(tmp_path: Path) -> None:
    t = np.arange(2000) / RATE
    t[1000:] += 0.1  # 200 missing samples: bridged on the uniform grid
    path = write_csv(tmp_path / "gap.csv", "t,a", np.column_stack([t, tone()]))
    sig = load_signal(path, "a")
    assert sig.values.size == 2200 and sig.rate == pytest.approx(RATE, rel=1e-3)
    # one stamp 1e9 s on asked for a grid of 2e12 samples (a MemoryError traceback)
    t[-1] = 1e9
    path = write_csv(tmp_path / "wild.csv", "t,a", np.column_stack([t, tone()]))
    with pytest.raises(
        LoadError, match=r"wild.csv: the time column jumps by 1e\+09 s after sample 1998"
    ):
        load_signal(path, "a")


def test_a_column_name_given_twice_is_refused(tmp_path: Path) -> None:
    # the second 'acc' replaced the first without a word: --channel acc read the other column
    x = tone()
    rows = np.column_stack([np.arange(x.size) / RATE, x, 1e3 * x])
    path = write_csv(tmp_path / "twice.csv", "time,acc,acc", rows)
    with pytest.raises(
        LoadError, match=r"twice.csv: the header names two columns 'acc' \(columns 1 and 2"
    ):
        load_signal(path, "acc")


@pytest.mark.parametrize(
    "content",
    [
        "# logged by a DAQ\ntime;acc\n0;1.5\n\n# a comment line\n0.001;-2\n0.002;3e-1\n",
        'time,acc\n"0","1.5"\n0.001 , -2\n"0.002",3e-1\n',
        "time\tacc\n0\t1.5\n0.001\t-2\n0.002\t3e-1\n",
    ],
)
def test_table_dialects_read_alike(tmp_path: Path, content: str) -> None:
    """Comment and blank lines, ';' or tab delimiters, quoted cells, spaces around a number."""
    path = tmp_path / "dialect.csv"
    path.write_text(content)
    sig = load_signal(path, "acc")
    np.testing.assert_array_equal(sig.values, [1.5, -2.0, 0.3])
    assert sig.rate == pytest.approx(1000.0)


@pytest.mark.parametrize("header", ["time,acc\n", ""])
def test_a_byte_order_mark_is_not_part_of_the_first_cell(tmp_path: Path, header: str) -> None:
    """A spreadsheet's "CSV UTF-8" export starts with a BOM: the time column went unfound (its
    name was '\\ufefftime'), a headerless file's first row was taken for a header."""
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbf" + f"{header}0,1.5\n0.001,-2\n0.002,0.25\n".encode())
    sig = load_signal(path, "acc" if header else "1", time_column=None if header else "0")
    np.testing.assert_array_equal(sig.values, [1.5, -2.0, 0.25])
    assert sig.rate == pytest.approx(1000.0)


def test_a_value_beyond_float_after_the_unit_conversion_is_refused(tmp_path: Path) -> None:
    """1e308 g is finite, 1e308 g in m/s² is not: it passed, and the report's RMS was NaN."""
    path = tmp_path / "spike.csv"
    path.write_text("t,a\n0,1\n0.001,1e308\n0.002,1\n")
    with pytest.raises(LoadError, match="'a' in m/s2 from g: 1 sample.*infinite.*sample 1"):
        load_signal(path, "a", units="g")


@pytest.mark.parametrize("spike, units", [("1e300", "m/s2"), ("2e11", "g"), ("-1.1e12", "m/s2")])
def test_a_sample_no_sensor_reads_is_refused(tmp_path: Path, spike: str, units: str) -> None:
    """A 1e300 m/s² spike loaded, and the report's RMS overflowed to inf (null in the JSON,
    exit 0); beyond ±1e12 m/s² (1e11 g) the record is refused naming the sample."""
    path = tmp_path / "spike.csv"
    path.write_text(f"t,a\n0,1\n0.001,{spike}\n0.002,1\n")
    with pytest.raises(LoadError, match=r"'a' in m/s2 from .*: 1 sample\(s\) beyond ±1e\+12 "):
        load_signal(path, "a", units=units)
    path.write_text("t,a\n0,1\n0.001,9.9e11\n0.002,1\n")  # within: loaded
    assert load_signal(path, "a").values[1] == pytest.approx(9.9e11)


def test_headerless_single_column_and_single_row(tmp_path: Path) -> None:
    (tmp_path / "one.csv").write_text("0.5\n0.25\n")
    assert load_signal(tmp_path / "one.csv", rate=RATE).values.tolist() == [0.5, 0.25]
    (tmp_path / "row.csv").write_text("t,a,b\n0,1,2\n")
    assert load_signal(tmp_path / "row.csv", "b", rate=RATE).values.tolist() == [2.0]


@pytest.mark.parametrize(
    "content, channel, message",
    [
        ("", "a", "empty file"),
        ("t,a\n", "a", "no data rows"),
        ("t,a\n0,1\n0.001,2\n", "b", "no channel 'b'.*available: t, a"),
        ("t,a\n0,1\n0.001,nan\n0.002,1\n", "a", "NaN or infinite.*sample 1"),
        ("t,a\n0,1\n0.001,x\n", "a", "data row 2, column 'a': 'x' is not a number"),
        ("t,a\n0,1\n0,2\n", "a", "not strictly increasing"),
        ("t,a\n0,1\n0.001\n", "a", "data row 2 has 1 fields"),
    ],
)
def test_bad_tables_are_refused(tmp_path: Path, content: str, channel: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(LoadError, match=message):
        load_signal(path, channel)


def test_unknown_units_and_missing_file(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "ok.csv", "t,a", np.column_stack([np.arange(3) / RATE, [1, 2, 3]]))
    with pytest.raises(LoadError, match="unknown units 'mg'"):
        load_signal(path, "a", units="mg")
    with pytest.raises(LoadError, match="no such file"):
        load_signal(tmp_path / "nope.csv")
    with pytest.raises(LoadError, match="unknown record format '.xls'"):
        (tmp_path / "log.xls").write_text("x")
        load_signal(tmp_path / "log.xls")


def test_frf_table(tmp_path: Path) -> None:
    f = np.linspace(0, 100, 101)
    path = write_csv(
        tmp_path / "frf.csv",
        "frequency,real,imag",
        np.column_stack([f, 3 * np.ones_like(f), 4 * np.ones_like(f)]),
    )
    ff, mag = load_frf(path)
    np.testing.assert_allclose(ff, f)
    np.testing.assert_allclose(mag, 5.0)
    write_csv(tmp_path / "bad.csv", "frequency,phase", np.column_stack([f, f]))
    with pytest.raises(LoadError, match="magnitude"):
        load_frf(tmp_path / "bad.csv")


# -- MATLAB, WAV ------------------------------------------------------------------------------


def test_mat_struct_field_with_rate_field(tmp_path: Path) -> None:
    x = tone()
    path = tmp_path / "rec.mat"
    scipy.io.savemat(path, {"rec": {"accel": x[:, None], "fs": RATE}, "other": np.arange(3.0)})
    sig = load_signal(path, "rec.accel", rate_field="rec.fs", units="g")
    assert sig.rate == RATE
    np.testing.assert_allclose(sig.values, x * G0)
    with pytest.raises(LoadError, match="has no field 'acc'.*fields: accel, fs"):
        load_signal(path, "rec.acc", rate_field="rec.fs")
    with pytest.raises(LoadError, match="no sample rate"):
        load_signal(path, "rec.accel")
    with pytest.raises(LoadError, match="no variable 'nope'"):
        load_signal(path, "nope", rate=RATE)


def test_mat_variable_with_rate_flag_and_nan(tmp_path: Path) -> None:
    x = tone()
    path = tmp_path / "v.mat"
    scipy.io.savemat(path, {"acc": x})
    sig = load_signal(path, "acc", rate=RATE)
    np.testing.assert_allclose(sig.values, x)
    x[10] = np.nan
    scipy.io.savemat(path, {"acc": x})
    with pytest.raises(LoadError, match="NaN or infinite.*sample 10"):
        load_signal(path, "acc", rate=RATE)


def test_wav_int16_and_float(tmp_path: Path) -> None:
    x = 0.5 * tone()
    stereo = np.column_stack([x, -x])
    path = tmp_path / "a.wav"
    scipy.io.wavfile.write(path, int(RATE), (stereo * 32768).astype(np.int16))
    sig = load_signal(path, "1", units="g")
    assert sig.rate == RATE
    np.testing.assert_allclose(sig.values, -x * G0, atol=2 * G0 / 32768)
    scipy.io.wavfile.write(tmp_path / "f.wav", int(RATE), x.astype(np.float32))
    np.testing.assert_allclose(load_signal(tmp_path / "f.wav").values, x, atol=1e-6)


# -- bags -------------------------------------------------------------------------------------


def _imu(store, t: float, z: float):
    imu = store.types["sensor_msgs/msg/Imu"]
    header = store.types["std_msgs/msg/Header"]
    stamp = store.types["builtin_interfaces/msg/Time"]
    vec = store.types["geometry_msgs/msg/Vector3"]
    quat = store.types["geometry_msgs/msg/Quaternion"]
    cov = np.zeros(9)
    return imu(
        header=header(
            stamp=stamp(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id="worktable"
        ),
        orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=cov,
        angular_velocity=vec(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=cov,
        linear_acceleration=vec(x=0.0, y=1.0, z=z),
        linear_acceleration_covariance=cov,
    )


def _accel(store, t: float, z: float):
    acc = store.types["geometry_msgs/msg/AccelStamped"]
    header = store.types["std_msgs/msg/Header"]
    stamp = store.types["builtin_interfaces/msg/Time"]
    vec = store.types["geometry_msgs/msg/Vector3"]
    return acc(
        header=header(
            stamp=stamp(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id="worktable"
        ),
        accel=store.types["geometry_msgs/msg/Accel"](
            linear=vec(x=0.0, y=0.0, z=z), angular=vec(x=0.0, y=0.0, z=0.0)
        ),
    )


def write_rosbags_bag(path: Path, x: np.ndarray, rate: float) -> Path:
    """A bag written by rosbags (independent of the project's writer): an Imu and an
    AccelStamped topic, MCAP storage."""
    store = get_typestore(Stores.ROS2_KILTED)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_imu = w.add_connection("/rig/imu", "sensor_msgs/msg/Imu", typestore=store)
        c_acc = w.add_connection("/rig/accel", "geometry_msgs/msg/AccelStamped", typestore=store)
        for i, z in enumerate(x):
            t = 100.0 + i / rate
            ns = int(round(t * 1e9))
            w.write(c_imu, ns, store.serialize_cdr(_imu(store, t, z), "sensor_msgs/msg/Imu"))
            w.write(
                c_acc,
                ns,
                store.serialize_cdr(_accel(store, t, 2 * z), "geometry_msgs/msg/AccelStamped"),
            )
    return path


def test_bag_topics_by_name_and_the_mcap_file(tmp_path: Path) -> None:
    x = tone(400)
    bag = write_rosbags_bag(tmp_path / "bag", x, RATE)
    imu = load_signal(bag, "/rig/imu")
    assert imu.rate == pytest.approx(RATE, rel=1e-6)
    assert imu.start_time == pytest.approx(100.0)
    np.testing.assert_allclose(imu.values, x, atol=1e-12)
    acc = load_signal(bag, "rig/accel", units="g")
    np.testing.assert_allclose(acc.values, 2 * x * G0, atol=1e-12)
    np.testing.assert_allclose(load_signal(bag, "/rig/imu", axis="y").values, 1.0)
    mcap = next(bag.glob("*.mcap"))
    np.testing.assert_allclose(load_signal(mcap, "/rig/imu").values, x, atol=1e-12)
    with pytest.raises(LoadError, match="name the topic.*/rig/accel, /rig/imu"):
        load_signal(bag)
    with pytest.raises(
        LoadError, match=r"bag: no topic ./rig/none. \(topics: /rig/accel \(geometry_msgs"
    ):
        load_signal(bag, "/rig/none")


def test_a_bag_stamped_in_ros_time_keeps_a_fast_record_exact(tmp_path: Path) -> None:
    """A 25.6 kHz accelerometer stamped on the ns grid at today's ROS time (1.8e9 s): the
    samples come back as written and the rate within 1e-8. Before, the stamps were read as
    float seconds since 1970, 0.24 µs apart: the 39 µs steps looked jittered, the samples were
    interpolated onto a grid (errors of 1 %, the 8 kHz tone's RMS 0.3 % low), and the rate
    of a regular record was its median step's (1.3e-5 off with steps of 39062 and 39063 ns)."""
    store = get_typestore(Stores.ROS2_KILTED)
    fast, n, start_ns = 25600.0, 4096, 1_798_200_235_955_968_991
    x = tone(n, fast, 8000.0)
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/rig/accel", "geometry_msgs/msg/AccelStamped", typestore=store)
        for i, z in enumerate(x):
            ns = start_ns + round(i * 1e9 / fast)
            msg = _accel(store, 0.0, z)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            w.write(c, ns, store.serialize_cdr(msg, "geometry_msgs/msg/AccelStamped"))
    sig = load_signal(tmp_path / "bag", "/rig/accel")
    assert sig.rate == pytest.approx(fast, rel=1e-8)  # the last stamp rounded to the ns
    np.testing.assert_allclose(sig.values, x, atol=1e-12)
    assert sig.start_time == pytest.approx(start_ns * 1e-9, abs=1e-6)


def test_bag_of_the_project_writer_default_topic(tmp_path: Path) -> None:
    from ballscrew_ros.bag.writer import BagWriter

    store = get_typestore(Stores.ROS2_KILTED)
    x = tone(300)
    with BagWriter(tmp_path / "rec") as bag:
        bag.add_topic("/worktable/imu", "sensor_msgs/msg/Imu")
        for i, z in enumerate(x):
            t = 1.0 + i / RATE
            bag.write(
                "/worktable/imu",
                store.serialize_cdr(_imu(store, t, z), "sensor_msgs/msg/Imu"),
                int(round(t * 1e9)),
            )
    sig = load_signal(tmp_path / "rec")
    assert sig.name == "/worktable/imu:z"
    np.testing.assert_allclose(sig.values, x, atol=1e-12)


def test_bag_with_a_message_cut_short_is_a_load_error(tmp_path: Path) -> None:
    """A payload that does not hold its message is named, not a rosbags traceback."""
    from ballscrew_ros.bag.writer import BagWriter

    store = get_typestore(Stores.ROS2_KILTED)
    with BagWriter(tmp_path / "rec") as bag:
        bag.add_topic("/worktable/imu", "sensor_msgs/msg/Imu")
        data = store.serialize_cdr(_imu(store, 1.0, 0.5), "sensor_msgs/msg/Imu")
        bag.write("/worktable/imu", bytes(data[:40]), 1_000_000_000)
    with pytest.raises(
        LoadError,
        match=r"rec: not a readable bag \(sensor_msgs/msg/Imu: the "
        r"message cannot be decoded: ",
    ):
        load_signal(tmp_path / "rec")


# -- simulator output -------------------------------------------------------------------------


def test_simulator_folder_csv_and_npz(tmp_path: Path) -> None:
    n = 500
    t = (np.arange(n) + 1) * 1e-3
    cols = {
        "t": t,
        "feed_velocity": np.full(n, 0.1),
        "feed_acceleration": np.full(n, 0.5),
        "z_w": np.zeros(n),
        "a_z_w": tone(n, 1000.0),
    }
    for kind in ("csv", "npz"):
        folder = tmp_path / kind
        folder.mkdir()
        if kind == "npz":
            np.savez(folder / "timeseries.npz", **cols)
        else:
            write_csv(
                folder / "timeseries.csv", ",".join(cols), np.column_stack(list(cols.values()))
            )
        sig = load_signal(folder)
        assert sig.rate == pytest.approx(1000.0, rel=1e-9)
        assert sig.feed_velocity == pytest.approx(0.1)
        # an accelerometer on the worktable reads the feed acceleration plus the dynamic part
        np.testing.assert_allclose(sig.values, cols["a_z_w"] + 0.5, atol=1e-9)
        np.testing.assert_allclose(load_signal(folder, "a_z_w").values, cols["a_z_w"], atol=1e-9)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(LoadError, match="neither a rosbag2 bag nor simulator output"):
        load_signal(empty)


@pytest.mark.skipif(
    not MFPT.exists(), reason="the MFPT record (../shared next to the repo) is not on this machine"
)
def test_mfpt_record() -> None:
    sig = load_signal(MFPT, "bearing.gs", rate_field="bearing.sr", units="g")
    assert sig.rate == 48828.0
    assert sig.values.size == 146484
    assert 5 < np.std(sig.values) < 50  # m/s²: a few g of vibration


@pytest.mark.parametrize(
    "name, message",
    [
        ("x.mat", "not a readable MATLAB file"),
        ("x.wav", "not a readable WAV file"),
        ("x.mcap", "not a readable bag"),
    ],
)
def test_corrupt_files(tmp_path: Path, name: str, message: str) -> None:
    (tmp_path / name).write_bytes(b"not really a record\n")
    with pytest.raises(LoadError, match=message):
        load_signal(tmp_path / name, "a", rate=RATE)


def test_bag_folder_without_metadata(tmp_path: Path) -> None:
    bag = write_rosbags_bag(tmp_path / "bag", tone(50), RATE)
    (bag / "metadata.yaml").unlink()
    with pytest.raises(LoadError, match="without metadata.yaml"):
        load_signal(bag, "/rig/imu")


def test_a_wav_of_sample_rate_0_is_refused_naming_it(tmp_path: Path) -> None:
    # it loaded, and the comparison failed with "target rate 0 Hz must be positive"
    path = tmp_path / "rate0.wav"
    scipy.io.wavfile.write(path, 0, (tone() * 16000).astype(np.int16))
    with pytest.raises(LoadError, match="rate0.wav: the WAV header gives a sample rate of 0 Hz"):
        load_signal(path)


def test_a_truncated_wav_is_read_with_a_warning_naming_the_file(tmp_path: Path) -> None:
    """A recording cut short: the samples that are there are used, and the warning names the
    file and how many (scipy's own warning names neither)."""
    x = np.sin(np.arange(400) * 0.1)
    whole = tmp_path / "whole.wav"
    scipy.io.wavfile.write(whole, int(RATE), (x * 16000).astype(np.int16))
    cut = tmp_path / "cut.wav"
    cut.write_bytes(whole.read_bytes()[: 44 + 2 * 300])  # the header and 300 of 400 samples
    with pytest.warns(
        UserWarning,
        match=r"cut\.wav: a truncated WAV file .*: using the 300 "
        r"samples it holds",
    ) as caught:
        sig = load_signal(cut)
    assert not [
        w for w in caught if "EOF prematurely" in str(w.message) and "cut.wav" not in str(w.message)
    ], "scipy's own warning still shows"
    np.testing.assert_allclose(sig.values, load_signal(whole).values[:300], atol=0.0)
