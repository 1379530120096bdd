# SPDX-License-Identifier: Apache-2.0
"""What an entry point (a console script's or the node's ``main``, a benchmark) sets up for its
process, so that importing the package changes nothing in the importer's process.

- One BLAS thread: the model's matrices are 8×8, so BLAS threads only cost here, and OpenBLAS's
  spin-waiting workers took a whole second core from the studies' process pool and from the
  node's ROS thread (measured: 1 worker used 1.94 cores). The variables reach the child
  processes (study workers start with ``spawn`` and load numpy afresh); a BLAS already loaded in
  this process is limited through OpenBLAS's own call. A value the user set wins.
- Figures without a display (PNG files): matplotlib's Agg backend, unless MPLBACKEND is set.
- A fixed glibc mmap threshold (MMAP_THRESHOLD): a recording allocates and frees MiB-sized
  buffers (a chunk, its compressed copy) all the time; glibc raises its threshold after the
  first such free and serves the next ones from the heap, where they fragment it and the node
  grew 0.2–0.5 MB/min while recording (issue 16, D13), never while not. Mapped, they go back to
  the system when freed. MALLOC_MMAP_THRESHOLD_ set by the user wins (glibc reads it itself).
  That halved the growth; the rest was free memory glibc kept inside its per-thread arenas
  (chunks of every size are built in the simulation thread and flushed from the writer's), which
  :func:`release_free_memory` gives back once a flush period (bag/writer.py).
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Callable, Iterator
from typing import Any, cast

BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
MMAP_THRESHOLD = 256 * 1024  # bytes: glibc's default start (128 KiB) ×2, below a bag chunk
_M_MMAP_THRESHOLD = -3  # mallopt's parameter number (malloc.h)
#: the thread-count calls of OpenBLAS builds: plain, 64-bit-integer, numpy/scipy's wheel builds
_OPENBLAS_PREFIXES = ("openblas", "scipy_openblas")
_OPENBLAS_SUFFIXES = ("", "64_")


def prepare_process() -> None:
    """Call first thing in every ``main``."""
    if not any(var in os.environ for var in BLAS_THREAD_VARS):
        for var in BLAS_THREAD_VARS:
            os.environ[var] = "1"
        for set_threads, _ in _openblas_calls():
            set_threads(1)
    if "MPLBACKEND" not in os.environ:
        os.environ["MPLBACKEND"] = "Agg"  # read when matplotlib is imported …
        matplotlib = sys.modules.get("matplotlib")
        if matplotlib is not None:  # … so set it where that has happened
            matplotlib.use("Agg")
    if "MALLOC_MMAP_THRESHOLD_" not in os.environ:
        fix_mmap_threshold(MMAP_THRESHOLD)


def fix_mmap_threshold(size: int) -> bool:
    """glibc's mallopt(M_MMAP_THRESHOLD, size), which also stops its dynamic raising; False
    where there is no glibc (musl, macOS: nothing to do)."""
    mallopt = _libc_function("mallopt", [ctypes.c_int, ctypes.c_int])
    return mallopt is not None and mallopt(_M_MMAP_THRESHOLD, size) == 1


def release_free_memory() -> bool:
    """glibc's malloc_trim(0): the free pages inside every malloc arena back to the system (free
    only returns the top of an arena); False where there is no glibc. Some 0.1 ms a call."""
    trim = _libc_function("malloc_trim", [ctypes.c_size_t])
    if trim is None:
        return False
    trim(0)
    return True


def _libc_function(name: str, argtypes: list[type[Any]]) -> Callable[..., int] | None:
    """A function of the C library this process runs on, returning int; None where it has
    none of that name (not glibc)."""
    try:
        function = getattr(ctypes.CDLL(None), name)
    except (OSError, AttributeError):
        return None
    function.argtypes, function.restype = argtypes, ctypes.c_int
    return cast("Callable[..., int]", function)


def blas_threads() -> int | None:
    """The thread count of the OpenBLAS loaded in this process (None: none loaded)."""
    for _, get_threads in _openblas_calls():
        return int(get_threads())
    return None


def _openblas_calls() -> Iterator[tuple[Callable[..., int], Callable[..., int]]]:
    """(set_num_threads, get_num_threads) of each OpenBLAS library mapped into this process."""
    for path in _loaded_libraries():
        if "openblas" not in os.path.basename(path).lower():
            continue
        lib = ctypes.CDLL(path)
        for prefix in _OPENBLAS_PREFIXES:
            for suffix in _OPENBLAS_SUFFIXES:
                try:
                    set_threads = getattr(lib, f"{prefix}_set_num_threads{suffix}")
                    get_threads = getattr(lib, f"{prefix}_get_num_threads{suffix}")
                except AttributeError:
                    continue
                set_threads.argtypes, get_threads.restype = [ctypes.c_int], ctypes.c_int
                yield set_threads, get_threads
                break
            else:
                continue
            break


def _loaded_libraries() -> list[str]:
    """Shared libraries mapped into this process (Linux; elsewhere none are found, and only the
    environment variables act, on the child processes)."""
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if ".so" in line}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith("/"))
