# The docs site: `mkdocs build --strict` (test/docs/test_site.py builds it), `mkdocs serve` to
# read it while writing. The reference pages are generated at build time by docs/gen/hooks.py.
site_name: ballscrew_ros
site_description: A ROS 2 virtual CNC feed axis driven by a nonlinear ball-screw model
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false            # no web fonts: the site reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/gen/hooks.py

# docs/gen is the generator, docs/notes the drafts of changes not yet folded into the pages
exclude_docs: |
  gen/
  notes/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source

nav:
  - Home: index.md
  - Tutorials:
      - First run: tutorials/first-run.md
      - Drive it from your own node: tutorials/drive.md
      - ros2_control: tutorials/ros2-control.md
      - A part program: tutorials/part-program.md
      - Compare with an accelerometer log: tutorials/compare.md
      - Calibrate and fit a twin: tutorials/calibrate-twin.md
      - A study on a Dask cluster: tutorials/dask-study.md
      - A labelled fault dataset: tutorials/fault-dataset.md
  - Guides:
      - Installing in a ROS workspace: guides/ros-install.md
      - Offline simulator: guides/simulator.md
      - Recording, replay, repair: guides/recording.md
      - Live view (Foxglove): guides/foxglove.md
      - Three-axis machine: guides/machine.md
      - Servo drive: guides/servo-drive.md
      - Imperfect screws: guides/imperfections.md
  - Reference:
      - reference/index.md
      - Topics, services, clock: reference/topics.md
      - Node parameters: reference/parameters.md
      - Model parameters: reference/model-parameters.md
      - Study and dataset files: reference/study-files.md
      - Command-line tools: reference/cli.md
      - Python API: reference/python-api.md
      - Sample data: reference/sample-data.md
  - Model: model.md
  - Architecture: architecture.md
  - Contributing: contributing.md
  - Measured figures:
      - Performance: figures/performance.md
      - Reliability: figures/reliability.md
  - Changelog: changelog.md
