"""ament_python package netuav_paper."""

from setuptools import find_packages, setup

PACKAGE = "netuav_paper"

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
    description="The paper's experiments on netuav's in-process simulator: the reproduction, its report, the "
                "leaderboard and the Dask studies.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "reproduce = netuav_paper.reproduce:main",
            "leaderboard = netuav_paper.leaderboard:main",
            "sweep = netuav_paper.sweep.cli:main",
        ],
    },
)
