"""ament_python package netuav_system_tests: the cross-package tests, run by `colcon test`; installs nothing."""

from setuptools import setup

PACKAGE = "netuav_system_tests"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[],  # support/ is the tests' own helper, put on sys.path by conftest.py
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="netuav maintainers",
    maintainer_email="netuav@users.noreply.github.com",
    description="The cross-package tests of netuav (real node graphs over DDS).",
    license="Apache-2.0",
    tests_require=["pytest"],
)
