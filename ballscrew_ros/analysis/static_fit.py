# SPDX-License-Identifier: Apache-2.0
"""The contact-stiffness scale and the preload from a static load–deflection test (issue 13).

A known axial force on the worktable, its displacement read with a dial gauge or a laser, at
several loads (and perhaps several preload settings): :func:`fit_static` finds
``contact.stiffness_scale`` and the preload (the interference δ0, or the force F_p) by least
squares on the static model (solvers/static.py), with each row's zero offset of its group as
further unknowns when only differences were measured. SI inside; µm at the edges (the CSV's
``z_um`` and the residual table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.optimize

from ballscrew_ros.analysis.fitting import Fitted, Identifiability, correlation, covariance
from ballscrew_ros.analysis.loaders import read_text_table, refuse_repeated_names
from ballscrew_ros.analysis.signals import AnalysisError
from ballscrew_ros.model.build import (
    DOF_NAMES,
    STATIC_RATING_PRESSURE,
    Model,
    build_model,
    with_contact,
)
from ballscrew_ros.model.contact import ball_frames, contact_state
from ballscrew_ros.model.dynamics import DampingCoefficients, axis_matrices
from ballscrew_ros.operating_point import DEFAULT_POSITION
from ballscrew_ros.params import ModelParams, ParameterError
from ballscrew_ros.solvers.errors import ConvergenceError
from ballscrew_ros.solvers.static import static_equilibrium

#: the worktable's axial DOF: what the gauge reads
Z_W = DOF_NAMES.index("z_w")
#: columns of a load–deflection table; the first two are required
COLUMNS = ("force_n", "z_um", "position", "preload_factor", "group")
#: preload forms a fit can move: the interference δ0 [m] or the axial force F_p [N]
PRELOAD_AS = {"interference": "preload.interference", "force": "preload.axial_preload"}
#: relative finite-difference step of the fit's Jacobian (on ln s, ln P)
DIFF_STEP = 1e-5
#: smallest singular value, relative to the largest, of the column-scaled Jacobian that still
#: counts as identified
RANK_TOLERANCE = 1e-6
#: below this change of the rows [µm] per unit change of an unknown (ln s, ln P, an offset in
#: µm) the rows do not depend on it (the static solution resolves 1e-6 µm)
MIN_SENSITIVITY_UM = 1e-4
#: what the rows identify, and why not
ROWS_IDENTIFIABILITY = Identifiability(
    min_sensitivity=MIN_SENSITIVITY_UM,
    min_singular_ratio=RANK_TOLERANCE,
    insensitive="the rows do not depend on it (e.g. every force is zero)",
    degenerate="the rows determine only {rank} combination(s) of them (e.g. every row at one "
    "load without a preload change: measure at several loads)",
)
#: fitted parameters this strongly correlated cannot be told apart by the rows
MAX_CORRELATION = 0.9999
#: ... and this strongly, only poorly: the fit is given, with a warning
WEAK_CORRELATION = 0.999


@dataclass(frozen=True)
class LoadTest:
    """Measured rows (SI): force on the worktable along +z [N], worktable displacement along
    +z [m], nut position ξ, preload factor and the zero-offset group of each row (−1: none)."""

    force: np.ndarray
    z: np.ndarray
    position: np.ndarray
    preload_factor: np.ndarray
    group: np.ndarray
    group_names: tuple[str, ...]
    source: str

    @property
    def rows(self) -> int:
        return int(self.force.size)


def read_load_test(
    path: str | Path, position: float = DEFAULT_POSITION, relative: bool = False
) -> LoadTest:
    """A CSV/TSV with a header naming ``force_n`` and ``z_um`` (required), ``position`` (ξ;
    default ``position``), ``preload_factor`` (default 1) and ``group`` (text; rows of one group
    share an unknown zero offset). ``relative`` puts every row in one group. Every problem is an
    AnalysisError naming the file, row and column. The comment lines and the delimiter follow
    loaders.read_table's rules (loaders.read_text_table reads it: the group column is text)."""
    path = Path(path)
    table = read_text_table(path, "load-deflection table", AnalysisError)
    names = [c.strip().lower() for c in table[0]]
    # a column named twice took two cells per row into one list: an IndexError traceback
    refuse_repeated_names(names, path.name, AnalysisError)
    missing = [c for c in COLUMNS[:2] if c not in names]
    if missing:
        raise AnalysisError(
            f"{path.name}: missing column {missing[0]!r} (the header must name "
            f"{', '.join(COLUMNS[:2])}; optional {', '.join(COLUMNS[2:])}; "
            f"found {', '.join(names) or 'none'})"
        )
    unknown = [c for c in names if c not in COLUMNS]
    if unknown:
        raise AnalysisError(
            f"{path.name}: unknown column {unknown[0]!r} (known: {', '.join(COLUMNS)})"
        )
    body = table[1:]
    if not body:
        raise AnalysisError(f"{path.name}: a header but no data rows")
    cols: dict[str, list[Any]] = {c: [] for c in names}
    for r, row in enumerate(body, start=1):
        if len(row) != len(names):
            raise AnalysisError(
                f"{path.name}: data row {r} has {len(row)} fields, the header {len(names)}"
            )
        for name, cell in zip(names, row):
            cols[name].append(
                cell.strip()
                if name == "group"
                else _number(cell, f"{path.name}: data row {r}, column {name!r}")
            )
    force = np.array(cols["force_n"])
    z = np.array(cols["z_um"]) * 1e-6
    xi = np.array(cols.get("position", [position] * len(body)), dtype=float)
    factor = np.array(cols.get("preload_factor", [1.0] * len(body)), dtype=float)
    for r in range(len(body)):
        where = f"{path.name}: data row {r + 1}"
        if not 0.0 < xi[r] < 1.0:
            raise AnalysisError(f"{where}: position (ξ) = {xi[r]:g} is out of range (0, 1)")
        if not factor[r] > 0.0:
            raise AnalysisError(f"{where}: preload_factor = {factor[r]:g} must be > 0")
    labels = ["all"] * len(body) if relative else cols.get("group")
    if labels is None:
        return LoadTest(force, z, xi, factor, np.full(len(body), -1), (), path.name)
    names_seen = tuple(dict.fromkeys(labels))
    if "" in names_seen:
        r = labels.index("")
        raise AnalysisError(
            f"{path.name}: data row {r + 1}: empty group (give every row a "
            "group, or leave the column out)"
        )
    group = np.array([names_seen.index(g) for g in labels])
    return LoadTest(force, z, xi, factor, group, names_seen, path.name)


