"""pytester runs the markers plugin in a pytest of its own."""

pytest_plugins = ["pytester"]
