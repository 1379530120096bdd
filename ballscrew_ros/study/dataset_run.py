# SPDX-License-Identifier: Apache-2.0
"""One labelled run of a dataset as a pure task function: a task in, the table's acceleration
out. Like a study's tasks (:mod:`.tasks`) a task and its result are frozen dataclasses that
pickle to a worker process or a Dask worker, and :func:`.tasks.task_key` hashes the task (this
module is one of the physics sources), so the study runner caches and resumes them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ballscrew_ros.axis.outputs import worktable_acceleration
from ballscrew_ros.model.frequencies import CharacteristicFrequencies, characteristic_frequencies
from ballscrew_ros.operating_point import Load
from ballscrew_ros.params import ModelParams
from ballscrew_ros.session import AxisCommand, Session


@dataclass(frozen=True)
class LabelledRunTask:
    """A run at a constant feed under a constant axial load F_z, the nut held at ξ =
    ``position`` (as a study's time history: the defect under the nut stays under it);
    ``discard`` seconds of start-up dropped, then ``duration`` seconds sampled every
    ``output_period``."""

    case: str
    params: ModelParams
    position: float
    feed_velocity: float  # [m/s]
    force: float  # F_z [N]
    duration: float  # [s]
    discard: float  # [s]
    output_period: float  # [s]
    backend: str


@dataclass(frozen=True)
class LabelledRun:
    """The samples of a run and the lines its defects show at."""

    t: np.ndarray  # model time [s] (the discarded start-up before it)
    acceleration: np.ndarray  # (samples, 3): the worktable's x, y, z acceleration [m/s²]
    line_hz: np.ndarray  # the CharacteristicFrequencies fields, in their order [Hz]
    backend: str  # the integrator that ran

    @property
    def lines(self) -> CharacteristicFrequencies:
        return CharacteristicFrequencies(*(float(f) for f in self.line_hz))


#: result class by name, as the cache stores it
RESULT_TYPES: dict[str, type] = {LabelledRun.__name__: LabelledRun}


def run_labelled(task: LabelledRunTask) -> LabelledRun:
    """Compute one run (in whatever process runs it)."""
    session = Session(
        task.params,
        position=task.position,
        output_period=task.output_period,
        backend=task.backend,
        fixed_position=True,
        command=AxisCommand(feed_velocity=task.feed_velocity, load=Load.axial(task.force)),
    )
    if task.discard > 0:
        session.advance(max(1, round(task.discard / session.output_period)))
    s = session.advance(max(2, round(task.duration / session.output_period)))
    lines = characteristic_frequencies(session.model, task.feed_velocity)
    return LabelledRun(
        t=s.t,
        acceleration=np.array([worktable_acceleration(s, i) for i in range(s.t.size)]),
        line_hz=np.array([getattr(lines, f.name) for f in dataclasses.fields(lines)]),
        backend=session.backend.name,
    )
