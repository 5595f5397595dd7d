"""soft_arm_study: the `study` and `study-migrate` commands go to install/soft_arm_study/lib/soft_arm_study,
where ros2 run looks."""
from setuptools import find_packages, setup

PACKAGE = "soft_arm_study"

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
    description="Studies of soft_arm scenarios on Dask distributed.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["study = soft_arm_study.cli:main",
                                      "study-migrate = soft_arm_study.migrate:main"]},
)
