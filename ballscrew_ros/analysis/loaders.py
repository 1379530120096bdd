# SPDX-License-Identifier: Apache-2.0
"""Log input of analysis/, every format: CSV/TSV, NPZ, MATLAB .mat, WAV, rosbag2/MCAP, simulator
output (and read_text_table for tables with text cells, load_frf for frequency responses).

Every loader returns a :class:`Signal`: uniformly sampled values in SI units (m/s², or N for a
force channel) and the sample rate. Units are converted here, at the edge, and the source unit is
kept so reports can state it. A bag is read by :func:`bag_signal` only, on bag/reader (chunk
CRCs checked); what it takes from each message is a :class:`BagField`. Anything wrong with the
input is a :class:`LoadError` whose message names the file and what was wrong.
"""

from __future__ import annotations

import codecs
import contextlib
import csv
import io
import math
import warnings
import zipfile
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, NoReturn

import numpy as np

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.file_input import (
    MAX_LINE_BYTES,
    MAX_TABLE_BYTES,
    MAX_TEXT_BYTES,
    open_regular,
    read_text,
)

#: standard gravity [m/s²] (the factor from g)
G0 = 9.80665
#: source unit → factor to SI
UNIT_SCALE = {"g": G0, "m/s2": 1.0, "N": 1.0, "N m": 1.0, "A": 1.0}
#: names taken as the time column of a table, when no time column is named
TIME_NAMES = ("t", "time", "time_s", "timestamp", "seconds")
#: files of the offline simulator's output folder, in the order they are tried
SIM_FILES = ("timeseries.npz", "timeseries.csv")
#: acceleration channels of the simulator output that make up what a worktable sensor reads
SIM_ACCEL = ("a_z_w", "feed_acceleration")
#: the largest magnitude a sample may have, in SI after the unit conversion (1e11 g): no sensor
#: reads more, and beyond it the statistics' powers overflow (the fourth power of kurtosis at
#: 1e77, the PSD's square at 1e154: a 1e300 spike gave an RMS of inf, null in the JSON, exit 0)
MAX_SAMPLE = 1e12
#: jitter of the sample times (relative to the median step) above which they are re-gridded
UNIFORM_TOLERANCE = 1e-3
#: the most sample periods a record's time gaps may add on the uniform grid, per sample it
#: holds: a gap is bridged by a straight line, so beyond this the grid is more invention than
#: record (and a time column with one wild stamp, 1e6 s after 0.2 s at 10 kHz, asked for a
#: grid of 1e10 samples: a 75 GiB MemoryError traceback)
MAX_GAP_SLOTS_PER_SAMPLE = 1


class LoadError(BallscrewError, ValueError):
    """A record cannot be read: missing file, unknown format or channel, bad values."""


@dataclass(frozen=True)
class Signal:
    """A uniformly sampled channel in SI units."""

    values: np.ndarray  # samples [m/s²] (or [N] for a force)
    rate: float  # sample rate [Hz]
    name: str  # channel name as found in the source
    source: str  # file name (no directory)
    source_units: str  # unit in the file: g, m/s2 or N
    start_time: float = 0.0  # time of the first sample in the source's clock [s]
    feed_velocity: float | None = None  # mean worktable feed in the record, if it says [m/s]

    @property
    def duration(self) -> float:
        return self.values.size / self.rate

    @property
    def times(self) -> np.ndarray:
        return self.start_time + np.arange(self.values.size) / self.rate


def unit_scale(units: str) -> float:
    """The factor from ``units`` to SI; unknown units are a LoadError."""
    try:
        return UNIT_SCALE[units]
    except KeyError:
        raise LoadError(f"unknown units {units!r} (known: {', '.join(UNIT_SCALE)})") from None


