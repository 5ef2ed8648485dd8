"""The shipped estimators load through the same entry point group as plugins (declared in setup.py)."""

from __future__ import annotations

import importlib.metadata

import pytest

from netuav_ground.estimators import BUILTIN_ESTIMATORS, ENTRY_POINT_GROUP, SHIPPED_MODULES


@pytest.mark.parametrize("name", BUILTIN_ESTIMATORS)
def test_every_shipped_method_is_an_installed_entry_point(name: str):
    points = [ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
              if ep.name == name and ep.value.startswith(SHIPPED_MODULES)]
    assert len(points) == 1
    assert points[0].load().__module__ == points[0].value.partition(":")[0]


def test_no_other_shipped_entry_point():
    shipped = {ep.name for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
               if ep.value.startswith(SHIPPED_MODULES)}
    assert shipped == set(BUILTIN_ESTIMATORS)
