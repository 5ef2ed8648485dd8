"""A digest of the source files the reproduction's numbers depend on.

``scripts/reproduce.sh`` writes it into ``summary.json``; a test compares
the committed ``docs/reproduce/summary.json`` with today's sources, so the
report in the repository is always the code's. The files are those of every
``netuav_*`` module that the experiment runner imports, and the shipped
estimators (:func:`netuav_sim.code_digest.code_digest`).
"""

from __future__ import annotations

from pathlib import Path

from netuav_sim.code_digest import code_digest, dependency_files

__all__ = ["REPRODUCTION_MODULES", "reproduction_files", "source_digest"]

REPRODUCTION_MODULES = ("netuav_paper.runners", "netuav_paper.reproduce")


def reproduction_files() -> dict[str, Path]:
    """Module name -> file of every ``netuav_*`` module the experiments import."""
    return dependency_files(REPRODUCTION_MODULES)


def source_digest() -> str:
    """``sha256:<hex>`` of the reproduction's modules."""
    return code_digest(REPRODUCTION_MODULES)


if __name__ == "__main__":
    print(source_digest())
