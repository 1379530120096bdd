# SPDX-License-Identifier: Apache-2.0
"""Dynamic studies from a YAML file: stepped-sine sweeps, time histories, parameter studies.

``spec`` reads the study file, ``tasks`` holds the pure task functions, ``runner`` runs them on
a local process pool or a Dask cluster with an on-disk cache, ``outputs`` writes CSV, PNG and
a Markdown summary. The ``ballscrew-study`` command (cli/study.py) ties them together.
"""
