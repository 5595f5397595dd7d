"""soft_arm_estimation: the arm's state from markers (Step 18): ROS-free cores and the estimator node."""
from setuptools import find_packages, setup

PACKAGE = "soft_arm_estimation"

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
    description="State estimation of the soft arm from motion-capture markers.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "estimator_node = soft_arm_estimation.estimator_node:main",
        ],
    },
)
