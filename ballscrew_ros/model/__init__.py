# SPDX-License-Identifier: Apache-2.0
"""The physics of MODEL.md §1–6: pure functions on plain dataclasses; no ROS, no files."""
