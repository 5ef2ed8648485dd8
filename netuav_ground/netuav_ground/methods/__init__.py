"""The shipped estimators, one module each; registered as entry points (``netuav.estimators``) in setup.py.

Each module imports only the interface (:mod:`netuav_ground.estimator_api`)
and shared helpers, never the registry (:mod:`netuav_ground.estimators`).
"""
