"""Flat dotted parameter names and nested YAML trees, both ways."""

from __future__ import annotations

from netuav_common.param_tree import flatten_parameters, nest_parameters


def test_parameter_trees_flatten_and_nest_back():
    tree = {"mpc": {"horizon": 20, "q_weight": 2.0}, "uplink": {"delay": {"type": "constant", "value": 0.1}},
            "seed": 3, "points": [1.0, 2.0]}
    flat = flatten_parameters(tree)
    assert flat == {"mpc.horizon": 20, "mpc.q_weight": 2.0, "uplink.delay.type": "constant",
                    "uplink.delay.value": 0.1, "seed": 3, "points": [1.0, 2.0]}
    assert nest_parameters(flat) == tree
