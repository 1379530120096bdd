# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures of the test suite (pure model tests need no ROS), and the layers: ``ros``
given to every test that takes a ROS domain (suite_markers.py), ``slow`` and ``linter`` written
on the tests. ``bash scripts/test --fast`` runs what is neither ros nor slow."""

from __future__ import annotations

from pathlib import Path

import pytest
from suite_markers import ros_names

from ballscrew_ros.entry import prepare_process
from ballscrew_ros.model.build import Model, build_model
from ballscrew_ros.params import ModelParams, load_params

# The test process runs the library as an entry point does (one BLAS thread, Agg): a replay in
# here must take the same BLAS kernels as the node process it is compared with, bit for bit.
prepare_process()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        function = getattr(item, "function", None)
        if function is None or item.get_closest_marker("ros"):
            continue
        if function.__name__ in ros_names(Path(str(item.fspath))):
            item.add_marker(pytest.mark.ros)


@pytest.fixture(scope="session")
def params() -> ModelParams:
    return load_params()


@pytest.fixture(scope="session")
def model(params: ModelParams) -> Model:
    return build_model(params)
