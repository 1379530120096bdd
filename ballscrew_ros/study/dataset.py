# SPDX-License-Identifier: Apache-2.0
"""Runs a dataset: its cases as labelled-run tasks on the study runner (a local process pool or
a Dask cluster, cached under ``<out>/cache`` by each task's key, so a rerun or a run after a
kill computes only what is missing), then the run files and the manifest written here, from the
results (workers need no shared disk)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ballscrew_ros.study.dataset_run import RESULT_TYPES, LabelledRun, LabelledRunTask, run_labelled
from ballscrew_ros.study.dataset_spec import Dataset
from ballscrew_ros.study.runner import ResultCache, RunStats, run_tasks


@dataclass
class DatasetRun:
    """A dataset with its results (in case order)."""

    dataset: Dataset
    results: list[LabelledRun]
    stats: RunStats


def dataset_tasks(dataset: Dataset) -> list[LabelledRunTask]:
    """One task per case, in the dataset's case order."""
    return [
        LabelledRunTask(
            case=c.case,
            params=c.params,
            position=dataset.position,
            feed_velocity=c.speed.feed_velocity,
            force=c.load,
            duration=dataset.duration,
            discard=dataset.discard,
            output_period=dataset.output_period,
            backend=dataset.backend,
        )
        for c in dataset.cases
    ]


def run_dataset(
    dataset: Dataset,
    out_dir: Path,
    *,
    workers: int | None = None,
    dask_address: str | None = None,
    progress: bool = False,
) -> DatasetRun:
    """Every case's run, cached under ``out_dir/cache``. The local pool starts its workers with
    ``spawn``: from a script, call this under ``if __name__ == "__main__":``."""
    results, stats = run_tasks(
        dataset_tasks(dataset),
        ResultCache(Path(out_dir) / "cache", RESULT_TYPES),
        run_labelled,
        workers=workers,
        dask_address=dask_address,
        progress=progress,
        label=dataset.name,
    )
    return DatasetRun(dataset=dataset, results=results, stats=stats)