def load_signal(
    path: str | Path,
    channel: str | None = None,
    *,
    rate: float | None = None,
    rate_field: str | None = None,
    units: str = "m/s2",
    time_column: str | None = None,
    axis: str = "z",
    bag_field: BagField | None = None,
) -> Signal:
    """Read one channel from any supported record; the format follows the file name.

    ``channel``: a column (name or 0-based index), a .mat variable or struct field
    (``bearing.gs``), a bag topic, or a WAV channel index. ``rate`` [Hz] or ``rate_field`` (a .mat
    field) give the sample rate where the file has no time column. ``axis``: x, y or z of a
    bag's acceleration vector; ``bag_field``: what else to take from a bag's messages (the
    acceleration by default).
    """
    path = Path(path)
    scale = unit_scale(units)
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise LoadError(f"--rate {rate!r}: the sample rate must be a positive number of Hz")
    if not path.exists():
        raise LoadError(f"{path}: no such file or folder")
    suffix = path.suffix.lower()
    if path.is_dir():
        if (path / "metadata.yaml").exists() or any(path.glob("*.mcap")):
            sig = bag_signal(path, channel, bag_field or accel_field(axis))
        elif any((path / name).exists() for name in SIM_FILES):
            sig = _load_sim_dir(path, channel)
        else:
            raise LoadError(
                f"{path}: a folder that is neither a rosbag2 bag nor simulator "
                f"output ({' or '.join(SIM_FILES)})"
            )
    elif suffix in (".csv", ".tsv", ".txt"):
        sig = _load_table(path, channel, rate, time_column)
    elif suffix == ".npz":
        sig = _load_npz(path, channel, rate, time_column)
    elif suffix == ".mat":
        sig = _load_mat(path, channel, rate, rate_field)
    elif suffix == ".wav":
        sig = _load_wav(path, channel)
    elif suffix in (".mcap", ".db3"):
        sig = bag_signal(path, channel, bag_field or accel_field(axis))
    else:
        raise LoadError(
            f"{path}: unknown record format {suffix!r} "
            "(csv, tsv, txt, npz, mat, wav, mcap, or a bag or simulator folder)"
        )
    where = f"{path.name}: channel {sig.name!r}"
    with np.errstate(over="ignore"):  # finite in g, beyond float in m/s²: refused below
        values = _finite(_finite(sig.values, where) * scale, f"{where} in m/s2 from {units}")
    beyond = np.flatnonzero(np.abs(values) > MAX_SAMPLE)
    if beyond.size:
        raise LoadError(
            f"{where} in m/s2 from {units}: {beyond.size} sample(s) beyond ±{MAX_SAMPLE:g} "
            f"(the first at sample {beyond[0]}: {values[beyond[0]]:g}), which no sensor reads: "
            "a corrupt record or the wrong units?"
        )
    return Signal(
        values=values,
        rate=sig.rate,
        name=sig.name,
        source=path.name,
        source_units=units,
        start_time=sig.start_time,
        feed_velocity=sig.feed_velocity,
    )


def _finite(values: np.ndarray, where: str) -> np.ndarray:
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 0:
        raise LoadError(f"{where}: no samples")
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise LoadError(
            f"{where}: {bad.size} sample(s) are NaN or infinite (the first at sample {bad[0]})"
        )
    return values


def uniform(times: np.ndarray, values: np.ndarray, where: str) -> tuple[float, np.ndarray]:
    """(rate, values on a uniform grid) from sample times; jittered times are interpolated."""
    times = _finite(times, f"{where}: time")
    if times.size < 2:
        raise LoadError(f"{where}: fewer than two samples")
    step = np.diff(times)
    if np.any(step <= 0):
        raise LoadError(
            f"{where}: the time column is not strictly increasing "
            f"(at sample {int(np.flatnonzero(step <= 0)[0]) + 1})"
        )
    dt = float(np.median(step))
    if np.max(np.abs(step - dt)) <= UNIFORM_TOLERANCE * dt:
        # the mean step, not the median: stamps on a ns grid step 39062 and 39063 ns at
        # 25.6 kHz, whose median is 1.3e-5 off the rate
        return (times.size - 1) / float(times[-1] - times[0]), values
    # each step is one sample period (or a whole number of them, a gap): count the periods
    # step by step with the median, then time them with the whole span (robust to jitter)
    with np.errstate(over="ignore"):  # a wild stamp's count may be inf: refused, not cast
        periods = np.maximum(1, np.round(step / dt))
    _refuse_wide_gaps(step, periods, dt, where)
    slots = int(np.sum(periods))
    dt = (times[-1] - times[0]) / slots
    grid = times[0] + dt * np.arange(slots + 1)
    return 1.0 / dt, np.interp(grid, times, values)


