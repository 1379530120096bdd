# SPDX-License-Identifier: Apache-2.0
"""The benchmarks, one module each (``python -m ballscrew_ros.bench.<name>``, or
``ballscrew-bench <name>``; __main__.py lists them). They print figures, not pass/fail.

An adapter layer like ros/ and cli/: a benchmark may start nodes and import ros/; the pure core
(bag/, model/, solvers/, analysis/) imports nothing from here. Kept empty, so that importing one
benchmark (the model benchmark's cold-start probe does) loads none of the others.
"""
