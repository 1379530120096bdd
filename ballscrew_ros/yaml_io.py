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
- bytes that are not UTF-8, with the offset of the first bad byte.

The check is one pass over the parser's events (no tree is built, no recursion), then the
document is loaded with PyYAML's C loader when it is built in (metadata.yaml carries a whole
parameter set), else with the pure-Python SafeLoader. Errors are `YamlInputError` (a
ValueError) whose text names the source and never includes the loaded data.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

MAX_DEPTH = 64  # nested mappings/sequences; the deepest file the package writes has 4

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_OPEN = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
_CLOSE = (yaml.MappingEndEvent, yaml.SequenceEndEvent)


class YamlInputError(ValueError):
    """A YAML text that is malformed, not UTF-8, nested too deeply or uses aliases."""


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
    """`load_yaml` of a file; a missing or unreadable file is a YamlInputError too."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise YamlInputError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    return load_yaml(data, str(path))


def _decode(data: bytes, source: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlInputError(f"{source}: not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                             f"offset {exc.start})") from None


def _check_events(text: str, source: str) -> None:
    depth = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.AliasEvent):
            raise YamlInputError(f"{source}: line {_line(event)}: YAML aliases (*{event.anchor}) "
                                 "are not accepted; write the value out")
        if isinstance(event, _OPEN):
            depth += 1
            if depth > MAX_DEPTH:
                raise YamlInputError(f"{source}: line {_line(event)}: nested more than "
                                     f"{MAX_DEPTH} levels deep")
        elif isinstance(event, _CLOSE):
            depth -= 1


def _line(event: yaml.Event) -> int | str:
    mark = event.start_mark
    return mark.line + 1 if mark is not None else "?"


def short_text(exc: Exception, limit: int = 200) -> str:
    """An exception's text cut to ``limit`` characters (it may quote a huge input)."""
    text = str(exc)
    return text if len(text) <= limit else text[:limit] + " …"
