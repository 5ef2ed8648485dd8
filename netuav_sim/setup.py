"""ament_python package netuav_sim."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "netuav_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml") + glob("config/*.csv")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="netuav maintainers",
    maintainer_email="netuav@users.noreply.github.com",
    description="Scenarios, the in-process closed-loop simulator, the graph launcher and bag evaluation of netuav.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "evaluate_bag = netuav_sim.bag_evaluation:main",
            "check_scenario = netuav_sim.scenario_check:main",
            "rerun = netuav_sim.rerun:main",
            "lockstep_clock = netuav_sim.lockstep_clock:main",
        ],
    },
)
