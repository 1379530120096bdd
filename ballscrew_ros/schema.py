# SPDX-License-Identifier: Apache-2.0
"""The one schema layer of the files a user writes: typed dataclasses whose fields carry their
unit and allowed range as metadata, one validator that reads that metadata, one dotted-key
flattener.

Plain dataclasses rather than pydantic: the trees are small and flat (groups of scalars), the
checks are ranges and choices, and the error text is the package's own (field, value, allowed
range, unit), so one generic checker of ~80 lines does what a new dependency would, without a
rosdep key and with the frozen dataclasses the physics already passes around.

A field is declared with :func:`param` (no default: defaults live in the shipped YAML) and
checked by :func:`build` (a whole group from a mapping), :func:`check_fields` (the keys a file
gives of a group: the top level of a scenario file), :func:`check_value` (one value against
a Spec: the feed_axis node's parameters, node_settings.py) or :func:`check_number` (one number,
for the hand-made sections of the study and scenario files and the words of a part program).
Every check raises the error class the caller names, so a parameter file says ParameterError, a
study file StudyError and a part program ProgramError.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Spec:
    """The allowed values of one field: [lo, hi] (an end left out with lo_open, hi_open), or
    choices; ``zero_off``: 0 too (a setting whose 0 means off, with a smallest useful value
    above it)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    zero_off: bool = False
    choices: tuple[str, ...] = ()
    unit: str = ""
    doc: str = ""
    #: a list of any length ≥ 1 of numbers, each in [lo, hi] (not the x, y, z of a vector)
    sequence: bool = False


SPEC = "schema"  # the metadata key of a field's Spec


def param(
    lo: float | None = None,
    hi: float | None = None,
    *,
    default: Any = dataclasses.MISSING,
    **kw: Any,
) -> Any:
    """A dataclass field with its Spec: required (its default comes from a shipped YAML file)
    unless ``default`` is given (a value that is no setting, such as the zero load)."""
    return dataclasses.field(default=default, metadata={SPEC: Spec(lo, hi, **kw)})


def spec_field(spec: Spec) -> Any:
    """A required dataclass field checked by ``spec``: a key that takes another class's
    setting as it is (a scenario's ``dt`` is the integrator's)."""
    return dataclasses.field(metadata={SPEC: spec})


def field_spec(f: dataclasses.Field[Any]) -> Spec:
    spec: Spec = f.metadata.get(SPEC, Spec())  # metadata is a mapping of Any
    return spec


def spec_of(cls: type, name: str) -> Spec:
    """The Spec of field ``name`` of the dataclass ``cls``."""
    return field_spec(next(f for f in dataclasses.fields(cls) if f.name == name))


@functools.cache
def field_types(cls: type) -> dict[str, tuple[type, bool]]:
    """``{name: (scalar type, may be None)}`` of a dataclass, from its annotations."""
    out = {}
    for name, hint in typing.get_type_hints(cls).items():
        args = typing.get_args(hint) if isinstance(hint, types.UnionType) else ()
        optional = type(None) in args
        scalar = next((a for a in args if a is not type(None)), hint) if args else hint
        out[name] = (typing.get_origin(scalar) or scalar, optional)  # tuple[float, ...]: tuple
    return out


def _text_number(where: str, text: str, whole: bool, error: type[ValueError]) -> float:
    """A number written as text (a ``--set`` value, a G-code LOAD word) in ASCII digits only:
    Python's int() and float() also read other scripts' digits, full-width ones and ``1_000``,
    so `(LOAD Z=٥٠٠٠)` from a pasted or converted text put 5000 N on the table, although the
    program's own words refuse such digits, as a CNC does."""
    try:
        if not text.isascii() or "_" in text:
            raise ValueError(text)
        return int(text) if whole else float(text)
    except ValueError:
        raise error(f"{where}: expected a number, got {text!r}") from None


