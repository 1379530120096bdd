# SPDX-License-Identifier: Apache-2.0
"""The model's parameter tree: typed dataclasses in SI units, loaded from YAML, validated once.

One source of truth: ``config/ballscrew.yaml`` (shipped as package data) holds the defaults of
MODEL.md §1 and every field of the tree; the dataclasses declare only types, units and ranges
(:mod:`ballscrew_ros.schema`). :func:`load_params` reads the shipped file, applies a user file
and ``dotted.key=value`` overrides, and checks every field against its allowed range. Errors
name the field, the value and the range (:class:`ParameterError`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ballscrew_ros.errors import BallscrewError
from ballscrew_ros.schema import build, check_fields, field_types, flatten, param
from ballscrew_ros.yaml_io import YamlInputError, load_yaml, read_yaml_file

DEFAULT_CONFIG = Path(__file__).resolve().parent / "config" / "ballscrew.yaml"
#: how far inside the screw's ends the nut's ends stay (the soft travel limits) [m]
TRAVEL_MARGIN = 0.01


class ParameterError(BallscrewError, ValueError):
    """A parameter is unknown, of the wrong type, or out of its range."""


#: the masses a machine has [kg] (and moments of inertia [kg m²]): a worktable from a small
#: stage to a heavy gantry; below a gram (1e-3) the shaft's equivalent masses are no machine's
#: and the step's mass matrix loses its precision against the contact stiffness
MIN_MASS = 1e-3
MAX_TABLE_MASS = 1e5


@dataclass(frozen=True)
class Geometry:
    table_mass: float = param(lo=MIN_MASS, hi=MAX_TABLE_MASS, unit="kg", doc="m, worktable + nut")
    lead: float = param(lo=0.0, lo_open=True, hi=0.2, unit="m", doc="P_h")
    screw_length: float = param(lo=0.0, lo_open=True, hi=20.0, unit="m", doc="L")
    pitch_radius: float = param(lo=0.0, lo_open=True, hi=0.5, unit="m", doc="r_p")
    ball_radius: float = param(lo=0.0, lo_open=True, hi=0.05, unit="m", doc="r_b")
    screw_groove_radius: float = param(lo=0.0, lo_open=True, hi=0.05, unit="m", doc="r_s")
    nut_groove_radius: float = param(lo=0.0, lo_open=True, hi=0.05, unit="m", doc="r_n")
    loaded_turns: float = param(lo=0.5, hi=20.0, doc="n_c")
    balls_per_section: int = param(lo=1, hi=2000, doc="N (preload share)")
    contact_angle_deg: float = param(lo=5.0, hi=85.0, unit="deg", doc="alpha0")
    section_spacing_leads: float = param(lo=0.0, hi=100.0, doc="right start - left start, in leads")
    section_start: float = param(lo=-1.0, hi=1.0, unit="m", doc="z_L0 about O2")
    phase_right: float = param(lo=-2 * math.pi, hi=2 * math.pi, unit="rad", doc="phase_R")

    @property
    def alpha0(self) -> float:
        """Initial contact angle α0 [rad]."""
        return math.radians(self.contact_angle_deg)


@dataclass(frozen=True)
class Material:
    youngs_modulus: float = param(lo=1e9, hi=1e13, unit="Pa", doc="E")
    poisson_ratio: float = param(lo=0.0, hi=0.5, lo_open=False, unit="", doc="nu")
    density: float = param(lo=0.0, lo_open=True, hi=30000.0, unit="kg/m^3", doc="rho")


#: the two forms of the preload, of which a parameter tree gives exactly one
PRELOAD_FORMS = ("axial_preload", "interference")


@dataclass(frozen=True)
class Preload:
    """The double-nut position preload, given as the axial force F_p or as the interference δ0
    (the normal approach of every ball at q = 0); exactly one of the two is set."""

    axial_preload: float | None = param(lo=0.0, lo_open=True, hi=1e6, unit="N", doc="F_p")
    interference: float | None = param(
        lo=0.0, lo_open=True, hi=1e-4, unit="m", doc="delta0 (instead of F_p)"
    )


@dataclass(frozen=True)
class Contact:
    hertz_method: str = param(choices=("exact", "hamrock_brewe"))
    stiffness_scale: float = param(
        lo=0.0, lo_open=True, hi=10.0, doc="multiplies the Hertz constant K of every ball"
    )
    slip_factor: float = param(lo=0.5, hi=1.5, doc="scales the ball-centre speed")


@dataclass(frozen=True)
class Recirculation:
    transition_length: float = param(lo=0.0, hi=0.1, unit="m", doc="l_t")
    release: str = param(choices=("own", "neighbour"))


@dataclass(frozen=True)
class Shaft:
    deformable: bool = param()
    diameter: float = param(lo=0.0, lo_open=True, hi=1.0, unit="m", doc="d")
    support: str = param(choices=("fixed_pinned", "pinned_pinned", "fixed_free"))
    masses: str = param(choices=("rayleigh", "given"))
    mass_axial: float = param(lo=MIN_MASS, hi=1e4, unit="kg", doc="m_sz")
    mass_lateral: float = param(lo=MIN_MASS, hi=1e4, unit="kg", doc="m_sx = m_sy")
    inertia_tilt: float = param(lo=MIN_MASS, hi=1e4, unit="kg m^2", doc="J_s")


@dataclass(frozen=True)
class Damping:
    zeta: float = param(lo=0.0, hi=2.0)
    radial_ratio: float = param(lo=0.0, hi=100.0)
    rotational_ratio: float = param(lo=0.0, hi=100.0)


@dataclass(frozen=True)
class Integrator:
    dt: float = param(lo=0.0, lo_open=True, hi=1e-3, unit="s", doc="Newmark step")
    beta: float = param(lo=0.0, lo_open=True, hi=0.5)
    gamma: float = param(lo=0.5, hi=1.0)
    tol_displacement: float = param(lo=0.0, lo_open=True, hi=1e-3, unit="m", doc="Err")
    tol_residual: float = param(lo=0.0, lo_open=True, hi=1e-1)
    max_iterations: int = param(lo=1, hi=1000)
    max_halvings: int = param(lo=0, hi=30)
    tangent_refresh: int = param(lo=0, hi=100000, doc="fast path: keep the Newton factor N steps")


#: the two drive models: the paper's imposed nut travel, or the motor driving through the screw
DRIVE_MODELS = ("kinematic", "servo")


@dataclass(frozen=True)
class Drive:
    """The drive behind the screw (docs/model.md "Drive"): ``kinematic`` imposes the nut travel
    (the paper's assumption); ``servo`` adds the motor rotor and the screw's rotation at the nut
    as DOFs, driven by the motor torque through the coupling and the screw's torsion."""

    model: str = param(choices=DRIVE_MODELS)
    motor_inertia: float = param(lo=0.0, lo_open=True, hi=10.0, unit="kg m^2", doc="J_m")
    coupling_stiffness: float = param(lo=0.0, lo_open=True, hi=1e9, unit="N m/rad", doc="k_c")
    coupling_damping: float = param(lo=0.0, hi=1e6, unit="N m s/rad", doc="c_c")
    torque_limit: float = param(lo=0.0, lo_open=True, hi=1e5, unit="N m", doc="T_max")
    torque_constant: float = param(lo=0.0, lo_open=True, hi=1e3, unit="N m/A", doc="K_t")
    friction_preload_scale: float = param(
        lo=0.0, hi=10.0, doc="preload drag T_p = scale 0.05 tan(λ)^-0.5 F_p P_h/2π; 0 = off"
    )
    friction_rolling: float = param(lo=0.0, hi=0.1, doc="μ of the screw's forward efficiency")
    friction_viscous: float = param(lo=0.0, hi=1e3, unit="N m s/rad", doc="c_v at the motor")
    friction_coulomb: float = param(lo=0.0, hi=1e3, unit="N m", doc="T_c at the motor")
    friction_smoothing: float = param(
        lo=0.0, lo_open=True, hi=1e3, unit="rad/s", doc="ω_ε of tanh(ω/ω_ε) in the friction torques"
    )


#: the largest ball-diameter deviation a ball of a ball screw has (a grade G100's lot spread is
#: 2.5 µm): beyond ±50 µm a ball is no ball of the screw's size class [m]
MAX_BALL_DEVIATION = 5e-5
#: the largest cumulative lead error: ISO 3408-3's coarsest class (T10) allows 210 µm over
#: 1 m; ±1 mm over any screw is a calibration in the wrong unit [m]
MAX_LEAD_ERROR = 1e-3
#: the largest waviness amplitude of a groove: a ground raceway's is 0.01–0.5 µm, a worn or
#: rolled one's a few µm; 20 µm is a groove no ball screw has [m]
MAX_WAVINESS = 2e-5
#: the waviness components a groove takes, each one order, amplitude and phase
WAVINESS_SURFACES = ("screw", "nut")
#: the surfaces a spall lies on, in the order of their codes in imperfections.spall_surface (a
#: ROS parameter holds no list of mappings and the schema's lists are numbers: one code each)
SPALL_SURFACES = ("nut", "screw", "ball")
#: the deepest spall: a flaked raceway's pit is 10–200 µm deep; 1 mm is a broken ball [m]
MAX_SPALL_DEPTH = 1e-3
#: the longest spall along the groove: 20 mm is some three ball diameters, far less than a
#: turn [m]
MAX_SPALL_LENGTH = 2e-2


@dataclass(frozen=True)
class Imperfections:
    """What makes the screw imperfect (docs/model.md "Imperfections"); every default is off,
    the perfect screw. Ball-diameter scatter: an explicit deviation per ball of a circuit, or
    a grade's standard deviation with a seed. Preload loss: a rate per km of nut travel, or a
    schedule (travel, fraction of the preload), from the travel the screw has done before the
    run plus the run's own. Lead error: a table along the screw. Waviness: orders, amplitudes
    and phases of the screw groove and of the nut grooves. Spalls: parallel lists, one entry
    per spall (surface code, depth, length, and where it lies)."""

    ball_diameter_deviation: tuple[float, ...] | None = param(
        lo=-MAX_BALL_DEVIATION,
        hi=MAX_BALL_DEVIATION,
        unit="m",
        sequence=True,
        doc="Δd_i, one per ball of a circuit (each nut section's circuit has these balls)",
    )
    ball_diameter_sigma: float = param(
        lo=0.0, hi=1e-5, unit="m", doc="σ of Δd (a grade: G5 ≈ 1.3e-7); 0 = off"
    )
    seed: int = param(lo=0, hi=2**31 - 1, doc="random seed of the σ draw")
    balls_per_circuit: int = param(
        lo=0,
        hi=10000,
        doc="balls of one circuit (loaded + return) for the σ draw; "
        "0 = the model's ball slots per section",
    )
    preload_loss_per_km: float = param(
        lo=0.0, hi=100.0, unit="1/km", doc="fraction of the preload lost per km of nut travel"
    )
    preload_schedule_km: tuple[float, ...] | None = param(
        lo=0.0, hi=1e6, unit="km", sequence=True, doc="travel of the schedule's points"
    )
    preload_schedule_fraction: tuple[float, ...] | None = param(
        lo=0.0, hi=1.0, sequence=True, doc="preload fraction at each schedule point"
    )
    initial_travel_km: float = param(
        lo=0.0, hi=1e6, unit="km", doc="nut travel the screw has done before the run"
    )
    lead_error_position: tuple[float, ...] | None = param(
        lo=0.0,
        hi=100.0,
        unit="m",
        sequence=True,
        doc="axial positions of the lead-error table, from the fixed end (increasing)",
    )
    lead_error: tuple[float, ...] | None = param(
        lo=-MAX_LEAD_ERROR,
        hi=MAX_LEAD_ERROR,
        unit="m",
        sequence=True,
        doc="cumulative lead (pitch) error e at each position, as a laser calibration gives it",
    )
    screw_waviness_order: tuple[float, ...] | None = param(
        lo=1.0,
        hi=1e4,
        sequence=True,
        doc="lobes per turn k of the screw groove (whole numbers): w = Σ a cos(kφ + p)",
    )
    screw_waviness_amplitude: tuple[float, ...] | None = param(
        lo=0.0,
        hi=MAX_WAVINESS,
        unit="m",
        sequence=True,
        doc="a of each screw-groove order: the surface raised toward the ball by a cos(kφ + p)",
    )
    screw_waviness_phase: tuple[float, ...] | None = param(
        lo=-1e3, hi=1e3, unit="rad", sequence=True, doc="p of each screw-groove order (none: all 0)"
    )
    nut_waviness_order: tuple[float, ...] | None = param(
        lo=1.0, hi=1e4, sequence=True, doc="lobes per turn k of the nut grooves (whole numbers)"
    )
    nut_waviness_amplitude: tuple[float, ...] | None = param(
        lo=0.0, hi=MAX_WAVINESS, unit="m", sequence=True, doc="a of each nut-groove order"
    )
    nut_waviness_phase: tuple[float, ...] | None = param(
        lo=-1e3, hi=1e3, unit="rad", sequence=True, doc="p of each nut-groove order (none: all 0)"
    )
    spall_surface: tuple[float, ...] | None = param(
        lo=0.0,
        hi=len(SPALL_SURFACES) - 1,
        sequence=True,
        doc="the surface of each spall: 0 nut groove, 1 screw groove, 2 ball",
    )
    spall_depth: tuple[float, ...] | None = param(
        lo=0.0, hi=MAX_SPALL_DEPTH, unit="m", sequence=True, doc="D of each spall"
    )
    spall_length: tuple[float, ...] | None = param(
        lo=0.0,
        lo_open=True,
        hi=MAX_SPALL_LENGTH,
        unit="m",
        sequence=True,
        doc="L of each spall, along the groove (ball: along its rolling circle)",
    )
    spall_angle: tuple[float, ...] | None = param(
        lo=-1e3,
        hi=1e3,
        unit="rad",
        sequence=True,
        doc="angle of each spall round the nut (nut) or the screw (screw); unused for a ball "
        "(none: all 0)",
    )
    spall_axial_position: tuple[float, ...] | None = param(
        lo=0.0,
        hi=100.0,
        unit="m",
        sequence=True,
        doc="screw spalls: the position from the fixed end whose turn holds the spall",
    )
    spall_section: tuple[float, ...] | None = param(
        lo=0.0,
        hi=1.0,
        sequence=True,
        doc="nut and ball spalls: the section (0 left, 1 right) whose groove or circuit holds "
        "it (none: all 0)",
    )
    spall_ball: tuple[float, ...] | None = param(
        lo=0.0,
        hi=1e4,
        sequence=True,
        doc="ball spalls: the ball's number in its circuit (imperfections.py, ball identity)",
    )


@dataclass(frozen=True)
class ModelParams:
    """The whole parameter tree of MODEL.md §1 (SI units; names say the unit where not SI)."""

    geometry: Geometry
    material: Material
    preload: Preload
    contact: Contact
    recirculation: Recirculation
    shaft: Shaft
    damping: Damping
    integrator: Integrator
    drive: Drive
    imperfections: Imperfections

    def replace(self, overrides: Mapping[str, Any]) -> ModelParams:
        """A copy with ``{"group.key": value}`` overrides applied and validated."""
        tree = to_dict(self)
        _apply_layer(tree, overrides, "overrides")
        return build_params(tree)


#: the group dataclass of every group name
GROUPS: dict[str, type] = {name: kind for name, (kind, _) in field_types(ModelParams).items()}


def build_params(tree: Any) -> ModelParams:
    """Build and validate a complete parameter tree (every group, every key) from mappings."""
    if not isinstance(tree, Mapping):
        raise ParameterError(f"parameters: expected a mapping, got {type(tree).__name__}")
    unknown = sorted(set(tree) - set(GROUPS), key=str)
    if unknown:
        raise ParameterError(
            f"{unknown[0]}: unknown parameter group (known: {', '.join(sorted(GROUPS))})"
        )
    missing = [name for name in GROUPS if name not in tree]
    if missing:
        raise ParameterError(f"{missing[0]}: missing parameter group")
    params = ModelParams(
        **{name: build(cls, tree[name], name, ParameterError) for name, cls in GROUPS.items()}
    )
    _check_consistency(params)
    return params


@functools.cache
def default_params() -> ModelParams:
    """The shipped defaults (``config/ballscrew.yaml``, which must hold every field)."""
    return build_params(read_yaml(DEFAULT_CONFIG))


def from_dict(tree: Mapping[str, Any]) -> ModelParams:
    """Build and validate a parameter tree from nested mappings (missing keys take the shipped
    defaults)."""
    if not isinstance(tree, Mapping):
        raise ParameterError(f"parameters: expected a mapping, got {type(tree).__name__}")
    merged = to_dict(default_params())
    for name, values in tree.items():
        if name in merged and isinstance(values, Mapping):
            merged[name].update(values)
        else:
            merged[name] = values  # build_params names the unknown group or bad value
    return build_params(merged)


def _check_preload(p: Preload) -> None:
    """Exactly one of the two preload forms."""
    given = [name for name in PRELOAD_FORMS if getattr(p, name) is not None]
    if len(given) != 1:
        raise ParameterError(
            "preload: give either preload.axial_preload (the force F_p, N) or "
            "preload.interference (δ0, m), " + ("not both" if given else "one of them")
        )


def _check_consistency(p: ModelParams) -> None:
    """Relations between fields that single ranges cannot express."""
    _check_preload(p.preload)
    _check_imperfections(p.imperfections)
    g = p.geometry
    if g.screw_groove_radius <= g.ball_radius or g.nut_groove_radius <= g.ball_radius:
        raise ParameterError(
            f"geometry.screw_groove_radius/nut_groove_radius ({g.screw_groove_radius:g}, "
            f"{g.nut_groove_radius:g} m) must exceed geometry.ball_radius ({g.ball_radius:g} m)"
        )
    if g.ball_radius * 2 >= g.pitch_radius:
        raise ParameterError(
            f"geometry.ball_radius = {g.ball_radius:g} m is too large for "
            f"geometry.pitch_radius = {g.pitch_radius:g} m (needs 2 r_b < r_p)"
        )
    if 2 * math.pi * g.pitch_radius < 2 * g.ball_radius * 2:
        raise ParameterError("geometry.pitch_radius: fewer than two balls fit in one turn")
    _check_nut_fits(g)


def _check_imperfections(imp: Imperfections) -> None:
    """One form each of the ball scatter and of the preload loss; the preload schedule's and the
    lead-error table's lists pair up, their first increases; the waviness and spall lists."""
    schedule = _check_table(
        imp,
        "preload_schedule_km",
        "preload_schedule_fraction",
        "the schedule's travel and the preload fraction there",
        "fraction per travel",
        "travel",
    )
    _check_table(
        imp,
        "lead_error_position",
        "lead_error",
        "the positions from the fixed end and the cumulative lead error there",
        "error per position",
        "positions",
    )
    for surface in WAVINESS_SURFACES:
        _check_waviness(imp, surface)
    _check_spalls(imp)
    if imp.ball_diameter_deviation is not None and imp.ball_diameter_sigma > 0.0:
        raise ParameterError(
            "imperfections: give either imperfections.ball_diameter_deviation (one Δd per ball) "
            "or imperfections.ball_diameter_sigma (a grade's σ with a seed), not both"
        )
    if schedule and imp.preload_loss_per_km > 0.0:
        raise ParameterError(
            "imperfections: give either imperfections.preload_loss_per_km (a rate) or the "
            "schedule (preload_schedule_km, preload_schedule_fraction), not both"
        )


def _check_table(imp: Imperfections, x: str, y: str, meaning: str, per: str, x_word: str) -> bool:
    """A table of the two lists imperfections.<x> and <y>: both or neither (``meaning`` says
    what they are), one <y> per <x> point (``per``), the <x> increasing (``x_word``); whether
    it is given."""
    xs, ys = getattr(imp, x), getattr(imp, y)
    if (xs is None) != (ys is None):
        raise ParameterError(f"imperfections.{x} and {y}: give both lists ({meaning}) or neither")
    if xs is None or ys is None:
        return False
    if len(xs) != len(ys):
        raise ParameterError(f"imperfections.{x} has {len(xs)} points, {y} {len(ys)}: one {per}")
    if any(b <= a for a, b in zip(xs, xs[1:])):
        raise ParameterError(f"imperfections.{x} = {list(xs)}: the {x_word} must increase")
    return True


def _check_waviness(imp: Imperfections, surface: str) -> None:
    """A groove's waviness: orders and amplitudes both or neither, phases (if given) one per
    order."""
    name = f"imperfections.{surface}_waviness"
    order, amplitude, phase = (
        getattr(imp, f"{surface}_waviness_{part}") for part in ("order", "amplitude", "phase")
    )
    if (order is None) != (amplitude is None):
        raise ParameterError(
            f"{name}_order and {surface}_waviness_amplitude: give both lists (the waves per turn "
            f"and the amplitude of each) or neither"
        )
    if phase is not None and order is None:
        raise ParameterError(
            f"{name}_phase: the phases of no orders (give {name}_order and "
            f"{surface}_waviness_amplitude)"
        )
    if order is not None and any(k != round(k) for k in order):
        raise ParameterError(
            f"{name}_order = {list(order)}: whole numbers of lobes per turn (a groove's profile "
            f"round the axis repeats every turn)"
        )
    for part, values in (("amplitude", amplitude), ("phase", phase)):
        if values is not None and order is not None and len(values) != len(order):
            raise ParameterError(
                f"{name}_order has {len(order)} orders, {surface}_waviness_{part} "
                f"{len(values)}: one {part} per order"
            )


#: the spall lists beside spall_surface: given, each holds one entry per spall
SPALL_LISTS = ("depth", "length", "angle", "axial_position", "section", "ball")


def _check_spalls(imp: Imperfections) -> None:
    """The spall lists: surface, depth and length given together, every given list one entry
    per spall, whole codes, sections and ball numbers; a screw spall's axial position, a ball
    spall's ball number."""
    surface = imp.spall_surface
    lists = {part: getattr(imp, f"spall_{part}") for part in SPALL_LISTS}
    if surface is None:
        given = [part for part, values in lists.items() if values is not None]
        if given:
            raise ParameterError(
                f"imperfections.spall_{given[0]}: the {given[0]} of no spalls (give "
                f"imperfections.spall_surface, spall_depth and spall_length, one entry per "
                f"spall)"
            )
        return
    for part in ("depth", "length"):
        if lists[part] is None:
            raise ParameterError(
                f"imperfections.spall_{part}: missing (imperfections.spall_surface lists "
                f"{len(surface)} spalls; give one {part} per spall)"
            )
    for part, values in lists.items():
        if values is not None and len(values) != len(surface):
            raise ParameterError(
                f"imperfections.spall_surface lists {len(surface)} spalls, spall_{part} "
                f"{len(values)}: one {part} per spall"
            )
    for part, values in (
        ("surface", surface),
        ("section", lists["section"]),
        ("ball", lists["ball"]),
    ):
        if values is not None and any(v != round(v) for v in values):
            raise ParameterError(
                f"imperfections.spall_{part} = {list(values)}: whole numbers"
                + (" (0 nut, 1 screw, 2 ball)" if part == "surface" else "")
            )
    for code, part in ((1, "axial_position"), (2, "ball")):
        if code in surface and lists[part] is None:
            raise ParameterError(
                f"imperfections.spall_{part}: missing (spall {list(surface).index(code)} lies on "
                f"the {SPALL_SURFACES[code]}, which needs it)"
            )


def nut_half_length(g: Geometry) -> float:
    """How far the nut reaches either side of its centre O2 [m]: the farther end of its two
    loaded sections (section_start, and the right section's end loaded_turns leads after
    its start)."""
    return max(
        abs(g.section_start),
        abs(g.section_start + (g.section_spacing_leads + g.loaded_turns) * g.lead),
    )


def _check_nut_fits(g: Geometry) -> None:
    """The nut, with the travel margin at either end, fits on the screw."""
    need = 2.0 * (nut_half_length(g) + TRAVEL_MARGIN)
    if g.screw_length <= need:
        raise ParameterError(
            f"geometry.screw_length = {g.screw_length:g} m is too short for the nut: its loaded "
            f"sections (geometry.section_start, section_spacing_leads, loaded_turns, lead) and "
            f"{TRAVEL_MARGIN:g} m of travel margin at each end need more than {need:.4g} m"
        )


def to_dict(params: ModelParams) -> dict[str, dict[str, Any]]:
    """The parameter tree as nested plain dicts (YAML- and JSON-ready: a list field's tuple
    becomes a list)."""
    return dataclasses.asdict(params, dict_factory=_plain_dict)


def _plain_dict(items: list[tuple[str, Any]]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in items}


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
            f"{dotted}: unknown parameter (known: {', '.join(sorted(tree[group]))})"
        )
    tree[group][key] = _parse_scalar(value) if isinstance(value, str) else value


