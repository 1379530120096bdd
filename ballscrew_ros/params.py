"""The model's parameter tree: typed dataclasses in SI units, loaded from YAML, validated once.

One source of truth: ``config/ballscrew.yaml`` (shipped as package data) holds the defaults of
MODEL.md §1; :func:`load_params` reads it, applies a user file and ``dotted.key=value``
overrides, and checks every field against its allowed range. Errors name the field, the value and
the range (:class:`ParameterError`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from ballscrew_ros.yaml_io import YamlInputError, load_yaml, read_yaml_file

DEFAULT_CONFIG = Path(__file__).resolve().parent / "config" / "ballscrew.yaml"


class ParameterError(ValueError):
    """A parameter is unknown, of the wrong type, or out of its range."""


def _spec(lo: float | None = None, hi: float | None = None, *, choices: tuple[str, ...] = (),
          lo_open: bool = False, unit: str = "", doc: str = "",
          optional: bool = False) -> dict[str, Any]:
    """Range metadata for a dataclass field: [lo, hi] (or (lo, hi] with lo_open) or choices;
    ``optional``: a number that may also be null (not given)."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "unit": unit, "doc": doc,
            "optional": optional}


def _f(default: Any, **kw: Any) -> Any:
    return field(default=default, metadata=_spec(**kw))


@dataclass(frozen=True)
class Geometry:
    table_mass: float = _f(58.0, lo=0.0, lo_open=True, unit="kg", doc="m, worktable + nut")
    lead: float = _f(16e-3, lo=0.0, lo_open=True, hi=0.2, unit="m", doc="P_h")
    screw_length: float = _f(1.0, lo=0.0, lo_open=True, hi=20.0, unit="m", doc="L")
    pitch_radius: float = _f(21e-3, lo=0.0, lo_open=True, hi=0.5, unit="m", doc="r_p")
    ball_radius: float = _f(3.57e-3, lo=0.0, lo_open=True, hi=0.05, unit="m", doc="r_b")
    screw_groove_radius: float = _f(3.71e-3, lo=0.0, lo_open=True, hi=0.05, unit="m", doc="r_s")
    nut_groove_radius: float = _f(3.71e-3, lo=0.0, lo_open=True, hi=0.05, unit="m", doc="r_n")
    loaded_turns: float = _f(2.5, lo=0.5, hi=20.0, doc="n_c")
    balls_per_section: int = _f(46, lo=1, hi=2000, doc="N (preload share)")
    contact_angle_deg: float = _f(45.0, lo=5.0, hi=85.0, unit="deg", doc="alpha0")
    section_spacing_leads: float = _f(3.0, lo=0.0, hi=100.0, doc="right start - left start, in leads")
    section_start: float = _f(-0.044, lo=-1.0, hi=1.0, unit="m", doc="z_L0 about O2")
    phase_right: float = _f(0.0, lo=-2 * math.pi, hi=2 * math.pi, unit="rad", doc="phase_R")

    @property
    def alpha0(self) -> float:
        """Initial contact angle α0 [rad]."""
        return math.radians(self.contact_angle_deg)


@dataclass(frozen=True)
class Material:
    youngs_modulus: float = _f(206e9, lo=1e9, hi=1e13, unit="Pa", doc="E")
    poisson_ratio: float = _f(0.3, lo=0.0, hi=0.5, lo_open=False, unit="", doc="nu")
    density: float = _f(7850.0, lo=0.0, lo_open=True, hi=30000.0, unit="kg/m^3", doc="rho")


#: the two forms of the preload, of which a parameter tree gives exactly one
PRELOAD_FORMS = ("axial_preload", "interference")


@dataclass(frozen=True)
class Preload:
    """The double-nut position preload, given as the axial force F_p or as the interference δ0
    (the normal approach of every ball at q = 0); exactly one of the two is set."""

    axial_preload: float | None = _f(1690.0, lo=0.0, lo_open=True, hi=1e6, unit="N", doc="F_p",
                                     optional=True)
    interference: float | None = _f(None, lo=0.0, lo_open=True, hi=1e-4, unit="m",
                                    doc="delta0 (instead of F_p)", optional=True)


@dataclass(frozen=True)
class Contact:
    hertz_method: str = _f("exact", choices=("exact", "hamrock_brewe"))
    stiffness_scale: float = _f(1.0, lo=0.0, lo_open=True, hi=10.0,
                                doc="multiplies the Hertz constant K of every ball")
    slip_factor: float = _f(1.0, lo=0.5, hi=1.5, doc="scales the ball-centre speed")


@dataclass(frozen=True)
class Recirculation:
    transition_length: float = _f(7.14e-3, lo=0.0, hi=0.1, unit="m", doc="l_t")
    release: str = _f("own", choices=("own", "neighbour"))


