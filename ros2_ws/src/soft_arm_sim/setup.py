"""soft_arm_sim: console scripts go to install/soft_arm_sim/lib/soft_arm_sim, where ros2 run looks."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "soft_arm_sim"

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
    description="Planar Cosserat-rod simulator core and its ROS 2 node.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "sim_node = soft_arm_sim.sim_node:main",
            "mocap_node = soft_arm_sim.mocap_node:main",
        ],
    },
)
