"""soft_arm_bringup: console scripts go to install/soft_arm_bringup/lib/soft_arm_bringup, where ros2 run looks."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "soft_arm_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="soft_arm maintainers",
    maintainer_email="maintainers@soft-arm.dev",
    description="Scenarios, launcher, bag recorder, replay and analysis for soft_arm.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "recorder_node = soft_arm_bringup.recorder_node:main",
            "live_view_node = soft_arm_bringup.live_view_node:main",
            "launch_graph = soft_arm_bringup.launch_graph:main",
            "graph_container = soft_arm_bringup.container:main",
            "soft_arm_bag = soft_arm_bringup.bag.cli:main",
            "inprocess = soft_arm_bringup.inprocess:main",
            "replay = soft_arm_bringup.replay:main",
            "run_scenario = soft_arm_bringup.open_loop:main",
        ],
    },
)
