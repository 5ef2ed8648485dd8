"""Console script ``check_scenario``: validate a scenario file before a graph starts.

``check_scenario FILE [--n-uav N] [--mode MODE]`` builds every node's
configuration from the file exactly as the nodes will (ground station,
vehicles, relay; the compensation method validates its own ``estimator.*``
parameters), so an invalid value stops ``scripts/run_graph.sh`` with one
line naming it, before any process has started: the nodes' own line
(``check_scenario: invalid configuration: ...``,
:func:`netuav_common.errors.report_configuration`). Exit code 0 when valid, 2
when not. ``check_scenario --list-estimators`` prints every installed
compensation method (shipped and plugins), one per line: name, then where it
comes from.
"""

from __future__ import annotations

import argparse
import sys

from netuav_common.errors import ConfigError, config_errors, report_configuration
from netuav_ground.estimators import describe_estimators, installed_estimators

from .scenario import Scenario
from .simulator import Simulator


def main(argv: list[str] | None = None) -> int:
    """Validate; print one line and return 2 on the first error."""
    parser = argparse.ArgumentParser(prog="check_scenario", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--n-uav", type=int, default=None)
    parser.add_argument("--mode", default=None, choices=installed_estimators(), help="compensation method override")
    parser.add_argument("--list-estimators", action="store_true", help="print the installed compensation methods")
    args = parser.parse_args(argv)
    if args.list_estimators:
        for name, where in describe_estimators():
            print(f"{name}\t{where}")
        if args.scenario is None:
            return 0
    if args.scenario is None:
        parser.error("a scenario file is needed (or --list-estimators)")
    try:
        # config_errors: the simulator's cross-node checks and the cores' argument checks (ValueError)
        # refuse what the file gave, as they do inside the nodes' builders
        with config_errors():
            scenario = Scenario.from_file(args.scenario)
            if args.n_uav is not None:
                scenario = scenario.with_overrides(shared={"n_uav": args.n_uav})
            if args.mode is not None:
                scenario = scenario.with_overrides(ground={"compensation": args.mode})
            Simulator(scenario)  # builds and validates every node's configuration; runs nothing
    except ConfigError as exc:
        named = exc if exc.file else ConfigError(exc.what, args.scenario, exc.place)  # the file named once
        return report_configuration("check_scenario", named)
    return 0


if __name__ == "__main__":
    sys.exit(main())
