"""soft_arm_control: console scripts go to install/soft_arm_control/lib/soft_arm_control, where ros2 run looks."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "soft_arm_control"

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
    description="Inner-outer loop task-space controller core and its ROS 2 nodes.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "outer_loop_node = soft_arm_control.outer_loop_node:main",
            "inner_loop_node = soft_arm_control.inner_loop_node:main",
            "target_node = soft_arm_control.target_node:main",
        ],
    },
)
