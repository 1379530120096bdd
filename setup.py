"""ament_python package; also installs with pip (pip install -r requirements.txt -e .)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "ballscrew_ros"

# Console scripts: `ros2 run ballscrew_ros <name>` in a ROS install, plain commands with pip.
SCRIPTS = {
    "ballscrew-sim": "ballscrew_ros.cli.sim:main",
    "ballscrew-study": "ballscrew_ros.cli.study:main",
    "ballscrew-bag": "ballscrew_ros.cli.bag:main",
    "ballscrew-record": "ballscrew_ros.cli.record:main",
    "ballscrew-play": "ballscrew_ros.cli.play:main",
    "ballscrew-compare": "ballscrew_ros.cli.compare:main",
    "ballscrew-calibrate": "ballscrew_ros.cli.calibrate:main",
    "ballscrew-bench": "ballscrew_ros.cli.bench:main",
    "ballscrew-axis": "ballscrew_ros.cli.axis:main",
    "feed_axis": "ballscrew_ros.cli.axis:main",
    "ballscrew-demo": "ballscrew_ros.cli.demo:main",
    "ballscrew-replay": "ballscrew_ros.cli.replay:main",
    "ballscrew-program": "ballscrew_ros.cli.program:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["config/*.yaml", "config/scenarios/*.yaml", "config/studies/*.yaml",
                           "config/programs/*.nc"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/studies", glob("config/studies/*.yaml")),
        (f"share/{PACKAGE}/config/programs", glob("config/programs/*.nc")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*")),
    ],
    # Nothing here: in a ROS install rosdep/apt provide the dependencies (package.xml), and
    # a pip-only install takes requirements.txt. install_requires would fight colcon.
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ballscrew_ros maintainers",
    description="Ball-screw feed-drive digital twin for ROS 2",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in SCRIPTS.items()]},
)
