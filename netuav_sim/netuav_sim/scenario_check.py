"""Console script ``check_scenario``: validate a scenario file before a graph starts.

``check_scenario FILE [--n-uav N] [--mode MODE]`` builds every node's
configuration from the file exactly as the nodes will (ground station,
vehicles, relay), so an invalid value stops ``scripts/run_graph.sh`` with one
line naming it, before any process has started. Exit code 0 when valid, 2
when not.
"""

from __future__ import annotations

import argparse
import sys

from netuav_ground.ground_core import COMPENSATION_MODES

from .scenario import Scenario
from .simulator import Simulator


def main(argv: list[str] | None = None) -> int:
    """Validate; print one line and return 2 on the first error."""
    parser = argparse.ArgumentParser(prog="check_scenario", description=__doc__.split("\n")[0])
    parser.add_argument("scenario")
    parser.add_argument("--n-uav", type=int, default=None)
    parser.add_argument("--mode", default=None, choices=COMPENSATION_MODES, help="compensation mode override")
    args = parser.parse_args(argv)
    try:
        scenario = Scenario.from_file(args.scenario)
        if args.n_uav is not None:
            scenario = scenario.with_overrides(shared={"n_uav": args.n_uav})
        if args.mode is not None:
            scenario = scenario.with_overrides(ground={"compensation": args.mode})
        Simulator(scenario)  # builds and validates every node's configuration; runs nothing
    except (ValueError, TypeError, KeyError) as exc:
        print(f"invalid configuration in {args.scenario}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
