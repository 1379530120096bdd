# SPDX-License-Identifier: Apache-2.0
"""ament_python package; also installs with pip (pip install -r requirements.txt -e .)."""

import xml.etree.ElementTree as ET
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "ballscrew_ros"
#: the version is written once, in package.xml (what colcon and rosdep read)
VERSION = ET.parse(Path(__file__).resolve().parent / "package.xml").getroot().findtext("version")
#: config/ and its sub-folders (parameters, scenarios, studies, machine, programs, layouts):
#: shipped as package data (where the code looks) and to share/ (where ROS users look)
CONFIG_DIRS = sorted({p.parent.as_posix() for p in Path("config").rglob("*") if p.is_file()})

# Console scripts: `ros2 run ballscrew_ros <name>` in a ROS install, plain commands with pip.
SCRIPTS = {
    "ballscrew-sim": "ballscrew_ros.cli.sim:main",
    "ballscrew-study": "ballscrew_ros.cli.study:main",
    "ballscrew-dataset": "ballscrew_ros.cli.dataset:main",
    "ballscrew-bag": "ballscrew_ros.cli.bag:main",
    "ballscrew-record": "ballscrew_ros.cli.record:main",
    "ballscrew-play": "ballscrew_ros.cli.play:main",
    "ballscrew-compare": "ballscrew_ros.cli.compare:main",
    "ballscrew-calibrate": "ballscrew_ros.cli.calibrate:main",
    "ballscrew-bench": "ballscrew_ros.bench.__main__:main",
    "ballscrew-axis": "ballscrew_ros.cli.axis:main",
    "feed_axis": "ballscrew_ros.cli.axis:main",
    "ballscrew-demo": "ballscrew_ros.cli.demo:main",
    "ballscrew-replay": "ballscrew_ros.cli.replay:main",
    "ballscrew-twin": "ballscrew_ros.cli.twin:main",
    "ballscrew-machine": "ballscrew_ros.cli.machine:main",
    "ballscrew-program": "ballscrew_ros.cli.program:main",
    "ballscrew-stress": "ballscrew_ros.stress.__main__:main",
}

setup(
    name=PACKAGE,
    version=VERSION.strip(),
    packages=find_packages(exclude=["test"]),
    # py.typed: the package's annotations are for its users' type checkers too (PEP 561)
    package_data={PACKAGE: ["py.typed", *(f"{d}/*" for d in CONFIG_DIRS)]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *[(f"share/{PACKAGE}/{d}", sorted(glob(f"{d}/*.*"))) for d in CONFIG_DIRS],
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*")),
    ],
    # Nothing here: in a ROS install rosdep/apt provide the dependencies (package.xml), and
    # a pip-only install takes requirements.txt. install_requires would fight colcon.
    install_requires=["setuptools"],
    # What `colcon test` looks for to run pytest instead of unittest (colcon-core reads the
    # "test" extra; tests_require is deprecated in setuptools). Pins: requirements-test.txt.
    extras_require={"test": ["pytest", "pytest-timeout", "hypothesis"]},
    zip_safe=True,
    maintainer="ballscrew_ros maintainers",
    description="Ball-screw feed-drive digital twin for ROS 2",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in SCRIPTS.items()]},
)
