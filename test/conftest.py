# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures of the test suite (pure model tests need no ROS)."""

from __future__ import annotations

import pytest

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.model.build import Model, build_model
from ballscrew_ros.params import ModelParams, load_params

# The test process runs the library as an entry point does (one BLAS thread, Agg): a replay in
# here must take the same BLAS kernels as the node process it is compared with, bit for bit.
prepare_process()


@pytest.fixture(scope="session")
def params() -> ModelParams:
    return load_params()


@pytest.fixture(scope="session")
def model(params: ModelParams) -> Model:
    return build_model(params)
