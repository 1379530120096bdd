# SPDX-License-Identifier: Apache-2.0
"""The shared part of the stress suite: what an experiment returns (figures and judged criteria),
the settings every experiment gets, and the report (a block per experiment, one JSON line)."""

from __future__ import annotations

import json
import math
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ballscrew_ros.ros.environment import MAX_LOCAL_DOMAIN

#: first ROS_DOMAIN_ID of the suite; experiment i uses DOMAIN_BASE + i (own domain each)
DOMAIN_BASE = 90


@dataclass
class Criterion:
    """One pass/fail judgement; ``defects`` names the issue-16 defects that make it fail on the
    code before their fixes (so a CI test can tell a known failure from a new one); ``timing``
    marks a judgement of speed (a rate, a latency, wall time) that a loaded machine can fail
    with nothing wrong, which the report states but a unit test does not assert."""

    name: str
    passed: bool
    detail: str
    defects: tuple[str, ...] = ()
    timing: bool = False


@dataclass
class Outcome:
    name: str
    figures: dict[str, Any] = field(default_factory=dict)
    criteria: list[Criterion] = field(default_factory=list)
    skipped: str = ""  # why the experiment (or part of it) could not run
    error: str = ""  # the experiment itself broke (a bug of the suite or a hang)
    seconds: float = 0.0

    def check(
        self,
        name: str,
        passed: bool,
        detail: str,
        defects: tuple[str, ...] = (),
        timing: bool = False,
    ) -> None:
        self.criteria.append(Criterion(name, bool(passed), detail, defects, timing))

    @property
    def passed(self) -> bool:
        return not self.error and all(c.passed for c in self.criteria)

    def as_dict(self) -> dict[str, Any]:
        return {
            "passed": self.passed,
            "seconds": round(self.seconds, 1),
            "skipped": self.skipped,
            "error": self.error,
            "figures": clean(self.figures),
            "criteria": [
                {
                    "name": c.name,
                    "passed": c.passed,
                    "detail": c.detail,
                    "defects": list(c.defects),
                    "timing": c.timing,
                }
                for c in self.criteria
            ],
        }


@dataclass(frozen=True)
class Config:
    """What every experiment gets: ``quick`` the short CI variant, a work folder of its own, its
    ROS_DOMAIN_ID and the soak length."""

    quick: bool
    workdir: Path
    domain_id: int
    soak_minutes: float = 10.0


def experiment_domain(base: int, index: int) -> int:
    """The ROS_DOMAIN_ID of experiment ``index``: ``base + index``, wrapped in 0..MAX_LOCAL_DOMAIN
    (the range the test suite's domains stay in)."""
    return (base + index) % (MAX_LOCAL_DOMAIN + 1)


Experiment = Callable[[Config], Outcome]


def clean(value: Any) -> Any:
    """Figures as JSON: floats rounded, non-finite as strings (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, float):
        return round(value, 6) if math.isfinite(value) else str(value)
    return value


def run_experiment(name: str, experiment: Experiment, config: Config) -> Outcome:
    """Run one experiment; a crash of the experiment is reported as its error, not raised."""
    t0 = time.monotonic()
    try:
        out = experiment(config)
    except Exception as exc:  # noqa: BLE001 - a broken experiment must not hide the others' results
        out = Outcome(name, error=f"{exc!r}\n{traceback.format_exc(limit=6)}")
    out.name = name
    out.seconds = time.monotonic() - t0
    return out


PIDS_FILE = "child.pids"


def _child(name: str, experiment: Experiment, config: Config, results: Any) -> None:
    import os

    from ballscrew_ros.stress.children import PIDS_ENV

    os.environ[PIDS_ENV] = str(config.workdir / PIDS_FILE)
    results.put(run_experiment(name, experiment, config))


def run_isolated(name: str, experiment: Experiment, config: Config, limit_s: float) -> Outcome:
    """:func:`run_experiment` in a fresh process (spawned), so that a crash of rclpy or a hang
    in one experiment becomes that experiment's error instead of ending the suite."""
    import multiprocessing
    import queue

    ctx = multiprocessing.get_context("spawn")
    results = ctx.Queue()
    t0 = time.monotonic()
    proc = ctx.Process(target=_child, args=(name, experiment, config, results), daemon=True)
    proc.start()
    try:
        outcome: Outcome = results.get(timeout=limit_s)
        return outcome
    except queue.Empty:
        why = (
            f"the experiment process died (exit code {proc.exitcode})"
            if not proc.is_alive()
            else f"no result within {limit_s:g} s: killed"
        )
        return Outcome(name, error=why, seconds=time.monotonic() - t0)
    finally:
        proc.join(10.0)
        if proc.is_alive():
            proc.kill()
            proc.join(10.0)
        from ballscrew_ros.stress.children import kill_registered

        kill_registered(config.workdir / PIDS_FILE)  # what a dead experiment left running


TIMING_NOTE = "  (a timing criterion: the machine's load can fail it)"


def print_outcome(out: Outcome) -> None:
    print(f"== {out.name} ({out.seconds:.1f} s)")
    for key, value in out.figures.items():
        print(f"   {key}: {json.dumps(clean(value))}")
    if out.skipped:
        print(f"   skipped: {out.skipped}")
    for c in out.criteria:
        tag = "ok  " if c.passed else "FAIL"
        known = f"  [{', '.join(c.defects)}]" if c.defects and not c.passed else ""
        timing = TIMING_NOTE if c.timing and not c.passed else ""
        print(f"   {tag} {c.name}: {c.detail}{known}{timing}")
    if out.error:
        print(f"   ERROR (the experiment broke): {out.error}")
    print(f"{out.name}: {'PASS' if out.passed else 'FAIL'}")


def summary_line(outcomes: list[Outcome], quick: bool) -> str:
    return json.dumps(
        {
            "stress": {o.name: o.as_dict() for o in outcomes},
            "quick": quick,
            "passed": all(o.passed for o in outcomes),
        }
    )