def _refuse_wide_gaps(step: np.ndarray, periods: np.ndarray, dt: float, where: str) -> None:
    """LoadError naming the widest step when the gaps add more sample periods to the grid than
    MAX_GAP_SLOTS_PER_SAMPLE per sample held (``periods``: each step's count of periods of
    ``dt``)."""
    held = periods.size + 1
    added = float(np.sum(periods)) - periods.size  # in floats: a wild stamp's may be inf
    if added <= MAX_GAP_SLOTS_PER_SAMPLE * held:
        return
    widest = int(np.argmax(periods))
    raise LoadError(
        f"{where}: the time column jumps by {step[widest]:.6g} s after sample {widest} "
        f"({periods[widest]:.6g} sample periods of {dt:.6g} s); its gaps would add {added:.6g} "
        f"interpolated samples to the {held} it holds: cut the record at the gap, or check the "
        "time column"
    )


def _pick(names: list[str], channel: str | None, where: str, default: str | None) -> int:
    """Index of a column given by name or 0-based index; ``default`` when none is given."""
    if channel is None:
        if default is None:
            raise LoadError(f"{where}: name the channel (--channel); available: {', '.join(names)}")
        channel = default
    if channel in names:
        return names.index(channel)
    if channel.lstrip("-").isdigit():
        index = int(channel)
        if 0 <= index < len(names):
            return index
    raise LoadError(f"{where}: no channel {channel!r} (available: {', '.join(names)})")


def _table_signal(
    columns: dict[str, np.ndarray],
    channel: str | None,
    rate: float | None,
    time_column: str | None,
    where: str,
    default: str | None = None,
) -> Signal:
    """A channel of named columns, timed by a time column or by ``rate``."""
    names = list(columns)
    if time_column is not None:
        t_name: str | None = names[_pick(names, time_column, where, None)]
    else:
        t_name = next((n for n in names if n.strip().lower() in TIME_NAMES), None)
    data_names = [n for n in names if n != t_name]
    if not data_names:
        raise LoadError(f"{where}: no data column besides the time column")
    if default is None and len(data_names) == 1:
        default = data_names[0]
    name = names[_pick(names, channel, where, default)]
    if name == t_name:
        raise LoadError(f"{where}: channel {name!r} is the time column")
    values = _finite(columns[name], f"{where}: column {name!r}")
    feed = columns.get("feed_velocity")
    feed_velocity = float(np.mean(feed)) if feed is not None and np.all(np.isfinite(feed)) else None
    if rate is not None:
        return Signal(values, rate, name, where, "", 0.0, feed_velocity)
    if t_name is None:
        raise LoadError(f"{where}: no time column ({', '.join(TIME_NAMES)}) and no --rate")
    times = columns[t_name]
    fs, values = uniform(times, values, where)
    return Signal(values, fs, name, where, "", float(times[0]), feed_velocity)


def _load_table(
    path: Path, channel: str | None, rate: float | None, time_column: str | None
) -> Signal:
    columns = read_table(path)
    return _table_signal(columns, channel, rate, time_column, path.name, _sim_default(columns))


