"""ament_python package netuav_netem."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "netuav_netem"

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
        "Delay relay of netuav: per-UAV, per-direction delay and loss models on"
        " timestamped topics, type-agnostic."
    ),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "delay_relay = netuav_netem.console:delay_relay",
        ],
    },
)