@dataclass(frozen=True)
class Shaft:
    deformable: bool = _f(True)
    diameter: float = _f(40e-3, lo=0.0, lo_open=True, hi=1.0, unit="m", doc="d")
    support: str = _f("fixed_pinned", choices=("fixed_pinned", "pinned_pinned", "fixed_free"))
    masses: str = _f("rayleigh", choices=("rayleigh", "given"))
    mass_axial: float = _f(6.58, lo=0.0, lo_open=True, hi=1e4, unit="kg", doc="m_sz")
    mass_lateral: float = _f(4.40, lo=0.0, lo_open=True, hi=1e4, unit="kg", doc="m_sx = m_sy")
    inertia_tilt: float = _f(0.0942, lo=0.0, lo_open=True, hi=1e4, unit="kg m^2", doc="J_s")


@dataclass(frozen=True)
class Damping:
    zeta: float = _f(0.05, lo=0.0, hi=2.0)
    radial_ratio: float = _f(1.0, lo=0.0, hi=100.0)
    rotational_ratio: float = _f(0.01, lo=0.0, hi=100.0)


@dataclass(frozen=True)
class Integrator:
    dt: float = _f(1e-6, lo=0.0, lo_open=True, hi=1e-3, unit="s", doc="Newmark step")
    beta: float = _f(0.25, lo=0.0, lo_open=True, hi=0.5)
    gamma: float = _f(0.5, lo=0.5, hi=1.0)
    tol_displacement: float = _f(1e-9, lo=0.0, lo_open=True, hi=1e-3, unit="m", doc="Err")
    tol_residual: float = _f(1e-8, lo=0.0, lo_open=True, hi=1e-1)
    max_iterations: int = _f(25, lo=1, hi=1000)
    max_halvings: int = _f(6, lo=0, hi=30)
    tangent_refresh: int = _f(0, lo=0, hi=100000, doc="fast path: keep the Newton factor N steps")


@dataclass(frozen=True)
class ModelParams:
    """The whole parameter tree of MODEL.md §1 (SI units; names say the unit where not SI)."""

    geometry: Geometry = field(default_factory=Geometry)
    material: Material = field(default_factory=Material)
    preload: Preload = field(default_factory=Preload)
    contact: Contact = field(default_factory=Contact)
    recirculation: Recirculation = field(default_factory=Recirculation)
    shaft: Shaft = field(default_factory=Shaft)
    damping: Damping = field(default_factory=Damping)
    integrator: Integrator = field(default_factory=Integrator)

    def replace(self, overrides: Mapping[str, Any]) -> "ModelParams":
        """A copy with ``{"group.key": value}`` overrides applied and validated."""
        tree = to_dict(self)
        _apply_layer(tree, overrides, "overrides")
        return from_dict(tree)


def _check_value(where: str, f: dataclasses.Field[Any], value: Any) -> Any:
    """Coerce ``value`` to the field's type and check its range; raise ParameterError."""
    meta = f.metadata
    default = f.default
    if meta["optional"] and value is None:
        return None
    if default is None:
        default = 0.0            # an optional number: checked as a float
    if isinstance(default, bool):
        if isinstance(value, str) and value.lower() in ("true", "false"):
            value = value.lower() == "true"
        if not isinstance(value, bool):
            raise ParameterError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ParameterError(
                f"{where}: {value!r} is not one of {', '.join(meta['choices'])}")
        return value
    if isinstance(value, str):
        try:
            value = float(value) if isinstance(default, float) else int(value)
        except ValueError:
            raise ParameterError(f"{where}: expected a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}: expected a number, got {value!r}")
    if isinstance(default, int):
        if float(value) != int(value):
            raise ParameterError(f"{where}: expected a whole number, got {value!r}")
        value = int(value)
    else:
        value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{where}: {value!r} is not finite")
    lo, hi, lo_open = meta["lo"], meta["hi"], meta["lo_open"]
    unit = f" {meta['unit']}" if meta["unit"] else ""
    bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
    bad_hi = hi is not None and value > hi
    if bad_lo or bad_hi:
        left = "(" if lo_open else "["
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ParameterError(
            f"{where} = {value:g}{unit} is out of range {left}{lo_s}, {hi_s}]{unit}")
    return value


