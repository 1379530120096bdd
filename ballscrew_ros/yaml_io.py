# SPDX-License-Identifier: Apache-2.0
"""The one YAML loader of the package: every parameter, scenario, study and metadata.yaml file
(and every YAML string inside a bag) is read through `load_yaml` / `read_yaml_file`.

What it refuses, and why:

- aliases (`*name`): PyYAML shares an aliased node, so a 500-byte file of nested aliases ("a
  billion laughs") loads quickly but expands to gigabytes as soon as anything walks or prints
  the tree (a validator, an error message, `str()`). None of the files this package reads
  needs them (rosbag2 never writes them), so they are refused outright rather than counted;
  the message names the line. Anchors without aliases are harmless and pass.
- nesting deeper than `MAX_DEPTH` levels: the composer and every validator recurse, so a file
  of 1000 `[` would otherwise end in RecursionError.
- a key given twice in one mapping: PyYAML keeps the last silently, so a file that sets
  `preload.axial_preload` twice runs with a value its reader may not have seen; the message
  names both lines.
- bytes that are not UTF-8, with the offset of the first bad byte.
- a path that is not a regular file (`/dev/zero`, a FIFO, a directory) or that is larger than
  `MAX_YAML_BYTES`, before a byte is parsed (file_input.py: the read itself is bounded).

The check is one pass over the parser's events (no tree is built, no recursion), then the
document is loaded with PyYAML's C loader when it is built in (metadata.yaml carries a whole
parameter set), else with the pure-Python SafeLoader, both reading ``1e-5`` as a float (YAML
1.2; YAML 1.1 makes it a string). Errors are `YamlInputError` (a
ValueError) whose text names the source and never includes the loaded data.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.file_input import MAX_YAML_BYTES, read_regular

MAX_DEPTH = 64  # nested mappings/sequences; the deepest file the package writes has 4


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """The safe loader with YAML 1.2's floats: PyYAML follows YAML 1.1, where ``1e-5`` (no
    dot) is a string, while every person and rcl's params parser read it as 1e-05."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)
_OPEN = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
_CLOSE = (yaml.MappingEndEvent, yaml.SequenceEndEvent)


class YamlInputError(BallscrewError, ValueError):
    """A YAML text that is malformed, not UTF-8, nested too deeply, uses aliases or gives a
    key twice; or a file that is not a regular one or too large."""


def load_yaml(text: str | bytes, source: str) -> Any:
    """The document in ``text`` (None when empty); YamlInputError naming ``source`` and line."""
    if isinstance(text, bytes):
        text = _decode(text, source)
    try:
        _check_events(text, source)
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise YamlInputError(f"{source}: not valid YAML{where}: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise YamlInputError(f"{source}: not valid YAML ({short_text(exc)})") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        if isinstance(exc, YamlInputError):
            raise
        raise YamlInputError(f"{source}: a value cannot be converted ({short_text(exc)})") from None


def read_yaml_file(path: str | os.PathLike[str]) -> Any:
    """`load_yaml` of a file; a missing, unreadable, non-regular or too large file (over
    MAX_YAML_BYTES) is a YamlInputError too."""
    path = Path(path)
    return load_yaml(read_regular(path, MAX_YAML_BYTES, "YAML file", YamlInputError), str(path))


def _decode(data: bytes, source: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlInputError(
            f"{source}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None


class _Mapping:
    """An open mapping of the event pass: the scalar keys seen (with their lines) and whether
    the next node is a key."""

    def __init__(self) -> None:
        self.keys: dict[tuple[str | None, str, bool], int | str] = {}
        self.at_key = True


def _check_events(text: str, source: str) -> None:
    open_nodes: list[_Mapping | None] = []  # one entry per open collection (None: a sequence)
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.AliasEvent):
            raise YamlInputError(
                f"{source}: line {_line(event)}: YAML aliases (*{event.anchor}) "
                "are not accepted; write the value out"
            )
        if isinstance(event, _CLOSE):
            open_nodes.pop()
            continue
        if not isinstance(event, (*_OPEN, yaml.ScalarEvent)):
            continue
        parent = open_nodes[-1] if open_nodes else None
        if parent is not None:
            if parent.at_key and isinstance(event, yaml.ScalarEvent):
                _check_new_key(parent, event, source)
            parent.at_key = not parent.at_key
        if isinstance(event, _OPEN):
            open_nodes.append(_Mapping() if isinstance(event, yaml.MappingStartEvent) else None)
            if len(open_nodes) > MAX_DEPTH:
                raise YamlInputError(
                    f"{source}: line {_line(event)}: nested more than {MAX_DEPTH} levels deep"
                )


def _check_new_key(mapping: _Mapping, event: yaml.ScalarEvent, source: str) -> None:
    """YamlInputError if the key ``event`` is already in ``mapping`` (a plain ``1`` and a
    quoted ``'1'`` are different keys, as the loader sees them)."""
    key = (event.tag, event.value, event.implicit[0])  # implicit[0]: a plain scalar
    first = mapping.keys.get(key)
    mapping.keys[key] = _line(event)
    if first is not None:
        raise YamlInputError(
            f"{source}: line {_line(event)}: key {short_text(event.value, 60)!r} "
            f"is given twice in one mapping (first at line {first})"
        )


def _line(event: yaml.Event) -> int | str:
    mark = event.start_mark
    return mark.line + 1 if mark is not None else "?"


def short_text(exc: Exception, limit: int = 200) -> str:
    """An exception's text cut to ``limit`` characters (it may quote a huge input)."""
    text = str(exc)
    return text if len(text) <= limit else text[:limit] + " …"
