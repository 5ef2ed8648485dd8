"""ament_python package netuav_common."""

from setuptools import find_packages, setup

PACKAGE = "netuav_common"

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
    maintainer="netuav maintainers",
    maintainer_email="netuav@users.noreply.github.com",
    description="Small helpers shared by the netuav packages: delay rounding and ROS parameter flattening.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [],
    },
)