def _number(cell: str, where: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise AnalysisError(f"{where}: {cell.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise AnalysisError(f"{where}: {value!r} is not finite")
    return value


# -- the model of one row ----------------------------------------------------------------------


@dataclass(frozen=True)
class StaticModel:
    """The static model with its contact parameters free: z_w of each row for a stiffness
    scale and a preload (in the fit's form), the row's preload factor applied."""

    base: Model
    preload_as: str

    def params_for(self, scale: float, preload: float, factor: float = 1.0) -> ModelParams:
        """The parameters of one row: the preload force times ``factor``, i.e. F_p·f, or δ0·f^(2/3)
        when the preload is the interference (Q ∝ δ^{3/2}, so both give one model)."""
        value = preload * (factor if self.preload_as == "force" else factor ** (2.0 / 3.0))
        return self.base.params.replace(
            {"contact.stiffness_scale": scale, PRELOAD_AS[self.preload_as]: value}
        )

    def solve_rows(
        self, test: LoadTest, scale: float, preload: float, q_start: np.ndarray | None = None
    ) -> np.ndarray:
        """q of every row (rows × 8; ball phase 0), the static equilibrium under its force;
        ``q_start`` (a previous solution) only speeds the Newton iterations up."""
        q = np.empty((test.rows, len(DOF_NAMES)))
        models: dict[float, Model] = {}
        for r in range(test.rows):
            start = None if q_start is None else q_start[r]
            q[r] = self.row_state(test, r, scale, preload, models, start)[0]
        return q

    def row_state(
        self,
        test: LoadTest,
        r: int,
        scale: float,
        preload: float,
        models: dict[float, Model] | None = None,
        q_start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Model]:
        """(q, model) of row r, the nut at the row's ξ (where the lead error is read: the
        centre nut_position(test, r)); ``models`` caches the model per preload factor."""
        f = float(test.preload_factor[r])
        models = {} if models is None else models
        if f not in models:
            models[f] = with_contact(self.base, self.params_for(scale, preload, f))
        model = models[f]
        matrices = axis_matrices(model, float(test.position[r]), DampingCoefficients(0, 0, 0))
        external = np.zeros(len(DOF_NAMES))
        external[Z_W] = test.force[r]
        return static_equilibrium(
            model, matrices, external, q_start=q_start, nut_position=nut_position(test, r, model)
        ).q, model


def nut_position(test: LoadTest, r: int, model: Model) -> float:
    """The nut centre of row r from the fixed end [m]: ξ L."""
    return float(test.position[r]) * model.params.geometry.screw_length


def check_range(static: StaticModel, test: LoadTest, scale: float, preload: float) -> None:
    """Every row's static equilibrium converges and keeps each ball below the load at which
    the Hertz pressure reaches the static load rating's (the elastic model's range)."""
    for r in range(test.rows):
        where = f"{test.source}: data row {r + 1} (force_n = {test.force[r]:g} N)"
        try:
            q, model = static.row_state(test, r, scale, preload)
        except ConvergenceError:
            raise AnalysisError(
                f"{where}: beyond the model's range (its static equilibrium does not converge)"
            ) from None
        frames = ball_frames(model, 0.0, 0.0, nut_position(test, r, model))
        load = contact_state(model, frames, q, with_tangent=False).load
        if load.max() > model.max_ball_load:
            raise AnalysisError(
                f"{where}: beyond the model's range: the largest ball load {load.max():.4g} N "
                f"exceeds {model.max_ball_load:.4g} N, where the Hertz contact pressure reaches "
                f"the static load rating's {STATIC_RATING_PRESSURE / 1e9:g} GPa"
            )


# -- the fit -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class RowResidual:
    """One row: measured and fitted displacement and their difference [µm]."""

    force_n: float
    position: float
    preload_factor: float
    group: str
    measured_um: float
    fitted_um: float
    difference_um: float


@dataclass(frozen=True)
class StaticFit:
    """Fitted stiffness scale and preload with 1σ uncertainties and their start values, both
    preload forms at the fit, the group offsets [µm] (added to the model to give the measured
    values) and the rows."""

    preload_as: str  # "interference" or "force": the fitted form
    stiffness_scale: Fitted  # contact.stiffness_scale
    preload: Fitted  # δ0 [m] or F_p [N], the fitted form (PRELOAD_AS's key)
    axial_preload_n: float  # F_p at the fit (given or following)
    interference_m: float  # δ0 at the fit
    correlation: float  # between the two fitted parameters
    offsets_um: dict[str, tuple[float, float]]  # group → (offset, σ)
    rows: list[RowResidual]
    rms_um: float
    iterations: int

    def notes(self) -> list[str]:
        """What a reader of the fit should see besides the values: the other preload form,
        the group offsets, and a warning when the two parameters are only poorly separated."""
        other = (
            f"preload.axial_preload = {self.axial_preload_n:.6g} N follows"
            if self.preload_as == "interference"
            else f"preload.interference = {self.interference_m * 1e6:.6g} µm follows"
        )
        lines = [f"{other} (at contact.stiffness_scale {self.stiffness_scale.value:.6g})"]
        lines += [
            f"zero offset of group {g!r} = {v:.4g} ± {e:.2g} µm"
            for g, (v, e) in self.offsets_um.items()
        ]
        if abs(self.correlation) > WEAK_CORRELATION:
            lines.append(
                f"warning: contact.stiffness_scale and the preload are poorly separated by "
                f"these rows (correlation {self.correlation:.5f}): their σ are large; measure "
                "further into the load range or at several preload settings"
            )
        return lines

    def params_tree(self) -> dict[str, dict[str, float]]:
        """The partial parameter tree of the fit (write_params merges it)."""
        group, key = PRELOAD_AS[self.preload_as].split(".")
        return {
            "contact": {"stiffness_scale": self.stiffness_scale.value},
            group: {key: self.preload.value},
        }


def _unknowns(test: LoadTest, preload_as: str) -> list[str]:
    return ["contact.stiffness_scale", PRELOAD_AS[preload_as]] + [
        f"the zero offset of group {g!r}" for g in test.group_names
    ]


def fit_static(
    params: ModelParams,
    test: LoadTest,
    preload_as: str = "interference",
    noise_um: float | None = None,
) -> StaticFit:
    """Least squares on the static model: z_model(s, P) + offset_group = z_measured.

    The unknowns are ln s, ln P (both stay positive) and one offset per group. Their covariance
    is (JᵀJ)⁻¹ σ², σ² the residual variance (or ``noise_um``² if given). Rows that cannot
    separate the unknowns (fewer rows than unknowns, proportional sensitivities such as every
    row at one load without a preload change) raise AnalysisError instead of a number."""
    if preload_as not in PRELOAD_AS:
        raise AnalysisError(f"preload form {preload_as!r}: expected one of {', '.join(PRELOAD_AS)}")
    names = _unknowns(test, preload_as)
    n_par = len(names)
    need = n_par if noise_um else n_par + 1  # one more to estimate the noise
    if test.rows < need:
        raise AnalysisError(
            f"cannot identify {', '.join(names)} from {test.rows} row(s): {n_par} unknowns "
            f"need at least {need} rows (measure at more loads)"
        )
    model = build_model(params)
    static = StaticModel(model, preload_as)
    s0 = params.contact.stiffness_scale
    p0 = model.delta0 if preload_as == "interference" else model.preload_force
    check_range(static, test, s0, p0)
    onehot = np.zeros((test.rows, len(test.group_names)))
    for r, g in enumerate(test.group):
        if g >= 0:
            onehot[r, g] = 1.0
    measured_um = test.z * 1e6
    warm = static.solve_rows(test, s0, p0)  # each evaluation starts from the last one

    def residual(x: np.ndarray) -> np.ndarray:
        q = static.solve_rows(test, s0 * math.exp(x[0]), p0 * math.exp(x[1]), warm)
        warm[:] = q
        r: np.ndarray = q[:, Z_W] * 1e6 + onehot @ x[2:] - measured_um
        return r

    x0 = np.zeros(n_par)
    x0[2:] = [float(np.mean(measured_um[test.group == g])) for g in range(len(test.group_names))]
    covariance(_jacobian(residual, x0), names, "at the start values", ROWS_IDENTIFIABILITY)
    try:
        sol = scipy.optimize.least_squares(
            residual,
            x0,
            method="lm",
            diff_step=DIFF_STEP,
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=400,
        )
    except (ConvergenceError, ParameterError) as exc:
        raise AnalysisError(f"the fit left the model's range: {exc}") from None
    if not sol.success:
        raise AnalysisError(f"the fit did not converge ({sol.message})")
    # (JᵀJ)⁻¹ gives the correlation even of noise-free rows, whose variance is zero
    inverse = covariance(_jacobian(residual, sol.x), names, "at the fit", ROWS_IDENTIFIABILITY)
    dof = test.rows - n_par
    ssr = float(sol.fun @ sol.fun)
    variance = noise_um**2 if noise_um else (ssr / dof if dof > 0 else 0.0)
    sd = np.sqrt(np.diag(inverse) * variance)
    corr = float(correlation(inverse)[0, 1])
    if abs(corr) > MAX_CORRELATION:
        raise AnalysisError(
            f"cannot identify contact.stiffness_scale and the preload separately: their "
            f"correlation is {corr:.6f} (measure further into the load range, past where one "
            "nut unloads, or at several preload settings)"
        )
    scale, preload = s0 * math.exp(sol.x[0]), p0 * math.exp(sol.x[1])
    fitted = with_contact(model, static.params_for(scale, preload))
    fitted_um = measured_um + sol.fun
    rows = [
        RowResidual(
            float(test.force[r]),
            float(test.position[r]),
            float(test.preload_factor[r]),
            test.group_names[test.group[r]] if test.group[r] >= 0 else "",
            float(measured_um[r]),
            float(fitted_um[r]),
            float(-sol.fun[r]),
        )
        for r in range(test.rows)
    ]
    return StaticFit(
        preload_as=preload_as,
        stiffness_scale=Fitted("contact.stiffness_scale", scale, scale * sd[0], s0),
        preload=Fitted(PRELOAD_AS[preload_as], preload, preload * sd[1], p0),
        axial_preload_n=fitted.preload_force,
        interference_m=fitted.delta0,
        correlation=corr,
        offsets_um={
            g: (float(sol.x[2 + i]), float(sd[2 + i])) for i, g in enumerate(test.group_names)
        },
        rows=rows,
        rms_um=math.sqrt(ssr / test.rows),
        iterations=int(sol.nfev),
    )


def _jacobian(fun: Any, x: np.ndarray) -> np.ndarray:
    """Central differences, steps DIFF_STEP·max(1, |x|) (the offsets enter linearly: exact).
    Not sol.jac: "lm" returns forward differences of step diff_step·|x|, √eps ≈ 1.5e-8 at
    ln s = 0, where the rows change by less than the static solution resolves (1e-6 µm)."""
    cols = []
    for i in range(x.size):
        h = DIFF_STEP * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        cols.append((fun(up) - fun(down)) / (2 * h))
    return np.column_stack(cols)


def residual_table(fit: StaticFit) -> str:
    """The rows as a fixed-width table: measured, fitted and their difference [µm]."""
    lines = [
        (
            f"{'row':>4} {'force_n':>10} {'ξ':>6} {'factor':>7} {'group':>8} "
            f"{'measured_um':>12} {'fitted_um':>10} {'diff_um':>9}"
        )
    ]
    for i, r in enumerate(fit.rows, start=1):
        lines.append(
            f"{i:>4} {r.force_n:>10.1f} {r.position:>6.3f} {r.preload_factor:>7.3f} "
            f"{r.group[:8]:>8} {r.measured_um:>12.4f} {r.fitted_um:>10.4f} "
            f"{r.difference_um:>9.4f}"
        )
    return "\n".join(lines)


#: points per fitted load–deflection curve in the plot
CURVE_POINTS = 61


def plot_fit(params: ModelParams, test: LoadTest, fit: StaticFit, path: Path) -> None:
    """PNG: measured points (less their group offset) and the fitted curves z_w(F), one per
    preload factor and position, with the residuals below."""
    import matplotlib.pyplot as plt

    static = StaticModel(build_model(params), fit.preload_as)
    offset = np.array([fit.offsets_um[r.group][0] if r.group else 0.0 for r in fit.rows])
    measured = np.array([r.measured_um for r in fit.rows]) - offset
    fig, (ax, ax_r) = plt.subplots(
        2, 1, sharex=True, figsize=(8, 7), gridspec_kw={"height_ratios": [3, 1]}
    )
    combos = sorted(set(zip(test.preload_factor.tolist(), test.position.tolist())))
    for k, (factor, xi) in enumerate(combos):
        sel = (test.preload_factor == factor) & (test.position == xi)
        color = f"C{k % 10}"
        grid = np.linspace(test.force[sel].min(), test.force[sel].max(), CURVE_POINTS)
        rows = LoadTest(
            grid,
            np.zeros(grid.size),
            np.full(grid.size, xi),
            np.full(grid.size, factor),
            np.full(grid.size, -1),
            (),
            "curve",
        )
        z = static.solve_rows(rows, fit.stiffness_scale.value, fit.preload.value)[:, Z_W] * 1e6
        ax.plot(
            grid / 1e3, z, color=color, lw=1.2, label=f"fitted, preload × {factor:g}, ξ = {xi:g}"
        )
        ax.plot(
            test.force[sel] / 1e3,
            measured[sel],
            "o",
            color=color,
            ms=4,
            mfc="none",
            label="measured" if k == 0 else None,
        )
        ax_r.plot(
            test.force[sel] / 1e3,
            [fit.rows[i].difference_um for i in np.flatnonzero(sel)],
            "o",
            color=color,
            ms=3,
        )
    ax.set_ylabel("worktable z displacement [µm]")
    unit = "µm" if fit.preload_as == "interference" else "N"
    to_unit = 1e6 if fit.preload_as == "interference" else 1.0
    ax.set_title(
        f"{test.source}: stiffness scale {fit.stiffness_scale.value:.4f} ± "
        f"{fit.stiffness_scale.sigma:.2g}, {fit.preload_as} "
        f"{fit.preload.value * to_unit:.4g} ± {fit.preload.sigma * to_unit:.2g} "
        f"{unit}",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax_r.axhline(0.0, color="k", lw=0.6)
    ax_r.set_ylabel("measured − fitted [µm]")
    ax_r.set_xlabel("axial force on the worktable [kN]")
    ax_r.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def synthetic_test(
    params: ModelParams,
    force: np.ndarray,
    position: float = DEFAULT_POSITION,
    preload_factor: np.ndarray | None = None,
    noise_um: float = 0.0,
    seed: int = 0,
    offsets_um: np.ndarray | None = None,
) -> LoadTest:
    """Rows the model itself gives at ``params`` (for tests and studies): z_w at each force,
    plus Gaussian noise [µm] and, per row, a zero offset [µm] (all rows one group if given)."""
    n = force.size
    factor = np.ones(n) if preload_factor is None else preload_factor
    base = LoadTest(
        force=force,
        z=np.zeros(n),
        position=np.full(n, position),
        preload_factor=factor,
        group=np.full(n, -1),
        group_names=(),
        source="synthetic",
    )
    model = build_model(params)
    static = StaticModel(model, "force")
    z = static.solve_rows(base, params.contact.stiffness_scale, model.preload_force)[:, Z_W]
    rng = np.random.default_rng(seed)
    z = z + rng.normal(0.0, noise_um * 1e-6, n) if noise_um else z
    if offsets_um is not None:
        z = z + offsets_um * 1e-6
        return LoadTest(
            force, z, base.position, factor, np.zeros(n, dtype=int), ("all",), "synthetic"
        )
    return LoadTest(force, z, base.position, factor, base.group, (), "synthetic")
