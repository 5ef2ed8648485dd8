"""A minimal netuav compensation method, installed as a plugin (entry point group ``netuav.estimators``)."""

from .estimator import VelocityExtrapolation

__all__ = ["VelocityExtrapolation"]
