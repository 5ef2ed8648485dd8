"""netuav_testing: what the netuav tests share and the runtime must not carry.

``markers`` is the pytest plugin for tests that need something of the machine (each suite's conftest
loads it with ``pytest_plugins``); ``tmpfs`` mounts a small disk that really fills up. Packages list
this one as a ``test_depend`` only.
"""
