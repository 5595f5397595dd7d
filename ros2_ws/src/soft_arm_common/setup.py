"""soft_arm_common: shared by soft_arm_sim, soft_arm_control and soft_arm_bringup (no executables)."""
from setuptools import find_packages, setup

PACKAGE = "soft_arm_common"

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
    description="Shared plumbing of the soft_arm packages: errors, parameter schema, names, conversions, nodes.",
    license="Apache-2.0",
    tests_require=["pytest"],
)
