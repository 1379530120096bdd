# SPDX-License-Identifier: Apache-2.0
"""The one slip fit (analysis/fitting.py): one line reduces to measured/predicted with that
line's σ; several are the weighted mean ratio, whose σ grows with their scatter. And a fit's
values reach the calibration's files with their σ under ``<name>_sigma``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.optimize

from ballscrew_ros.analysis.calibration_run import Calibration, markdown
from ballscrew_ros.analysis.fitting import (
    SLIP_KEY,
    Fitted,
    Identifiability,
    correlation,
    covariance,
    fit_slip,
)
from ballscrew_ros.analysis.signals import AnalysisError


def test_one_line_is_the_ratio_with_its_own_sigma() -> None:
    """The twin's case: one envelope order, σ the order bin over √12."""
    start, predicted, measured, resolution = 0.98, 7.3, 7.1, 0.05
    fit = fit_slip(start, [predicted], [measured], [resolution / math.sqrt(12.0)])
    assert fit.ratio == pytest.approx(measured / predicted, rel=1e-15)
    assert fit.slip == Fitted(
        SLIP_KEY,
        pytest.approx(start * measured / predicted, rel=1e-15),
        pytest.approx(start * resolution / math.sqrt(12) / predicted, rel=1e-15),
        start,
    )


def test_several_lines_are_the_weighted_mean_ratio() -> None:
    """f = r p exactly: r comes back; the σ is the formal one (Σ p²/σ²)^(-1/2), not less."""
    p = np.array([40.0, 80.0, 160.0])
    sigma = np.array([0.1, 0.2, 0.1])
    fit = fit_slip(1.0, list(p), list(0.97 * p), list(sigma))
    assert fit.ratio == pytest.approx(0.97, rel=1e-12)
    assert fit.slip.sigma == pytest.approx(1 / math.sqrt(np.sum(p**2 / sigma**2)), rel=1e-12)
    w = 1 / sigma**2
    f = 0.97 * p + np.array([0.05, -0.04, 0.03])
    assert fit_slip(1.0, list(p), list(f), list(sigma)).ratio == pytest.approx(
        np.sum(w * p * f) / np.sum(w * p * p), rel=1e-12
    )


def test_sigma_grows_with_the_scatter() -> None:
    """Scatter of 0, ½, 2 and 8 σ about the line."""
    p = [40.0, 80.0, 120.0, 160.0]
    sigma = [0.05] * 4
    sigmas = [
        fit_slip(
            1.0, p, [0.97 * x + k * 0.05 * d for x, d in zip(p, (1, -1, 1, -1))], sigma
        ).slip.sigma
        for k in (0.0, 0.5, 2.0, 8.0)
    ]
    assert sigmas[0] == sigmas[1]  # scatter within the stated σ: the formal σ
    assert sigmas[1] < sigmas[2] < sigmas[3]


def test_no_line_is_refused() -> None:
    with pytest.raises(AnalysisError, match="at least one log"):
        fit_slip(1.0, [], [], [])


def test_every_fitted_value_shows_its_sigma(tmp_path: Path) -> None:
    """The JSON's ``<name>_sigma`` and the Markdown's uncertainty column come from one Fitted
    (the hammer's damping coefficient had its σ under another name, and no σ in the table)."""
    cal = Calibration(
        kind="hammer",
        values=[
            Fitted("damping_coefficient_n_s_per_m", 120.0, 6.0),
            Fitted("damping.zeta", 0.03, 0.002, 0.05),
        ],
        derived={"ratio": 1.5},
        details={},
        params={},
        source="x.csv",
    )
    assert cal.fitted == {
        "damping_coefficient_n_s_per_m": 120.0,
        "damping_coefficient_n_s_per_m_sigma": 6.0,
        "damping.zeta": 0.03,
        "damping.zeta_sigma": 0.002,
        "ratio": 1.5,
    }
    assert cal.value_lines() == [
        "damping_coefficient_n_s_per_m = 120 ± 6",
        "damping.zeta = 0.03 ± 0.002",
        "ratio = 1.5",
    ]
    table = markdown(cal, tmp_path / "params.yaml")
    assert "| damping_coefficient_n_s_per_m | 120 | 6 |" in table
    assert "| ratio | 1.5 | – |" in table


@pytest.mark.parametrize("method", ["trf", "lm"])
def test_scipy_steps_by_sqrt_eps_at_zero(method: str) -> None:
    """Why identify's and static_fit's Jacobians stay hand-written: least_squares' step is
    diff_step·|x|, and at x = 0 (the logarithm of a start value 1) √eps, not diff_step."""
    steps = []

    def residual(x: np.ndarray) -> np.ndarray:
        steps.append(x[0])
        return np.array([x[0] - 0.5, 2.0 * x[0], 1.0])

    scipy.optimize.least_squares(
        residual,
        np.zeros(1),
        method=method,
        diff_step=1e-4,
        max_nfev=1 if method == "trf" else None,
    )
    assert steps[1] == pytest.approx(math.sqrt(np.finfo(float).eps), rel=1e-6)


#: rules as a fit states them (the static fit's words, the FRF fit's tolerance is 1e-12)
RULES = Identifiability(
    min_sensitivity=1e-4,
    min_singular_ratio=1e-6,
    insensitive="the rows do not depend on it",
    degenerate="the rows determine only {rank} combination(s) of them",
)


def test_covariance_is_the_inverse_normal_matrix_whatever_the_column_scales() -> None:
    """Columns a factor 1e8 apart (ln s against an offset in µm) give (JᵀJ)⁻¹ to rounding."""
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(20, 3)) * np.array([1e-4, 1.0, 1e4])
    cov = covariance(jac, ["a", "b", "c"], "here", RULES)
    np.testing.assert_allclose(cov, np.linalg.inv(jac.T @ jac), rtol=1e-9)
    corr = correlation(cov)
    np.testing.assert_allclose(np.diag(corr), 1.0)
    assert np.all(np.abs(corr) <= 1.0 + 1e-12)


@pytest.mark.parametrize(
    ("columns", "message"),
    [
        # b's column below min_sensitivity: only b is named
        (
            lambda x: [x, 1e-5 * x**2, np.ones_like(x)],
            "cannot identify b at the fit: the rows do not depend on it",
        ),
        # c = 2a: all are named, with how many combinations the rows determine
        (
            lambda x: [x, x**2, 2 * x],
            "cannot identify a, b, c at the fit: the rows determine only 2 combination(s) of them",
        ),
    ],
)
def test_what_the_rows_do_not_identify_is_named(columns: Any, message: str) -> None:
    jac = np.column_stack(columns(np.linspace(1.0, 2.0, 10)))
    with pytest.raises(AnalysisError) as err:
        covariance(jac, ["a", "b", "c"], "at the fit", RULES)
    assert str(err.value) == message
