# SPDX-License-Identifier: Apache-2.0
"""Screw-shaft stiffness and equivalent masses against the nut position ξ (MODEL.md §6, Eq. 31).

Stiffness: the closed forms of MODEL.md §6 (k_z = EA/(ξL); bending for three support cases).
Equivalent masses: Rayleigh's, from the static deflection shape under a unit load (or moment) at
the nut, normalised to one at the load point, computed once with an Euler–Bernoulli Hermite-beam
FE model and tabulated over ξ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

SUPPORTS = ("fixed_pinned", "pinned_pinned", "fixed_free")


@dataclass(frozen=True)
class ShaftSection:
    """EA [N], EI [N·m²], ρA [kg/m], L [m] of the screw shaft."""

    axial_rigidity: float
    bending_rigidity: float
    mass_per_length: float
    length: float


def shaft_section(
    diameter: float, youngs_modulus: float, density: float, length: float
) -> ShaftSection:
    """A = πd²/4, I = πd⁴/64  (§6)."""
    area = math.pi * diameter**2 / 4.0
    inertia = math.pi * diameter**4 / 64.0
    return ShaftSection(youngs_modulus * area, youngs_modulus * inertia, density * area, length)


def shaft_stiffness(xi: float, section: ShaftSection, support: str) -> tuple[float, float, float]:
    """(k_z, k_x = k_y, k_θx = k_θy) at the nut position ξ  (Eq. 31 as closed forms of §6)."""
    ea, ei, length = section.axial_rigidity, section.bending_rigidity, section.length
    k_z = ea / (xi * length)  # only the fixed end takes axial load
    if support == "fixed_pinned":
        k_x = 12 * ei / (length**3 * xi**3 * (1 - xi) ** 2 * (4 - xi))
        k_t = 4 * ei / (length * xi * (4 - 12 * xi + 12 * xi**2 - 3 * xi**3))
    elif support == "pinned_pinned":
        k_x = 3 * ei / (length**3 * xi**2 * (1 - xi) ** 2)
        k_t = 3 * ei / (length * (1 - 3 * xi + 3 * xi**2))
    elif support == "fixed_free":
        k_x = 3 * ei / (xi * length) ** 3
        k_t = ei / (xi * length)
    else:
        raise ValueError(f"shaft support {support!r} is not one of {', '.join(SUPPORTS)}")
    return k_z, k_x, k_t


def _beam_matrices(section: ShaftSection, n_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """Global stiffness and consistent (translational) mass of a Hermite Euler–Bernoulli beam."""
    h = section.length / n_elements
    ei, rho_a = section.bending_rigidity, section.mass_per_length
    ke = (
        ei
        / h**3
        * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
    )
    me = (
        rho_a
        * h
        / 420
        * np.array(
            [
                [156, 22 * h, 54, -13 * h],
                [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                [54, 13 * h, 156, -22 * h],
                [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
            ]
        )
    )
    n_dof = 2 * (n_elements + 1)
    k = np.zeros((n_dof, n_dof))
    m = np.zeros((n_dof, n_dof))
    for e in range(n_elements):
        s = slice(2 * e, 2 * e + 4)
        k[s, s] += ke
        m[s, s] += me
    return k, m


def _fixed_dofs(support: str, n_elements: int) -> list[int]:
    last = 2 * n_elements
    return {"fixed_pinned": [0, 1, last], "pinned_pinned": [0, last], "fixed_free": [0, 1]}[support]


@dataclass(frozen=True)
class ShaftMassTable:
    """Rayleigh equivalent masses tabulated on a ξ grid (interpolated linearly)."""

    xi: np.ndarray
    mass_lateral: np.ndarray  # m_sx = m_sy [kg]
    inertia_tilt: np.ndarray  # J_s [kg·m²]
    stiffness_lateral: np.ndarray  # k_x from the FE model (checks the closed form)
    stiffness_tilt: np.ndarray  # k_θ from the FE model
    rho_a_l: float  # ρ A L [kg]

    def masses(self, xi: float) -> tuple[float, float, float]:
        """(m_sz, m_sx = m_sy, J_s) at ξ; m_sz = ρAL(1 − 2ξ/3) from the axial static shape."""
        return (
            self.rho_a_l * (1.0 - 2.0 * xi / 3.0),
            float(np.interp(xi, self.xi, self.mass_lateral)),
            float(np.interp(xi, self.xi, self.inertia_tilt)),
        )


def rayleigh_mass_table(
    section: ShaftSection, support: str, n_elements: int = 200
) -> ShaftMassTable:
    """m_eq = φᵀ M φ with φ the static shape under a unit force (moment) at ξ, φ(ξ) = 1."""
    k, m = _beam_matrices(section, n_elements)
    free = np.setdiff1d(np.arange(k.shape[0]), _fixed_dofs(support, n_elements))
    kf, mf = k[np.ix_(free, free)], m[np.ix_(free, free)]
    nodes = np.arange(1, n_elements)  # interior nodes: the nut is never at a support
    position = {dof: i for i, dof in enumerate(free)}
    loads = np.zeros((free.size, 2 * nodes.size))
    for j, node in enumerate(nodes):
        loads[position[2 * node], 2 * j] = 1.0  # unit lateral force
        loads[position[2 * node + 1], 2 * j + 1] = 1.0  # unit moment
    shapes = scipy.linalg.solve(kf, loads, assume_a="pos")
    out: dict[str, list[float]] = {"m": [], "j": [], "kx": [], "kt": []}
    for j, node in enumerate(nodes):
        w_force = shapes[:, 2 * j] / shapes[position[2 * node], 2 * j]
        w_moment = shapes[:, 2 * j + 1] / shapes[position[2 * node + 1], 2 * j + 1]
        out["m"].append(w_force @ mf @ w_force)
        out["j"].append(w_moment @ mf @ w_moment)
        out["kx"].append(1.0 / shapes[position[2 * node], 2 * j])
        out["kt"].append(1.0 / shapes[position[2 * node + 1], 2 * j + 1])
    return ShaftMassTable(
        xi=nodes / n_elements,
        mass_lateral=np.array(out["m"]),
        inertia_tilt=np.array(out["j"]),
        stiffness_lateral=np.array(out["kx"]),
        stiffness_tilt=np.array(out["kt"]),
        rho_a_l=section.mass_per_length * section.length,
    )
