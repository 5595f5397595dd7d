"""soft_arm_model: the planar Cosserat-rod model, ROS-free (no executables)."""
from setuptools import find_packages, setup

PACKAGE = "soft_arm_model"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="soft_arm maintainers",
    maintainer_email="maintainers@soft-arm.dev",
    description="The planar Cosserat-rod model the simulator, the controllers and estimators stand on.",
    license="Apache-2.0",
    tests_require=["pytest"],
)
