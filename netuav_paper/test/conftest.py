"""Markers for tests that need something of the machine (netuav_common.pytest_environment)."""

pytest_plugins = ["netuav_common.pytest_environment"]