def _group_from_dict(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    if not isinstance(data, Mapping):
        raise ParameterError(f"{prefix}: expected a mapping of parameters, got {data!r}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ParameterError(
            f"{prefix}.{unknown[0]}: unknown parameter (known: {', '.join(sorted(known))})")
    values = {name: _check_value(f"{prefix}.{name}", f, data[name])
              for name, f in known.items() if name in data}
    return cls(**values)


def from_dict(tree: Mapping[str, Any]) -> ModelParams:
    """Build and validate a parameter tree from nested mappings (missing keys take defaults)."""
    if not isinstance(tree, Mapping):
        raise ParameterError(f"parameters: expected a mapping, got {type(tree).__name__}")
    groups = {f.name: f for f in fields(ModelParams)}
    unknown = sorted(set(tree) - set(groups))
    if unknown:
        raise ParameterError(
            f"{unknown[0]}: unknown parameter group (known: {', '.join(sorted(groups))})")
    params = ModelParams(**{
        name: _group_from_dict(f.default_factory, tree[name], name)  # type: ignore[misc]
        for name, f in groups.items() if name in tree})
    _check_consistency(params)
    return params


def _check_preload(p: Preload) -> None:
    """Exactly one of the two preload forms."""
    given = [name for name in PRELOAD_FORMS if getattr(p, name) is not None]
    if len(given) != 1:
        raise ParameterError(
            "preload: give either preload.axial_preload (the force F_p, N) or "
            "preload.interference (δ0, m), " + ("not both" if given else "one of them"))


def _check_consistency(p: ModelParams) -> None:
    """Relations between fields that single ranges cannot express."""
    _check_preload(p.preload)
    g = p.geometry
    if g.screw_groove_radius <= g.ball_radius or g.nut_groove_radius <= g.ball_radius:
        raise ParameterError(
            f"geometry.screw_groove_radius/nut_groove_radius ({g.screw_groove_radius:g}, "
            f"{g.nut_groove_radius:g} m) must exceed geometry.ball_radius ({g.ball_radius:g} m)")
    if g.ball_radius * 2 >= g.pitch_radius:
        raise ParameterError(
            f"geometry.ball_radius = {g.ball_radius:g} m is too large for "
            f"geometry.pitch_radius = {g.pitch_radius:g} m (needs 2 r_b < r_p)")
    if 2 * math.pi * g.pitch_radius < 2 * g.ball_radius * 2:
        raise ParameterError("geometry.pitch_radius: fewer than two balls fit in one turn")


def to_dict(params: ModelParams) -> dict[str, dict[str, Any]]:
    """The parameter tree as nested plain dicts (YAML- and JSON-ready)."""
    return dataclasses.asdict(params)


def _parse_scalar(text: str) -> Any:
    """A ``--set`` value: YAML scalar syntax (numbers, true/false, words)."""
    try:
        return load_yaml(text, "--set")
    except YamlInputError:
        return text


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    if len(parts) != 2:
        raise ParameterError(f"{dotted}: expected group.key (for example preload.axial_preload)")
    group, key = parts
    if group not in tree:
        raise ParameterError(f"{group}: unknown parameter group (known: {', '.join(sorted(tree))})")
    if key not in tree[group]:
        raise ParameterError(
            f"{dotted}: unknown parameter (known: {', '.join(sorted(tree[group]))})")
    tree[group][key] = _parse_scalar(value) if isinstance(value, str) else value


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["preload.axial_preload=2000", …]`` → ``{"preload.axial_preload": "2000", …}``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--set {item!r}: expected dotted.key=value")
        out[key.strip()] = value.strip()
    return out


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; a missing, unreadable or malformed file is a ParameterError."""
    path = Path(path)
    try:
        data = read_yaml_file(path)
    except YamlInputError as exc:
        raise ParameterError(str(exc)) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterError(f"{path}: expected a mapping at the top level")
    return data


def load_params(path: str | Path | None = None,
                overrides: Mapping[str, Any] | None = None) -> ModelParams:
    """Defaults from the shipped YAML, then ``path`` (partial trees allowed), then overrides.

    A file may hold the tree at the top level or under a ``ballscrew:`` key (so one YAML can
    carry both model parameters and a scenario).
    """
    tree = to_dict(from_dict(read_yaml(DEFAULT_CONFIG)))
    if path is not None:
        user = read_yaml(path)
        user = user.get("ballscrew", user) if "ballscrew" in user else user
        flat: dict[str, Any] = {}
        for group, values in user.items():
            if group not in tree:
                raise ParameterError(
                    f"{path}: {group}: unknown parameter group (known: {', '.join(sorted(tree))})")
            if not isinstance(values, dict):
                raise ParameterError(f"{path}: {group}: expected a mapping of parameters")
            flat.update({f"{group}.{key}": value for key, value in values.items()})
        _apply_layer(tree, flat, str(path))
    _apply_layer(tree, overrides or {}, "overrides")
    return from_dict(tree)


def _apply_layer(tree: dict[str, Any], layer: Mapping[str, Any], source: str) -> None:
    """Set ``{"group.key": value}`` items of one layer (a file, the overrides) on the tree. A
    layer that gives one preload form replaces the form of the layers below it (the shipped
    force, a file's interference); one layer giving both is an error."""
    forms = [k for k in PRELOAD_FORMS if layer.get(f"preload.{k}") is not None]
    if len(forms) > 1:
        raise ParameterError(
            f"{source}: preload: give either preload.axial_preload (the force F_p, N) or "
            "preload.interference (δ0, m), not both")
    for dotted, value in layer.items():
        _set_dotted(tree, dotted, value)
    for other in PRELOAD_FORMS:
        if forms and other != forms[0]:
            tree["preload"][other] = None