def check_number(
    where: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    whole: bool = False,
    unit: str = "",
    parse_text: bool = False,
    error: type[ValueError] = ValueError,
    zero_off: bool = False,
) -> float:
    """``value`` as a finite number in range, else ``error`` naming where, value and range.
    ``parse_text``: a string is read as a number (a ``--set`` value); ``zero_off``: 0 is
    allowed too (Spec.zero_off)."""
    if parse_text and isinstance(value, str):
        value = _text_number(where, value, whole, error)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(f"{where}: expected a number, got {value!r}")
    if whole and math.isfinite(value) and float(value) != int(value):
        raise error(f"{where}: expected a whole number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise error(f"{where}: {value!r} is not finite")
    unit = f" {unit}" if unit else ""
    if zero_off and number == 0.0:
        return number
    if (lo is not None and (number <= lo if lo_open else number < lo)) or (
        hi is not None and (number >= hi if hi_open else number > hi)
    ):
        left, right = "(" if lo_open else "[", ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        off = "0 (off) or " if zero_off else ""
        raise error(
            f"{where} = {number:g}{unit} is out of range {off}{left}{lo_s}, {hi_s}{right}{unit}"
        )
    return number


def check_spec(
    where: str,
    value: Any,
    spec: Spec,
    error: type[ValueError] = ValueError,
    whole: bool = False,
    parse_text: bool = False,
) -> float:
    """:func:`check_number` against the range and unit of ``spec``."""
    return check_number(
        where,
        value,
        spec.lo,
        spec.hi,
        lo_open=spec.lo_open,
        hi_open=spec.hi_open,
        whole=whole,
        unit=spec.unit,
        parse_text=parse_text,
        error=error,
        zero_off=spec.zero_off,
    )


def check_choice(
    where: str, value: Any, choices: tuple[str, ...], error: type[ValueError] = ValueError
) -> str:
    if not isinstance(value, str) or value not in choices:
        raise error(f"{where}: {value!r} is not one of {', '.join(choices)}")
    return value


def check_vector3(
    where: str, value: Any, spec: Spec, error: type[ValueError] = ValueError
) -> tuple[float, float, float]:
    """Three finite numbers (x, y, z), each in ``spec``'s range; ``error`` names the component.
    Any ordered collection is taken (a list, a tuple, the array.array rclpy gives for a
    DOUBLE_ARRAY, a numpy array) but a text, which is not iterated ("500" is not (5, 0, 0)),
    a mapping or a set; each component is a number, not a bool (check_number)."""
    if isinstance(value, (str, bytes, Mapping, set, frozenset)) or not isinstance(
        value, Collection
    ):
        raise error(f"{where}: expected 3 numbers [x, y, z], got {value!r}")
    if len(value) != 3:
        raise error(f"{where}: expected 3 numbers [x, y, z], got {len(value)}")
    x, y, z = (check_spec(f"{where}[{axis}]", v, spec, error) for axis, v in zip("xyz", value))
    return (x, y, z)


def check_sequence(
    where: str, value: Any, spec: Spec, error: type[ValueError] = ValueError
) -> tuple[float, ...]:
    """One or more finite numbers, each in ``spec``'s range; ``error`` names the entry. Any
    ordered collection (a YAML list, the array.array rclpy gives for a DOUBLE_ARRAY) but a
    text, a mapping or a set."""
    if (
        isinstance(value, (str, bytes, Mapping, set, frozenset))
        or not isinstance(value, Collection)
        or len(value) == 0
    ):
        raise error(f"{where}: expected a list of numbers, got {value!r}")
    return tuple(check_spec(f"{where}[{i}]", v, spec, error) for i, v in enumerate(value))


def check_value(
    where: str,
    kind: type,
    spec: Spec,
    value: Any,
    error: type[ValueError],
    optional: bool = False,
    parse_text: bool = True,
) -> Any:
    """One value of type ``kind`` (bool, int, float, str, or list/tuple: three numbers x, y, z)
    checked against ``spec`` and coerced to ``kind``. ``parse_text``: a text is read as the
    number or true/false it spells (a ``--set`` value)."""
    if optional and value is None:
        return None
    if kind is bool:
        if parse_text and isinstance(value, str) and value.lower() in ("true", "false"):
            value = value.lower() == "true"
        if not isinstance(value, bool):
            raise error(f"{where}: expected true or false, got {value!r}")
        return value
    if kind is str:
        if spec.choices:
            return check_choice(where, value, spec.choices, error)
        if not isinstance(value, str):
            raise error(f"{where}: expected a string, got {value!r}")
        return value
    if spec.sequence:
        return check_sequence(where, value, spec, error)
    if kind is list or kind is tuple:
        return check_vector3(where, value, spec, error)
    number = check_spec(where, value, spec, error, whole=kind is int, parse_text=parse_text)
    return int(number) if kind is int else number


def check_fields(
    cls: type,
    data: Mapping[str, Any],
    where: str,
    error: type[ValueError],
    parse_text: bool = True,
    what: str = "parameter",
) -> dict[str, Any]:
    """The fields of the dataclass ``cls`` that ``data`` gives, each coerced to its type and
    range-checked (a key that is no field is an error); a message names ``where`` + the key.
    ``parse_text``: as in :func:`check_value` (a ``--set`` text); a file's value is taken as
    it is typed."""
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(known), key=str)
    if unknown:
        raise error(f"{where}{unknown[0]}: unknown {what} (known: {', '.join(sorted(known))})")
    kinds = field_types(cls)
    return {
        name: check_value(
            f"{where}{name}",
            kinds[name][0],
            field_spec(known[name]),
            value,
            error,
            kinds[name][1],
            parse_text,
        )
        for name, value in data.items()
    }


def build(cls: type, data: Any, prefix: str, error: type[ValueError]) -> Any:
    """An instance of the dataclass ``cls`` from a mapping holding every one of its fields."""
    if not isinstance(data, Mapping):
        raise error(f"{prefix}: expected a mapping of parameters, got {data!r}")
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in data]
    values = check_fields(cls, data, f"{prefix}.", error)
    if missing:
        raise error(f"{prefix}.{missing[0]}: missing")
    return cls(**values)


def flatten(
    tree: Mapping[str, Any],
    where: str,
    error: type[ValueError] = ValueError,
    dotted_ok: bool = False,
) -> dict[str, Any]:
    """``{group: {key: value}}`` → ``{"group.key": value}``. A value that is not a mapping is an
    error, or with ``dotted_ok`` a key already written as ``group.key``."""
    out: dict[str, Any] = {}
    for group, values in tree.items():
        if isinstance(values, Mapping):
            out.update({f"{group}.{key}": value for key, value in values.items()})
        elif dotted_ok:
            out[str(group)] = values
        else:
            raise error(f"{where}: {group}: expected a mapping of parameters")
    return out
