# SPDX-License-Identifier: Apache-2.0
"""The docs site's generated reference pages, written from the code at build time (mkdocs hook
docs/gen/hooks.py), so they cannot drift from it: the node's parameters from
``node_settings.NODE_PARAMETERS`` and the shipped config/feed_axis.yaml, the model's parameters
from the ``schema.param`` fields of params.py and config/ballscrew.yaml, the study and dataset
files' settings from the ``schema.param`` fields of study/spec.py, study/dataset_spec.py and
config/study_defaults.yaml, and every console script's options from its own argparse parser.

Each ``*_page()`` returns the Markdown of one page; :data:`PAGES` maps the page's path in the
site to its function."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib
import io
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from ballscrew_ros import node_settings, params, schema
from ballscrew_ros.bench.__main__ import BENCHMARKS
from ballscrew_ros.operating_point import FEED_KEYS, OperatingPoint
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND
from ballscrew_ros.study import dataset_spec, spec
from ballscrew_ros.study.defaults import file_defaults

PACKAGE_DIR = Path(node_settings.__file__).resolve().parent

#: console script → module whose ``main(argv)`` builds its parser (setup.py SCRIPTS, less the
#: ``feed_axis`` alias of ballscrew-axis); ballscrew-bench's benchmarks are listed one by one
COMMANDS = {
    "ballscrew-axis": "ballscrew_ros.cli.axis",
    "ballscrew-demo": "ballscrew_ros.cli.demo",
    "ballscrew-program": "ballscrew_ros.cli.program",
    "ballscrew-machine": "ballscrew_ros.cli.machine",
    "ballscrew-sim": "ballscrew_ros.cli.sim",
    "ballscrew-bag": "ballscrew_ros.cli.bag",
    "ballscrew-record": "ballscrew_ros.cli.record",
    "ballscrew-play": "ballscrew_ros.cli.play",
    "ballscrew-replay": "ballscrew_ros.cli.replay",
    "ballscrew-compare": "ballscrew_ros.cli.compare",
    "ballscrew-calibrate": "ballscrew_ros.cli.calibrate",
    "ballscrew-twin": "ballscrew_ros.cli.twin",
    "ballscrew-study": "ballscrew_ros.cli.study",
    "ballscrew-dataset": "ballscrew_ros.cli.dataset",
    "ballscrew-stress": "ballscrew_ros.stress.__main__",
    **{f"ballscrew-bench {name}": f"ballscrew_ros.bench.{name}" for name in BENCHMARKS},
}


def _cell(text: object) -> str:
    """A value as the text of one Markdown table cell: ``<`` outside code is text, not HTML."""
    parts = str(text).replace("|", "\\|").replace("\n", " ").split("`")
    return "`".join(
        p if i % 2 else p.replace("<", "&lt;").replace(">", "&gt;") for i, p in enumerate(parts)
    )


def _range(spec: schema.Spec) -> str:
    if spec.choices:
        return " | ".join(f"`{c}`" for c in spec.choices)
    if spec.lo is None and spec.hi is None:
        return ""
    if spec.hi is None:
        return f"{'>' if spec.lo_open else '≥'} {spec.lo:g}"
    if spec.lo is None:
        return f"≤ {spec.hi:g}"
    interval = (
        f"{'(' if spec.lo_open else '['}{spec.lo:g}, {spec.hi:g}{')' if spec.hi_open else ']'}"
    )
    return f"0 (off) or {interval}" if spec.zero_off else interval


def _value(value: object) -> str:
    """A default as code; a shipped file by its path in the package, not on this machine."""
    if isinstance(value, (str, os.PathLike)) and str(value).startswith(str(PACKAGE_DIR)):
        value = Path(value).relative_to(PACKAGE_DIR).as_posix()
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value}`"


def parameters_page() -> str:
    """The node's parameters: name, type, default, range, unit, when it may change, text."""
    defaults = node_settings.node_defaults()
    rows = [
        "| parameter | type | default | range | unit | changes | description |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, p in node_settings.NODE_PARAMETERS.items():
        default = f"`<namespace>/{p.namespaced}`" if p.namespaced else _value(defaults[name])
        rows.append(
            "| "
            + " | ".join(
                _cell(c)
                for c in (
                    f"`{name}`",
                    node_settings.TYPE_WORDS[p.kind],
                    default,
                    _range(p.spec),
                    p.spec.unit,
                    p.change,
                    p.description(),
                )
            )
            + " |"
        )
    overrides = node_settings.node_model_overrides()
    model_rows = [f"| `model.{key}` | {_value(value)} |" for key, value in overrides.items()]
    return "\n".join(
        [
            "# Node parameters",
            "",
            "The `feed_axis` node's parameters (`ballscrew-axis`, `ros2 run ballscrew_ros "
            "feed_axis`), generated from `ballscrew_ros.node_settings.NODE_PARAMETERS`; the "
            "defaults are the shipped `config/feed_axis.yaml`, which the node loads first. Set "
            "them with `--ros-args -p name:=value` or `--params-file FILE`; `ros2 param describe` "
            "shows the same text and range (a range with 0 (off) from 0: rcl checks that range "
            "before the node does, and 0 has to get through). A value out of range is refused "
            "with the reason and the node keeps its setting.",
            "",
            "*changes*: **fixed** = read at the start (read-only); **run-time** = may be set "
            "while the node runs (`ros2 param set`, checked as one set); **when used** = read "
            "when it is used (`record.path`, by `~/record/start`). A `namespaced` default takes "
            "the node's namespace: in `/x_axis` the frame is `x_axis/feed_axis_base`.",
            "",
            *rows,
            "",
            "## Model overrides (`model.*`)",
            "",
            "Every model parameter (see [Model parameters](model-parameters.md)) can be set on "
            "the node as `model.<group>.<key>` (fixed at the start); `ros2 param describe` "
            "shows its unit, range and text, e.g. `P_h [m]; see config/ballscrew.yaml`, 0 to "
            "0.2, for `model.geometry.lead`. A value out of range or a misspelt key is refused "
            "before the node starts, with the model's own message (`-p "
            "model.geometry.lead:=5.0: model.geometry.lead = 5 m is out of range (0, 0.2] m`). "
            "The shipped params file changes these from the model's defaults:",
            "",
            "| parameter | node default |",
            "|---|---|",
            *model_rows,
            "",
        ]
    )


def model_parameters_page() -> str:
    """The model's parameter tree: one table per group, from params.py's field specs."""
    defaults = params.to_dict(params.default_params())
    out = [
        "# Model parameters",
        "",
        "The model's parameter tree (MODEL.md §1), generated from the `schema.param` fields "
        "of `ballscrew_ros/params.py`; the defaults are the shipped `config/ballscrew.yaml`. "
        "A parameter YAML file (`--params FILE`, the node's `model_params_file`) gives any "
        "part of the tree; `--set group.key=value` (offline tools) and "
        "`-p model.group.key:=value` (the node) change one value. SI units; the symbols "
        "are [the model's](../model.md).",
        "",
    ]
    for group, kind in params.GROUPS.items():
        out += [
            f"## `{group}`",
            "",
            "| key | type | default | range | unit | symbol / meaning |",
            "|---|---|---|---|---|---|",
        ]
        types = schema.field_types(kind)
        for f in dataclasses.fields(kind):
            spec = schema.field_spec(f)
            scalar, optional = types[f.name]
            out.append(
                "| "
                + " | ".join(
                    _cell(c)
                    for c in (
                        f"`{group}.{f.name}`",
                        scalar.__name__ + (" or null" if optional else ""),
                        _value(defaults[group][f.name]),
                        _range(spec),
                        spec.unit,
                        spec.doc,
                    )
                )
                + " |"
            )
        out.append("")
    out += [
        "The preload is given as `preload.axial_preload` [N] or `preload.interference` [m]: "
        "exactly one of the two.",
        "",
    ]
    return "\n".join(out)


def _setting_rows(
    prefix: str,
    specs: dict[str, tuple[str, schema.Spec]],
    defaults: dict[str, object],
    required: bool = True,
) -> list[str]:
    """One row per key: ``specs`` {key: (type, Spec)}; a key ``defaults`` lacks is required
    (or, not ``required``, one of alternatives)."""
    rows = ["| key | type | default | range | unit | meaning |", "|---|---|---|---|---|---|"]
    for key, (kind, sp) in specs.items():
        default = _value(defaults[key]) if key in defaults else "**required**" if required else ""
        cells = (f"`{prefix}{key}`", kind, default, _range(sp), sp.unit, sp.doc)
        rows.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return [*rows, ""]


def _field_specs(cls: type) -> dict[str, tuple[str, schema.Spec]]:
    """{field: (type, Spec)} of the fields of ``cls`` that carry a Spec."""
    types = schema.field_types(cls)
    return {
        f.name: (types[f.name][0].__name__ + (" or null" if types[f.name][1] else ""), spec_)
        for f in dataclasses.fields(cls)
        if schema.SPEC in f.metadata
        for spec_ in [schema.field_spec(f)]
    }


def study_files_page() -> str:
    """The settings of a study and a dataset file: key, type, default, range, unit, meaning."""
    sweep = file_defaults("sweep")
    axis_specs = {
        key: ("float", schema.spec_of(OperatingPoint, key)) for key in ("position", *FEED_KEYS)
    }
    return "\n".join(
        [
            "# Study and dataset files",
            "",
            "The settings of a study file (`ballscrew-study`, `config/studies/*.yaml`) and a "
            "dataset file (`ballscrew-dataset`, `config/dataset_example.yaml`), generated from "
            "the `schema.param` fields of `ballscrew_ros/study/spec.py` and "
            "`ballscrew_ros/study/dataset_spec.py`. A key left out takes its default from the "
            "shipped `config/study_defaults.yaml`; ξ, a study's backend and a dataset's output "
            "period are the ones the scenarios share. The file format itself (cases, `vary`, "
            "faults, speeds) is in `config/studies/README.md` and the "
            "[fault dataset tutorial](../tutorials/fault-dataset.md).",
            "",
            "## Study: top level",
            "",
            *_setting_rows("", _field_specs(spec.Study), {"backend": DEFAULT_BACKEND}),
            "## Study: `axis`",
            "",
            "One feed key at most: without one the feed is the default screw speed at the "
            "model's `geometry.lead`, so that it follows the lead.",
            "",
            *_setting_rows("axis.", axis_specs, spec.axis_defaults(), required=False),
            "## Study: `sweep`",
            "",
            "`refine` (default "
            f"`{sweep['refine']}`) is a list of finer `{{start, stop, step}}` grids, "
            "`directions` (default "
            f"`[{', '.join(sweep['directions'])}]`) a list of `up`, `down`, each one task.",
            "",
            *_setting_rows(
                "sweep.", {**_field_specs(spec.Grid), **_field_specs(spec.Sweep)}, sweep
            ),
            *_setting_rows(
                "sweep.steady_state.", _field_specs(spec.SteadyState), sweep["steady_state"]
            ),
            "## Study: `time_history`",
            "",
            *_setting_rows(
                "time_history.", _field_specs(spec.TimeHistory), file_defaults("time_history")
            ),
            "## Dataset: top level",
            "",
            *_setting_rows("", _field_specs(dataset_spec.Dataset), dataset_spec.dataset_defaults()),
        ]
    )


class _Captured(Exception):
    def __init__(self, parser: argparse.ArgumentParser) -> None:
        super().__init__(parser.prog)
        self.parser = parser


@contextlib.contextmanager
def _capturing() -> Iterator[None]:
    """While active, the first parse of any ArgumentParser raises _Captured with it."""
    originals = argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args

    def capture(self: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
        raise _Captured(self)

    argparse.ArgumentParser.parse_args = capture  # type: ignore[method-assign]
    argparse.ArgumentParser.parse_known_args = capture  # type: ignore[method-assign]
    try:
        yield
    finally:
        argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args = originals


def command_parser(module: str) -> argparse.ArgumentParser:
    """The parser a console script's ``main`` builds: main runs up to its first parse (each
    main parses before it does anything else but prepare_process()), which hands the parser
    over instead of parsing."""
    main: Callable[[list[str]], int] = importlib.import_module(module).main
    with _capturing(), contextlib.redirect_stdout(io.StringIO()):
        try:
            main([])
        except _Captured as captured:
            return captured.parser
    raise RuntimeError(f"{module}.main returned without parsing its arguments")


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| option | value | default | description |", "|---|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        names = (
            ", ".join(f"`{s}`" for s in action.option_strings)
            or f"`{action.metavar or action.dest}`"
        )
        if action.nargs == 0 or not action.option_strings:
            value = ""
        elif action.choices:
            value = " | ".join(f"`{c}`" for c in action.choices)
        else:
            value = f"`{action.metavar or action.dest.upper()}`"
        default = (
            ""
            if action.default in (None, argparse.SUPPRESS, False, []) or action.required
            else _value(action.default)
        )
        text = parser._get_formatter()._expand_help(action) if action.help else ""
        if action.required and action.option_strings:
            text = f"**required**. {text}"
        rows.append("| " + " | ".join(_cell(c) for c in (names, value, default, text)) + " |")
    return rows


def _parser_section(parser: argparse.ArgumentParser, level: str, text: str) -> list[str]:
    out = [
        f"{level} `{parser.prog}`",
        "",
        _cell(text),
        "",
        "```text",
        parser.format_usage().strip(),
        "```",
        "",
    ]
    if any(
        not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
        for a in parser._actions
    ):
        out += [*_option_rows(parser), ""]
    if parser.epilog:
        out += [_cell(parser.epilog), ""]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            for name, sub in action.choices.items():
                out += _parser_section(sub, level + "#", helps.get(name, ""))
    return out


def cli_page() -> str:
    """Every console script's usage and options, from its parser."""
    out = [
        "# Command-line tools",
        "",
        "Generated from each tool's argparse parser (the same text as `--help`). In a ROS "
        "install each is also `ros2 run ballscrew_ros <name>`; `feed_axis` is "
        "`ballscrew-axis`. Units at the command line are the ones each option names "
        "(mm/min, µm, g at the edges); everything else is SI. Every tool exits 2 with a "
        "message on bad input.",
        "",
    ]
    for module in COMMANDS.values():
        parser = command_parser(module)
        doc = importlib.import_module(module).__doc__ or parser.description or ""
        out += _parser_section(parser, "##", " ".join(doc.split("\n\n")[0].split()))
    return "\n".join(out)


#: site path → the function that writes it
PAGES: dict[str, Callable[[], str]] = {
    "reference/parameters.md": parameters_page,
    "reference/model-parameters.md": model_parameters_page,
    "reference/study-files.md": study_files_page,
    "reference/cli.md": cli_page,
}
