# SPDX-License-Identifier: Apache-2.0
"""A joint_commands position stream through the servo drive in-process, on the model's clock
(axis_run.py): the deterministic counterpart of test/ros/test_node_stream.py, with the arrival
times a loaded machine gives. The commander's samples (positions at their send times, 10–40 ms
apart) reach the node up to 80 ms late, a late one with the next; the ramp then holds its end
position, as a controller at rest streams it. The table (joint_states) never moves back, lags
steadily, and ends on the last sample (before, the fine interpolator extrapolated past the
ramp's end and stepped back once the hold samples came: the loaded node run moved back at
22 mm/s)."""

from __future__ import annotations

import numpy as np
import pytest
from axis_run import AxisRun, joint_state
from late_streams import late_ramp

from ballscrew_ros.axis.driver import JOINT_COMMANDS

SPEED = 0.02  # m/s (1.2 m/min), as the node test's ramp


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_late_and_bunched_stream_never_moves_the_table_back(seed):
    run = AxisRun(command_timeout=0.0, command_max_age=0.0)
    run.run(0.02)
    z0 = run.joints()[1][-1]
    start, period = run.t, run.session.output_period
    arrivals, positions = late_ramp(seed, 40, 29, z0, SPEED)
    arrivals = start + arrivals
    first = len(run.samples)
    # each sample is handed over at the first boundary at or after its arrival; those that
    # arrive within one period together, as the node hands over what arrived
    boundaries = np.ceil(np.round((arrivals - start) / period, 6)).astype(int)
    for b in np.unique(boundaries):
        while run.t < start + b * period - 1e-9:
            run.period()
        batch = positions[boundaries == b]
        assert not run.send(
            *((JOINT_COMMANDS, joint_state(["feed_axis_joint"], position=[z])) for z in batch)
        )
    run.run(0.4)  # the hold's last samples played, and settling
    t, z, v, _ = run.joints()
    t, z, v = t[first:], z[first:], v[first:]
    assert v.min() > -1e-4  # never back: no unasked reversal
    assert z[-1] == pytest.approx(positions[-1], abs=2e-6)  # and it ends where sent
    moving = (t > t[0] + 0.3) & (t < arrivals[40])
    lag = np.interp(t[moving], arrivals, positions) - z[moving]
    assert lag.min() > 0.0  # the table always behind the commands
