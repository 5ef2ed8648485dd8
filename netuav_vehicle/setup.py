"""ament_python package netuav_vehicle."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "netuav_vehicle"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="netuav maintainers",
    maintainer_email="netuav@users.noreply.github.com",
    description=(
        "Vehicle node of netuav: pybullet quadrotor dynamics, cascaded PID control and"
        " the uplink input buffer."
    ),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "vehicle = netuav_vehicle.console:vehicle",
            "fleet = netuav_vehicle.console:fleet",
        ],
    },
)
