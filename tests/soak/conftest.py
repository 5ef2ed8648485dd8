"""The soak tests: long, so skipped unless NETUAV_SOAK=1 (scripts/soak.sh sets it)."""

from __future__ import annotations


def pytest_configure(config):
    config.addinivalue_line("markers", "soak: long-running soak test; runs only with NETUAV_SOAK=1 (scripts/soak.sh)")
