# SPDX-License-Identifier: Apache-2.0
"""The Session of a feed axis, built from its structure and its node parameter values: the node
and a replay of its bag build it here alike, so the replay's model is the node's bit for bit."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ballscrew_ros.axis.settings import Structure
from ballscrew_ros.node_settings import axial_weight, node_cascade
from ballscrew_ros.params import ModelParams
from ballscrew_ros.session import Session, default_limits


def axis_session(
    st: Structure, params: ModelParams, values: Mapping[str, Any], backend: str | None = None
) -> Session:
    """A Session at the start of a run of the axis ``st`` with model ``params``; ``values`` gives
    axis.gravity_axial and, in drive.model = servo, the cascade's servo.*; ``backend`` replaces
    the structure's (a replay on another backend). ParameterError/ValueError name what is wrong."""
    return Session(
        params,
        position=st.start_position,
        output_period=st.output_period,
        backend=backend or st.backend,
        limits=default_limits(params),
        fixed_position=st.fixed_position,
        axial_weight=axial_weight(values, params),
        cascade=node_cascade(values, params),
    )
