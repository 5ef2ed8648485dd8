"""ament_python package netuav_bag."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "netuav_bag"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="netuav maintainers",
    maintainer_email="netuav@users.noreply.github.com",
    description="Recorder, player and Foxglove bridge of netuav: rosbag2-compatible MCAP bags without rosbag2.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "recorder = netuav_bag.console:recorder",
            "player = netuav_bag.console:player",
            "recover_bag = netuav_bag.recover:main",
            "foxglove_bridge = netuav_bag.console:foxglove_bridge",
        ],
    },
)