def read_table(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV/TSV (header optional: columns then are named 0, 1, …); ``#`` lines are
    comments. The rows are read in a stream (memory follows the numbers, not the text); a
    file that is not a regular one or is over MAX_TABLE_BYTES is refused before it is read."""
    with open_regular(path, MAX_TABLE_BYTES, "table (CSV/TSV)", LoadError) as raw:
        try:
            return _read_table(raw, path)
        except UnicodeDecodeError as exc:
            raise LoadError(
                f"{path.name}: cannot read as text ({exc.reason} in the data rows: not UTF-8)"
            ) from None


def _read_table(raw: BinaryIO, path: Path) -> dict[str, np.ndarray]:
    if raw.read(len(codecs.BOM_UTF8)) != codecs.BOM_UTF8:  # a spreadsheet's "CSV UTF-8" has it
        raw.seek(0)
    first, offset = _first_row(raw, path.name)
    if first is None:
        raise LoadError(f"{path.name}: empty file")
    delimiter = table_delimiter(first, path)
    cells = next(csv.reader([first], delimiter=delimiter))
    width = len(cells)
    has_header = not all(_is_number(cell) for cell in cells)
    names = [c.strip() for c in cells] if has_header else [str(i) for i in range(width)]
    refuse_repeated_names(names, path.name)
    body = raw.tell() if has_header else offset
    with _text(raw, body) as text:
        data = _parse_rows(text, delimiter, width)
    if data is None:
        # numpy's reader takes no blank or comment lines: again without them, and if it still
        # refuses the rows, find what is wrong, row by row
        with _text(raw, body) as text:
            data = _parse_rows(content_lines(text), delimiter, width)
    if data is None:
        with _text(raw, body) as text:
            if next(content_lines(text), None) is None:
                raise LoadError(f"{path.name}: a header but no data rows")
        with _text(raw, body) as text:
            _refuse_rows(content_lines(text), delimiter, width, names, path.name)
    return {name: data[:, i] for i, name in enumerate(names)}


def refuse_repeated_names(names: list[str], where: str, error: type[Exception] = LoadError) -> None:
    """``error`` for a column name the header gives twice: the columns are taken by name, so
    one of the two would be lost without a word (and a channel named read from the other)."""
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise error(
                f"{where}: the header names two columns {name!r} (columns {seen[name]} and {i}, "
                "counted from 0): rename one"
            )
        seen[name] = i


@contextlib.contextmanager
def _text(raw: BinaryIO, start: int) -> Iterator[io.TextIOWrapper]:
    """``raw`` from byte ``start`` as UTF-8 text; ``raw`` stays open for the next pass."""
    raw.seek(start)
    text = io.TextIOWrapper(raw, encoding="utf-8", errors="strict")
    try:
        yield text
    finally:
        text.detach()


def table_delimiter(first: str, path: Path) -> str:
    """The delimiter of a table (read_table's and read_text_table's) from its first content
    row: a tab (or a .tsv name), else ``;`` where it outnumbers ``,``, else ``,``."""
    if path.suffix.lower() == ".tsv" or "\t" in first:
        return "\t"
    return ";" if first.count(";") > first.count(",") else ","


def read_text_table(path: Path, what: str, error: type[Exception]) -> list[list[str]]:
    """The rows of a small CSV/TSV whose cells are not all numbers (a header, a text column),
    each a list of cells, by read_table's comment and delimiter rules; a file over
    MAX_TEXT_BYTES, not text, or without a content row is ``error`` naming the file."""
    text = read_text(path, MAX_TEXT_BYTES, what, error)
    lines = list(content_lines(text.splitlines()))
    if not lines:
        raise error(f"{path.name}: empty file")
    return list(csv.reader(lines, delimiter=table_delimiter(lines[0], path)))


def content_lines(lines: Iterable[str]) -> Iterator[str]:
    """The lines of a table that are neither blank nor ``#`` comments."""
    return (ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#"))


def _first_row(raw: BinaryIO, where: str) -> tuple[str | None, int]:
    """(the first content line, its byte offset); (None, end) when there is none. A line
    longer than MAX_LINE_BYTES is refused (no header is that long)."""
    while True:
        offset = raw.tell()
        data = raw.readline(MAX_LINE_BYTES + 1)
        if not data:
            return None, offset
        if len(data) > MAX_LINE_BYTES:
            raise LoadError(
                f"{where}: a line of more than {MAX_LINE_BYTES} bytes before the "
                "first data row; not a table"
            )
        try:
            line = data.decode("utf-8").rstrip("\r\n")
        except UnicodeDecodeError as exc:
            raise LoadError(
                f"{where}: cannot read as text (not UTF-8 at byte {offset + exc.start})"
            ) from None
        if line.strip() and not line.lstrip().startswith("#"):
            return line, offset


def _parse_rows(lines: Iterable[str], delimiter: str, width: int) -> np.ndarray | None:
    """The data rows as a (rows, width) array by numpy's reader (C, several times faster than
    cell by cell, and in chunks: it never holds the text); None when it refuses them (a ragged
    row, a cell that is not a number, no rows)."""
    try:
        with warnings.catch_warnings():  # no rows: the caller says so, naming the file
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(
                lines, delimiter=delimiter, dtype=float, comments=None, quotechar='"', ndmin=2
            )
    except UnicodeDecodeError:
        raise
    except ValueError:
        return None
    return data if data.shape[1] == width and data.shape[0] else None


def _refuse_rows(
    body: Iterator[str], delimiter: str, width: int, names: list[str], where: str
) -> NoReturn:
    """Raise the LoadError naming the first bad row (and column) of a table numpy refused."""
    for r, row in enumerate(csv.reader(body, delimiter=delimiter)):
        if len(row) != width:
            raise LoadError(
                f"{where}: data row {r + 1} has {len(row)} fields, the first row {width}"
            )
        for c, cell in enumerate(row):
            _number(cell, where, r + 1, names[c])
    raise LoadError(f"{where}: the data rows cannot be read as numbers")


#: column names of a frequency-response table
FRF_FREQUENCY = ("f", "freq", "frequency", "hz", "frequency_hz")
FRF_MAGNITUDE = ("magnitude", "mag", "abs", "h")


def load_frf(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(f [Hz], |H|) from a table with a frequency column and either a magnitude column or
    ``real`` and ``imag`` columns."""
    path = Path(path)
    if not path.is_file():
        raise LoadError(f"{path}: no such file")
    columns = {k.strip().lower(): v for k, v in read_table(path).items()}
    f_name = next((n for n in FRF_FREQUENCY if n in columns), None)
    m_name = next((n for n in FRF_MAGNITUDE if n in columns), None)
    if f_name is None or (m_name is None and not {"real", "imag"} <= set(columns)):
        raise LoadError(
            f"{path.name}: an FRF table needs a frequency column "
            f"({', '.join(FRF_FREQUENCY)}) and a magnitude ({', '.join(FRF_MAGNITUDE)})"
            f" or real and imag columns; found {', '.join(columns)}"
        )
    f = _finite(columns[f_name], f"{path.name}: column {f_name!r}")
    mag = (
        _finite(columns[m_name], f"{path.name}: column {m_name!r}")
        if m_name
        else np.hypot(
            _finite(columns["real"], f"{path.name}: real"),
            _finite(columns["imag"], f"{path.name}: imag"),
        )
    )
    if np.any(np.diff(f) <= 0):
        raise LoadError(f"{path.name}: frequencies must increase strictly")
    if f.size > 1 and np.ptp(np.diff(f)) > UNIFORM_TOLERANCE * np.median(np.diff(f)) * 10:
        grid = np.linspace(f[0], f[-1], f.size)
        mag = np.interp(grid, f, mag)
        f = grid
    return f, mag


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _number(cell: str, where: str, row: int, column: str) -> float:
    try:
        return float(cell)
    except ValueError:
        raise LoadError(
            f"{where}: data row {row}, column {column!r}: {cell!r} is not a number"
        ) from None


def _sim_default(columns: dict[str, Any]) -> str | None:
    return SIM_ACCEL[0] if SIM_ACCEL[0] in columns else None


def _load_npz(
    path: Path, channel: str | None, rate: float | None, time_column: str | None
) -> Signal:
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an archive")
        with data:
            columns = {
                k: np.asarray(data[k], dtype=float)
                for k in data.files
                if np.asarray(data[k]).ndim == 1
            }
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        reason = "the file is empty" if path.stat().st_size == 0 else str(exc)[:200]
        raise LoadError(f"{path.name}: not a readable .npz archive ({reason})") from None
    if not columns:
        raise LoadError(f"{path.name}: no one-dimensional arrays")
    return _table_signal(columns, channel, rate, time_column, path.name, _sim_default(columns))


def _load_sim_dir(path: Path, channel: str | None) -> Signal:
    """The offline simulator's folder. By default the channel is what an accelerometer on the
    worktable reads along z: the dynamic part a_z_w plus the nominal feed acceleration."""
    file = next(path / name for name in SIM_FILES if (path / name).exists())
    loader = _load_npz if file.suffix == ".npz" else _load_table
    sig = loader(file, channel, None, None)
    if channel is None and sig.name == SIM_ACCEL[0]:
        feed = loader(file, SIM_ACCEL[1], None, None) if _has_column(file, SIM_ACCEL[1]) else None
        if feed is not None and feed.values.size == sig.values.size:
            sig = Signal(
                sig.values + feed.values,
                sig.rate,
                "+".join(SIM_ACCEL),
                sig.source,
                "",
                sig.start_time,
                sig.feed_velocity,
            )
    return sig


def _has_column(file: Path, name: str) -> bool:
    if file.suffix == ".npz":
        with np.load(file, allow_pickle=False) as data:
            return name in data.files
    with open_regular(file, MAX_TABLE_BYTES, "table (CSV/TSV)", LoadError) as raw:
        header, _ = _first_row(raw, file.name)
    return header is not None and name in [c.strip() for c in header.replace("\t", ",").split(",")]


def _mat_field(root: Any, dotted: str, where: str) -> Any:
    """``a.b.c`` inside a loadmat tree (squeezed, mat_struct objects)."""
    node = root
    done: list[str] = []
    for part in dotted.split("."):
        if isinstance(node, dict):
            if part not in node:
                known = [k for k in node if not k.startswith("__")]
                raise LoadError(f"{where}: no variable {part!r} (available: {', '.join(known)})")
            node = node[part]
        elif hasattr(node, "_fieldnames"):
            if part not in node._fieldnames:
                raise LoadError(
                    f"{where}: {'.'.join(done)} has no field {part!r} "
                    f"(fields: {', '.join(node._fieldnames)})"
                )
            node = getattr(node, part)
        else:
            raise LoadError(f"{where}: {'.'.join(done)} is not a struct, cannot take {part!r}")
        done.append(part)
    return node


def _load_mat(
    path: Path, channel: str | None, rate: float | None, rate_field: str | None
) -> Signal:
    import scipy.io

    try:
        data = scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)
    except NotImplementedError:
        raise LoadError(
            f"{path.name}: MATLAB v7.3 (HDF5) files are not supported; "
            "save with -v7 or export as CSV"
        ) from None
    except Exception as exc:  # noqa: BLE001 — scipy's reader raises assorted errors on junk
        raise LoadError(
            f"{path.name}: not a readable MATLAB file ({type(exc).__name__}: {exc})"
        ) from None
    variables = [k for k in data if not k.startswith("__")]
    if channel is None:
        arrays = [
            k
            for k in variables
            if np.asarray(data[k]).size > 1 and np.issubdtype(np.asarray(data[k]).dtype, np.number)
        ]
        if len(arrays) != 1:
            raise LoadError(
                f"{path.name}: name the variable or struct field (--channel); "
                f"variables: {', '.join(variables)}"
            )
        channel = arrays[0]
    values = np.asarray(_mat_field(data, channel, path.name))
    if not np.issubdtype(values.dtype, np.number):
        raise LoadError(f"{path.name}: {channel} is not a numeric array")
    if values.ndim > 1 and min(values.shape) > 1:
        raise LoadError(f"{path.name}: {channel} has shape {values.shape}, expected a vector")
    if rate_field is not None:
        field_rate = np.asarray(_mat_field(data, rate_field, path.name), dtype=float)
        if field_rate.size != 1 or not (np.isfinite(field_rate).all() and field_rate.item() > 0):
            raise LoadError(f"{path.name}: {rate_field} is not a positive scalar sample rate")
        rate = float(field_rate.item())
    if rate is None:
        raise LoadError(f"{path.name}: no sample rate: give --rate HZ or --rate-field NAME")
    return Signal(values.astype(float).ravel(), rate, channel, path.name, "")


def _load_wav(path: Path, channel: str | None) -> Signal:
    """WAV samples: integers scaled to ±1 at full scale, floats as stored; the physical unit is
    what --units says a full-scale value of 1 means."""
    import scipy.io.wavfile

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", scipy.io.wavfile.WavFileWarning)
            rate, data = scipy.io.wavfile.read(path)
    except Exception as exc:  # noqa: BLE001 — as for .mat: assorted errors on junk
        raise LoadError(
            f"{path.name}: not a readable WAV file ({type(exc).__name__}: {exc})"
        ) from None
    # a recording cut short (scipy reads what is there and warns without the file's name): the
    # samples read are good, so they are used, and the warning says which file and how many;
    # a chunk scipy does not know (LIST, cue) holds no samples and is passed over quietly
    cut = [str(w.message) for w in caught if "EOF prematurely" in str(w.message)]
    if cut:
        warnings.warn(
            f"{path.name}: a truncated WAV file ({cut[0]}): using the "
            f"{data.shape[0]} samples it holds",
            UserWarning,
            stacklevel=2,
        )
    if rate <= 0:  # an unsigned field: 0 is what a broken writer leaves; every analysis divides
        raise LoadError(f"{path.name}: the WAV header gives a sample rate of {rate} Hz")
    if np.issubdtype(data.dtype, np.integer):
        # full scale = 1: int16 by 32768, uint8 about its mid-point 128
        info = np.iinfo(data.dtype)
        middle = (info.max + info.min + 1) / 2
        data = (data.astype(float) - middle) / (info.max + 1 - middle)
    if data.size == 0:
        raise LoadError(f"{path.name}: a WAV file with no samples")
    data = data.reshape(data.shape[0], -1)
    names = [str(i) for i in range(data.shape[1])]
    index = _pick(names, channel, path.name, "0")
    return Signal(data[:, index].astype(float), float(rate), names[index], path.name, "")


@dataclass(frozen=True)
class BagField:
    """One number per message of a bag topic: the message types the topic may have, each with
    how to take the number from a deserialised message (an IndexError there means the message
    lacks it), and the field's name for messages and the signal's name."""

    what: str  # the channel, as messages name it: "acceleration", "position"
    types: Mapping[str, Callable[[Any], float]]
    field: str  # "z", "JointState.position[0]"
    #: topics taken, in this order, when none is named and several have one of the types
    preferred: tuple[str, ...] = ()


#: message type → the acceleration vector of a deserialised message
ACCEL_TYPES: dict[str, Callable[[Any], Any]] = {
    "sensor_msgs/msg/Imu": lambda m: m.linear_acceleration,
    "geometry_msgs/msg/AccelStamped": lambda m: m.accel.linear,
}
#: topics preferred, in this order, when a bag holds several acceleration topics and none is
#: named (the node's AccelStamped first: its Imu may carry gravity)
PREFERRED_TOPICS = ("worktable/accel", "worktable/imu")


def _component(vector: Callable[[Any], Any], axis: str) -> Callable[[Any], float]:
    """The ``axis`` component of the vector ``vector`` takes from a message."""
    return lambda m: getattr(vector(m), axis)


def accel_field(axis: str) -> BagField:
    """The ``axis`` (x, y or z) component of a bag's Imu or AccelStamped acceleration."""
    if axis not in ("x", "y", "z"):
        raise LoadError(f"axis {axis!r}: expected x, y or z")
    return BagField(
        "acceleration",
        {t: _component(vector, axis) for t, vector in ACCEL_TYPES.items()},
        axis,
        PREFERRED_TOPICS,
    )


JOINT_STATE = "sensor_msgs/msg/JointState"


def joint_field(what: str) -> BagField:
    """A JointState's first position [m] or velocity [m/s]: the feed axis's joint_states."""
    return BagField(what, {JOINT_STATE: lambda m: getattr(m, what)[0]}, f"JointState.{what}[0]")


def force_field(axis: str) -> BagField:
    """The ``axis`` component of a WrenchStamped's force [N]."""
    return BagField(
        "force",
        {"geometry_msgs/msg/WrenchStamped": lambda m: getattr(m.wrench.force, axis)},
        f"wrench.force.{axis}",
    )


def effort_field(joint: str) -> BagField:
    """The effort of ``joint`` in a JointState (the feed_axis node's joint_states carries the
    motor's in servo mode)."""

    def effort(m: Any) -> float:
        names = list(m.name)
        if joint not in names:
            raise IndexError(joint)  # named by bag_signal's message
        return float(m.effort[names.index(joint)])

    return BagField("motor", {JOINT_STATE: effort}, f"an effort of {joint}")


def bag_signal(path: Path, topic: str | None, field: BagField) -> Signal:
    """One value per message of a bag topic, timed by the header stamps (the log time where a
    stamp is zero), on a uniform grid. The one bag path of analysis/: read through the
    package's bag reader (chunk CRCs checked, metadata.yaml checked against the file),
    deserialised with the rosbags type store (bag/types.py decode_cdr: a message that cannot
    be decoded is a LoadError, not a traceback). A missing or mistyped topic, a topic without
    messages, a message without the field and a damaged bag are LoadErrors naming the file."""
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.bag.reader import bag_info, read_messages, topic_types
    from ballscrew_ros.bag.types import decode_cdr

    if path.suffix.lower() == ".db3":
        raise LoadError(
            f"{path.name}: SQLite bags are not read; record with `-s mcap` or "
            "convert it with `ros2 bag convert`"
        )
    if path.is_dir() and not (path / "metadata.yaml").exists():
        raise LoadError(
            f"{path.name}: a bag folder without metadata.yaml (an interrupted "
            "recording? `ballscrew-bag repair` rebuilds it)"
        )
    try:
        # metadata.yaml must agree with the file, as for info and replay; then the file itself
        # is read (metadata.yaml is read once, not again to find the file)
        mcap = bag_info(path).mcap_path if path.is_dir() else path
        types = topic_types(mcap)
        name = _bag_topic(path, types, topic, field)
        value = field.types[types[name]]
        stamps_ns, values = [], []
        for m in read_messages(mcap, topics=[name]):
            msg = decode_cdr(m.data, m.type)
            stamp = msg.header.stamp
            ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            try:
                values.append(float(value(msg)))
            except IndexError:
                raise LoadError(
                    f"{path.name}: topic {name!r}: a message without {field.field}"
                ) from None
            stamps_ns.append(ns if ns > 0 else m.log_time_ns)
    except BagError as exc:
        raise LoadError(f"{path.name}: not a readable bag ({exc})") from None
    where = f"{path.name}: topic {name}"
    if not values:
        raise LoadError(f"{where}: no messages")
    ns_arr = np.asarray(stamps_ns, dtype=np.int64)
    order = np.argsort(ns_arr, kind="stable")
    first = int(ns_arr[order[0]])
    # from the first stamp in integer ns: as float seconds since 1970 the times are 0.24 µs
    # apart, which a 25.6 kHz record's 39 µs steps do not survive (interpolated onto a grid,
    # an 8 kHz tone lost 0.3 % of its RMS)
    t_arr = (ns_arr[order] - first) * 1e-9
    fs, v = uniform(t_arr, _finite(np.asarray(values)[order], where), where)
    return Signal(v, fs, f"{name}:{field.field}", path.name, "", first * 1e-9)


def _bag_topic(path: Path, types: dict[str, str], topic: str | None, field: BagField) -> str:
    """The topic of the bag meant by ``topic`` (with or without its leading slash), checked to
    have one of the field's types; when none is named, the only topic of those types or the
    first preferred one."""
    fitting = sorted(t for t, msgtype in types.items() if msgtype in field.types)
    if topic is None:
        preferred = [t for name in field.preferred for t in fitting if t.lstrip("/") == name]
        if len(fitting) == 1 or preferred:
            return (preferred or fitting)[0]
        raise LoadError(
            f"{path.name}: name the topic (--channel); {field.what} "
            f"topics: {', '.join(fitting) or 'none'} "
            f"(all: {', '.join(sorted(types)) or 'none'})"
        )
    wanted = {topic, "/" + topic.lstrip("/"), topic.lstrip("/")}
    found = sorted(t for t in types if t in wanted)
    if not found:
        known = ", ".join(f"{t} ({msgtype})" for t, msgtype in sorted(types.items()))
        raise LoadError(f"{path.name}: no topic {topic!r} (topics: {known or 'none'})")
    name = found[0]
    if types[name] not in field.types:
        raise LoadError(
            f"{path.name}: topic {name!r} is {types[name]}, expected "
            f"{' or '.join(field.types)} (the {field.what})"
        )
    return name