def check_typed(overrides: Mapping[str, Any], where: str = "") -> None:
    """``{"group.key": value}`` of a file (a scenario's ``params:``, a study's ``model:``, a
    node's ``-p model.*``) against each field's type and Spec, taken as typed: unlike a
    ``--set`` text, ``"1690"`` is no number and ``"no"`` no bool. The relations between fields
    are checked when the tree is built."""
    for dotted, value in overrides.items():
        group, dot, key = str(dotted).partition(".")
        if not dot or group not in GROUPS:
            raise ParameterError(
                f"{where}{group}: unknown parameter group (known: {', '.join(sorted(GROUPS))})"
            )
        check_fields(
            GROUPS[group], {key: value}, f"{where}{group}.", ParameterError, parse_text=False
        )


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


def load_params(
    path: str | Path | None = None, overrides: Mapping[str, Any] | None = None
) -> ModelParams:
    """Defaults from the shipped YAML, then ``path`` (partial trees allowed), then overrides.

    A file may hold the tree at the top level or under a ``ballscrew:`` key (so one YAML can
    carry both model parameters and a scenario).
    """
    tree = to_dict(default_params())
    if path is not None:
        user = _user_tree(path)
        unknown = sorted(set(user) - set(tree), key=str)
        if unknown:
            raise ParameterError(
                f"{path}: {unknown[0]}: unknown parameter group (known: {', '.join(sorted(tree))})"
            )
        _apply_layer(tree, flatten(user, str(path), ParameterError), str(path))
    _apply_layer(tree, overrides or {}, "overrides")
    return build_params(tree)


