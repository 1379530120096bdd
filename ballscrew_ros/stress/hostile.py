# SPDX-License-Identifier: Apache-2.0
"""Hostile files: empty, random bytes, deeply nested and alias-bomb ("billion laughs") YAML given
to every entry that reads a YAML file, and a wrongly typed ``-p`` value to the node. Each must be
refused with a clear message and exit 2 within a second of the tool's own start-up, in bounded
memory. The start-up and memory baseline of each entry is the same command given a one-word YAML
file (a string where a mapping belongs), measured in the same run."""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ballscrew_ros.ros.environment import local_ros_env
from ballscrew_ros.stress.children import ChildRun, module_argv, run_bounded
from ballscrew_ros.stress.runner import Config, Outcome

SLACK_S = 1.0  # s a refusal may take beyond the entry's baseline
SLACK_MB = 50.0  # MB of peak memory beyond the baseline
NESTING = 10_000  # levels of the nested file
LAUGH_LEVELS = 9  # the alias bomb: 9 levels of 9 aliases each = 9**9 leaves


def alias_bomb(levels: int = LAUGH_LEVELS) -> str:
    """A flow sequence whose last element expands to 9**levels strings: harmless as a shared
    tree, gigabytes once anything expands it (a str(), a copy, a message quoting it)."""
    items = ["&l0 [" + ", ".join(['"lol"'] * 9) + "]"]
    items += [f"&l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return "[" + ", ".join(items) + "]"


def hostile_content(bomb_key: str) -> dict[str, bytes]:
    """The hostile inputs; the alias bomb is the value of ``bomb_key`` (dotted: nested keys),
    a key the entry knows, so that its validation looks at the value."""
    rng = random.Random(15)
    keys = bomb_key.split(".")
    laughs = "".join(f"{'  ' * i}{k}:\n" for i, k in enumerate(keys[:-1]))
    laughs += f"{'  ' * (len(keys) - 1)}{keys[-1]}: {alias_bomb()}\n"
    return {
        "empty": b"",
        "random": bytes(rng.randrange(256) for _ in range(4096)),
        "nested": ("[" * NESTING + "]" * NESTING).encode(),
        "laughs": laughs.encode(),
    }


@dataclass(frozen=True)
class Entry:
    """A command that reads a YAML file: its command line, where the alias bomb goes, and a
    baseline file it refuses after its normal start-up (the time and memory reference)."""

    argv: Callable[[Path], list[str]]
    bomb_key: str
    baseline: str
    defects: tuple[str, ...] = ()  # defects of issue 16 that hit it whatever the file


ROS_PARAMS = "/**:\n  ros__parameters:\n"
ENTRIES: dict[str, Entry] = {
    "sim --scenario": Entry(
        lambda f: module_argv(
            "ballscrew_ros.cli.sim", "run", "--scenario", str(f), "--duration", "0.001"
        ),
        "force",
        "hello\n",
    ),
    "sim --params": Entry(
        lambda f: module_argv("ballscrew_ros.cli.sim", "static", "--params", str(f)),
        "geometry",
        "hello\n",
    ),
    "study check": Entry(
        lambda f: module_argv("ballscrew_ros.cli.study", "check", str(f)), "name", "hello\n"
    ),
    "node --params-file": Entry(
        lambda f: module_argv("ballscrew_ros.cli.axis", "--ros-args", "--params-file", str(f)),
        "/**.ros__parameters.frame_id",
        ROS_PARAMS + "    speed_factor: -1.0\n",
        ("D5",),
    ),
    "node model_params_file": Entry(
        lambda f: module_argv(
            "ballscrew_ros.cli.axis", "--ros-args", "-p", f"model_params_file:={f}"
        ),
        "geometry",
        "hello\n",
    ),
}
FILE_DEFECTS = {"empty": ("D5",), "random": ("D5",), "nested": ("D5",), "laughs": ("D4",)}
QUICK_FILES = ("random", "laughs")


def judge(
    out: Outcome, label: str, run: ChildRun, base: ChildRun, defects: tuple[str, ...]
) -> None:
    err = run.clear_error()
    slow = run.wall_s - base.wall_s
    more = run.peak_rss_mb - base.peak_rss_mb
    problems = [
        p for p in (err, f"{more:+.0f} MB peak over the baseline" if more > SLACK_MB else "") if p
    ]
    detail = "; ".join(problems) or f"exit 2 in {run.wall_s:.2f} s: {run.message()[:120]}"
    out.check(label, not problems, detail, defects)
    out.check(
        f"{label}: time",
        slow <= SLACK_S,
        f"{slow:+.2f} s over the baseline (≤ {SLACK_S:g} s)",
        defects,
        timing=True,
    )
    out.figures[label] = {
        "exit": run.returncode,
        "wall_s": run.wall_s,
        "over_baseline_s": slow,
        "peak_rss_mb": run.peak_rss_mb,
        "killed": run.killed,
        "message": run.message()[:160],
    }


def run(config: Config) -> Outcome:
    out = Outcome("hostile")
    env = local_ros_env(config.domain_id)
    kinds = QUICK_FILES if config.quick else tuple(FILE_DEFECTS)
    for n, (name, entry) in enumerate(ENTRIES.items()):
        folder = config.workdir / "hostile" / str(n)
        folder.mkdir(parents=True)
        word = folder / "baseline.yaml"
        word.write_text(entry.baseline)
        base = run_bounded(entry.argv(word), timeout=90.0, env=env, cwd=folder)
        out.figures[f"{name} baseline"] = {
            "exit": base.returncode,
            "wall_s": base.wall_s,
            "peak_rss_mb": base.peak_rss_mb,
        }
        if base.killed:
            out.check(f"{name} baseline", False, f"the baseline did not end: {base.killed}")
            continue
        content = hostile_content(entry.bomb_key)
        for kind in kinds:
            path = folder / f"{kind}.yaml"
            path.write_bytes(content[kind])
            r = run_bounded(
                entry.argv(path),
                timeout=base.wall_s + 5.0,
                rss_limit_mb=base.peak_rss_mb + 500.0,
                env=env,
                cwd=folder,
            )
            if not r.clear_error() and r.wall_s - base.wall_s > SLACK_S:
                # a clear refusal that was only slow: once more, against a scheduler spike of
                # the shared machine (the faster of the two counts; the limit stays 1 s)
                again = run_bounded(
                    entry.argv(path),
                    timeout=base.wall_s + 5.0,
                    rss_limit_mb=base.peak_rss_mb + 500.0,
                    env=env,
                    cwd=folder,
                )
                r = min(r, again, key=lambda x: (bool(x.clear_error()), x.wall_s))
            judge(
                out, f"{name} {kind}", r, base, tuple(sorted({*FILE_DEFECTS[kind], *entry.defects}))
            )
        if name == "node model_params_file":
            # a wrongly typed run-time parameter must not be ignored silently (issue 16, minor)
            r = run_bounded(
                module_argv("ballscrew_ros.cli.axis", "--ros-args", "-p", "speed_factor:=banana"),
                timeout=base.wall_s + 5.0,
                env=env,
                cwd=folder,
            )
            judge(out, "node -p speed_factor:=banana", r, base, ("minor",))
    return out
