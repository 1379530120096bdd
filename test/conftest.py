"""Shared fixtures of the test suite (pure model tests need no ROS)."""

from __future__ import annotations

import pytest

from ballscrew_ros.model.build import Model, build_model
from ballscrew_ros.params import ModelParams, load_params


@pytest.fixture(scope="session")
def params() -> ModelParams:
    return load_params()


@pytest.fixture(scope="session")
def model(params: ModelParams) -> Model:
    return build_model(params)
