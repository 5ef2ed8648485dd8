"""Markers for tests that need something of the machine (netuav_testing.markers)."""

pytest_plugins = ["netuav_testing.markers"]
