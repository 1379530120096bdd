# SPDX-License-Identifier: Apache-2.0
"""Dynamic studies from a YAML file: stepped-sine sweeps, time histories, parameter studies;
and labelled fault datasets on the same runner.

``spec`` reads the study file, ``tasks`` holds the pure task functions, ``runner`` runs them on
a local process pool or a Dask cluster with an on-disk cache, ``outputs`` writes CSV, PNG and
a Markdown summary. The ``ballscrew-study`` command (cli/study.py) ties them together.

A dataset: ``dataset_spec`` reads its file (fault kinds × severities × speeds × loads × seeds),
``dataset_run`` is its task function (one labelled run), ``dataset`` runs the cases on the
runner, ``manifest`` writes the run files and the manifest of labels and features; the
``ballscrew-dataset`` command (cli/dataset.py).
"""
