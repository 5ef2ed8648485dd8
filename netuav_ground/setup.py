"""ament_python package netuav_ground."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "netuav_ground"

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
        "Ground station of netuav: joint MPC over all UAVs (OSQP) with linear and LS-SVR"
        " downlink delay compensation."
    ),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "ground_station = netuav_ground.console:ground_station",
        ],
        # The shipped estimators register like any plugin (netuav_ground.estimators.BUILTIN_ESTIMATORS).
        "netuav.estimators": [
            "none = netuav_ground.methods.none:NoCompensation",
            "linear = netuav_ground.methods.linear:LinearCompensation",
            "batch = netuav_ground.methods.batch:BatchLSSVRCompensation",
            "online = netuav_ground.methods.online:OnlineLSSVRCompensation",
            "oracle = netuav_ground.methods.oracle:OracleCompensation",
            "model_predictor = netuav_ground.methods.model_predictor:ModelPredictor",
            "gp_residual = netuav_ground.methods.gp_residual:GPResidual",
        ],
    },
)
