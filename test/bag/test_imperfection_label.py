# SPDX-License-Identifier: Apache-2.0
"""Issue 26 item 7 for the ball scatter, the preload loss, the lead error, the grooves'
waviness and the spalls: a recording's custom_data names the imperfections in effect and
carries their parameters, so the bag is labelled."""

from __future__ import annotations

import json

import pytest

from ballscrew_ros.params import from_dict, load_params, to_dict
from ballscrew_ros.recording import KEY_IMPERFECTIONS, KEY_MODEL, RecordTopics, custom_data


def label(tree):
    data = custom_data({}, tree, "fast", "feed_axis", RecordTopics(names={}, types={}))
    assert json.loads(data[KEY_MODEL])["imperfections"] == tree["imperfections"]
    return json.loads(data[KEY_IMPERFECTIONS])


@pytest.mark.parametrize(
    "group, in_effect",
    [
        ({}, []),
        ({"ball_diameter_sigma": 1.3e-7, "seed": 4}, ["ball_diameter_scatter"]),
        ({"ball_diameter_deviation": [0.0] * 60}, []),
        ({"ball_diameter_deviation": [1e-7] + [0.0] * 59}, ["ball_diameter_scatter"]),
        ({"preload_loss_per_km": 0.02, "initial_travel_km": 3.0}, ["preload_loss"]),
        ({"initial_travel_km": 3.0}, []),
        (
            {
                "preload_schedule_km": [0.0, 5.0],
                "preload_schedule_fraction": [1.0, 0.8],
                "ball_diameter_sigma": 1e-7,
            },
            ["ball_diameter_scatter", "preload_loss"],
        ),
        ({"lead_error_position": [0.0, 1.0], "lead_error": [0.0, 2e-5]}, ["lead_error"]),
        ({"lead_error_position": [0.0, 1.0], "lead_error": [0.0, 0.0]}, []),
        (
            {
                "lead_error_position": [0.2, 0.8],
                "lead_error": [1e-6, -1e-6],
                "ball_diameter_sigma": 1e-7,
            },
            ["ball_diameter_scatter", "lead_error"],
        ),
        (
            {
                "screw_waviness_order": [3],
                "screw_waviness_amplitude": [2e-7],
                "nut_waviness_order": [19],
                "nut_waviness_amplitude": [0.0],
            },
            ["screw_waviness"],
        ),
        (
            {
                "nut_waviness_order": [19],
                "nut_waviness_amplitude": [1e-7],
                "lead_error_position": [0.0, 1.0],
                "lead_error": [0.0, 2e-5],
            },
            ["lead_error", "nut_waviness"],
        ),
        (
            {
                "spall_surface": [2, 0],
                "spall_depth": [1e-5, 2e-5],
                "spall_length": [1e-3, 1e-3],
                "spall_ball": [3, 0],
            },
            ["nut_spall", "ball_spall"],
        ),
        (
            {
                "spall_surface": [1, 0],
                "spall_depth": [1e-5, 0.0],
                "spall_length": [1e-3, 1e-3],
                "spall_axial_position": [0.5, 0.0],
            },
            ["screw_spall"],
        ),
    ],
    ids=[
        "perfect",
        "sigma",
        "zero_list",
        "one_ball",
        "rate",
        "travel_only",
        "both",
        "lead",
        "zero_lead",
        "lead_and_scatter",
        "screw_waves",
        "nut_waves_and_lead",
        "nut_and_ball_spall",
        "screw_spall_and_a_depth_0",
    ],
)
def test_recording_names_the_imperfections_in_effect(group, in_effect):
    tree = to_dict(from_dict({"imperfections": group}))
    got = label(tree)
    assert got["in_effect"] == in_effect
    assert got["parameters"] == tree["imperfections"]


def test_perfect_screw_label_is_the_defaults():
    assert label(to_dict(load_params()))["parameters"]["ball_diameter_sigma"] == 0.0
