# SPDX-License-Identifier: Apache-2.0
"""Runs a study's tasks (or a dataset's runs: any task function and result classes the caller
gives): a local process pool (all cores by default) or a Dask cluster.

Each finished task is cached on disk under the hash of its parameters (``task_key``), so a
study that is interrupted, or run again, computes only what is missing. Results travel back
to this process and are written here, so Dask workers need no shared file system.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import sys
import time
import zipfile
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from tqdm import tqdm

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.params import to_dict
from ballscrew_ros.study.spec import Study
from ballscrew_ros.study.tasks import (
    RESULT_TYPES,
    CachedTask,
    Result,
    Task,
    run_task,
    study_tasks,
    task_key,
)

#: a task: a frozen dataclass with ``case`` and ``params`` (what task_key and the cache read)
T = TypeVar("T", bound=CachedTask)
#: its result: a frozen dataclass of arrays and scalars (what the cache stores)
R = TypeVar("R")


class StudyRunError(BallscrewError, RuntimeError):
    """Some tasks failed; the others are cached, so a rerun resumes."""


#: the name under which a cached result stores its class
RESULT_TYPE = "result_type"


class ResultCache:
    """``<dir>/<key>.npz`` per task (the result's fields: arrays and scalars, None left out)
    and ``<key>.json`` describing the task. ``types``: the result classes it may hold, by name
    (a study's by default; a dataset passes its own)."""

    def __init__(self, directory: Path, types: Mapping[str, type] = RESULT_TYPES) -> None:
        self.directory = Path(directory)
        self.types = types

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def load(self, key: str) -> Any:
        """The cached result (of one of ``types``), or None when missing or unreadable (it is
        then recomputed)."""
        path = self.path(key)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                stored = {k: (data[k].item() if data[k].ndim == 0 else data[k]) for k in data.files}
            return self.types[stored.pop(RESULT_TYPE)](**stored)
        except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile):
            return None  # unreadable, or written by another layout: computed again

    def save(self, key: str, task: Any, result: Any) -> None:
        """Write atomically (temporary file, then rename), so an interrupted write is no hit."""
        self.directory.mkdir(parents=True, exist_ok=True)
        # not named *.npz, so nothing that lists the results takes a half-written one
        tmp = self.directory / f".{key}.{os.getpid()}.npz.tmp"
        arrays = {
            f.name: np.asarray(getattr(result, f.name))
            for f in fields(result)
            if getattr(result, f.name) is not None
        }
        try:
            with open(tmp, "wb") as file:  # a file object: savez would append ".npz" to a name
                arrays[RESULT_TYPE] = np.asarray(type(result).__name__)
                np.savez(file, allow_pickle=False, **arrays)
            os.replace(tmp, self.path(key))
        except BaseException:
            tmp.unlink(missing_ok=True)  # interrupted (Ctrl-C) or failed: leave no litter
            raise
        desc = {**asdict(task), "params": to_dict(task.params), "key": key}
        (self.directory / f"{key}.json").write_text(json.dumps(desc, indent=1, default=str))


@dataclass
class RunStats:
    """How a run went: distinct tasks in all, taken from the cache, computed now, the failures,
    and the wall time [s]."""

    total: int = 0
    cached: int = 0
    computed: int = 0
    failed: list[str] = field(default_factory=list)
    seconds: float = 0.0


@dataclass
class StudyRun:
    """A study with its tasks and their results (in task order)."""

    study: Study
    tasks: list[Task]
    results: list[Result]
    stats: RunStats


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _local(
    todo: list[T], workers: int, run: Callable[[T], R]
) -> Iterator[tuple[int, R | BaseException]]:
    """(index in todo, result or the exception) as tasks finish; one worker runs in-process."""
    if workers <= 1 or len(todo) == 1:
        for i, task in enumerate(todo):
            try:
                yield i, run(task)
            except Exception as exc:  # reported with the task's name by the caller
                yield i, exc
        return
    # spawn: the parent may hold threads (numba, tqdm); fork would copy their locks
    ctx = multiprocessing.get_context("spawn")
    n_workers = min(workers, len(todo))
    queue = iter(enumerate(todo))
    with ProcessPoolExecutor(
        max_workers=n_workers, mp_context=ctx, initializer=_worker_init
    ) as pool:
        pending: dict[Future[R], int] = {}

        def submit_next() -> None:
            # one task per idle worker, so an interrupt leaves nothing queued behind
            item = next(queue, None)
            if item is not None:
                pending[pool.submit(run, item[1])] = item[0]

        for _ in range(n_workers):
            submit_next()
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = pending.pop(fut)
                    submit_next()
                    error = fut.exception()
                    yield i, (error if error is not None else fut.result())
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _worker_init() -> None:
    """Ctrl-C ends a worker at once (its task is simply not cached); the parent reports it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _dask(
    todo: list[T], address: str, run: Callable[[T], R]
) -> Iterator[tuple[int, R | BaseException]]:
    """The same tasks on a Dask distributed cluster at ``address``."""
    from distributed import Client, as_completed

    with Client(address, timeout="30s") as client:
        futures = {
            client.submit(run, t, key=f"ballscrew-study-{task_key(t)}"): i
            for i, t in enumerate(todo)
        }
        try:
            for fut in as_completed(futures):
                exc = fut.exception()
                yield futures[fut], (exc if exc is not None else fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise


def _describe(task: Any) -> str:
    direction = getattr(task, "direction", "")
    return f"{task.case}" + (f" ({direction})" if direction else "")


def run_tasks(
    tasks: list[T],
    cache: ResultCache,
    run: Callable[[T], R],
    *,
    workers: int | None = None,
    dask_address: str | None = None,
    progress: bool = False,
    label: str = "study",
) -> tuple[list[R], RunStats]:
    """Results of all tasks, in order: cached ones loaded, the rest computed (each distinct
    task once, by ``run``: a module-level function, so that it pickles to a worker) and
    cached."""
    start = time.perf_counter()
    keys = [task_key(t) for t in tasks]
    found = {k: cache.load(k) for k in dict.fromkeys(keys)}
    missing = [k for k, r in found.items() if r is None]
    todo = [tasks[keys.index(k)] for k in missing]
    stats = RunStats(total=len(found), cached=len(found) - len(missing))
    source: Callable[[], Iterator[tuple[int, R | BaseException]]]
    if dask_address:
        source = lambda: _dask(todo, dask_address, run)  # noqa: E731
    else:
        source = lambda: _local(todo, workers or default_workers(), run)  # noqa: E731
    bar = tqdm(
        total=stats.total,
        initial=stats.cached,
        desc=label,
        unit="task",
        disable=not progress,
        file=sys.stderr,
    )
    with bar:
        if todo:
            for j, outcome in source():
                if isinstance(outcome, BaseException):
                    stats.failed.append(
                        f"{_describe(todo[j])}: {type(outcome).__name__}: {outcome}"
                    )
                else:
                    cache.save(missing[j], todo[j], outcome)
                    found[missing[j]] = outcome
                    stats.computed += 1
                bar.update(1)
    stats.seconds = time.perf_counter() - start
    if stats.failed:
        raise StudyRunError(
            f"{len(stats.failed)} of {stats.total} tasks failed (the others are "
            "cached; a rerun resumes): " + "; ".join(stats.failed)
        )
    return [found[k] for k in keys], stats


def run_study(
    study: Study,
    out_dir: Path,
    *,
    workers: int | None = None,
    dask_address: str | None = None,
    progress: bool = False,
) -> StudyRun:
    """Run every task of ``study``, caching under ``out_dir/cache``. The local pool starts its
    workers with ``spawn``: from a script, call this under ``if __name__ == "__main__":``."""
    tasks = study_tasks(study)
    results, stats = run_tasks(
        tasks,
        ResultCache(Path(out_dir) / "cache"),
        run_task,
        workers=workers,
        dask_address=dask_address,
        progress=progress,
        label=study.name,
    )
    return StudyRun(study=study, tasks=tasks, results=results, stats=stats)