def _user_tree(path: str | Path) -> dict[str, Any]:
    """The parameter groups of a user file (top level or under ``ballscrew:``); an empty file
    is an error, not the defaults: a user who names a file means its values to be used."""
    user = read_yaml(path)
    if "ballscrew" in user:
        user = user["ballscrew"]
        if not isinstance(user, Mapping):
            raise ParameterError(f"{path}: ballscrew: expected a mapping of parameter groups")
    if not user:
        raise ParameterError(
            f"{path}: no parameters given (the file is empty); name no file "
            "to run with the defaults"
        )
    return dict(user)


def _apply_layer(tree: dict[str, Any], layer: Mapping[str, Any], source: str) -> None:
    """Set ``{"group.key": value}`` items of one layer (a file, the overrides) on the tree. A
    layer that gives one preload form replaces the form of the layers below it (the shipped
    force, a file's interference); one layer giving both is an error."""
    forms = [k for k in PRELOAD_FORMS if layer.get(f"preload.{k}") is not None]
    if len(forms) > 1:
        raise ParameterError(
            f"{source}: preload: give either preload.axial_preload (the force F_p, N) or "
            "preload.interference (δ0, m), not both"
        )
    for dotted, value in layer.items():
        _set_dotted(tree, dotted, value)
    for other in PRELOAD_FORMS:
        if forms and other != forms[0]:
            tree["preload"][other] = None
