"""Sum the JUnit XML results under a directory and print one closing line.

Exits 1 when a test failed or errored, or when no test ran at all.

Usage: python junit_summary.py RESULTS_DIR
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def count(results: Path) -> dict[str, int]:
    """Totals of tests, failures, errors and skips in every XML under ``results``."""
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    for path in sorted(results.rglob("*.xml")):
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError:
            continue
        suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
        for suite in suites:
            for key in totals:
                totals[key] += int(suite.get(key, 0) or 0)
    return totals


def skipped(results: Path) -> list[tuple[str, str]]:
    """``(test id, reason)`` of every skipped test case under ``results``."""
    found = []
    for path in sorted(results.rglob("*.xml")):
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError:
            continue
        for case in root.iter("testcase"):
            skip = case.find("skipped")
            if skip is not None:
                reason = (skip.get("message") or "").removeprefix("Skipped: ")
                found.append((f"{case.get('classname', '')}::{case.get('name', '')}", reason))
    return found


def main(results: str) -> int:
    t = count(Path(results))
    failed = t["failures"] + t["errors"]
    passed = t["tests"] - failed - t["skipped"]
    for test, reason in skipped(Path(results)):
        print(f"netuav: skipped {test}: {reason}")
    print(f"netuav: {passed} passed, {failed} failed, {t['skipped']} skipped")
    if t["tests"] == 0:
        print("netuav: error: no test ran", file=sys.stderr)
        return 1
    return 1 if failed else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1]))
