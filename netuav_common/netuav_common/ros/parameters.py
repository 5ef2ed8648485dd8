"""A node's parameters on the rclpy side: declared with descriptors, no undeclared ones, validated live.

* :func:`make_node`: a node that takes no undeclared parameter.
* :func:`declare_specs`: every :class:`~netuav_common.param_specs.ParamSpec`
  declared with its descriptor (description, range, read-only unless live).
* :func:`watch_parameters`: an on-set callback that validates a live change
  with the node's own configuration builder and applies it.

Every refusal is a :class:`~netuav_common.errors.ConfigError` naming the parameter.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from netuav_common.errors import ConfigError
from netuav_common.param_specs import ParamSpec
from netuav_common.ros_params import ROS_BUILTIN_PARAMETERS, flat_parameters

__all__ = ["ExtraSpec", "Specs", "declare_specs", "descriptor_of", "make_node", "watch_parameters"]

ConfigT = TypeVar("ConfigT")
#: ``extra(name, value) -> ParamSpec | None``: the spec of a given name no fixed spec lists (the relay's link keys).
ExtraSpec = Callable[[str, Any], "ParamSpec | None"]
#: The specs, or ``specs(given) -> specs`` when a default depends on what else was given (the recorder's filter).
Specs = Sequence[ParamSpec] | Callable[[Mapping[str, Any]], Sequence[ParamSpec]]

_INT64 = (-(2**63), 2**63 - 1)
_PY_TYPES: dict[str, tuple[type, ...]] = {"bool": (bool,), "integer": (int,), "double": (float,), "string": (str,)}


def make_node(node_name: str, **kwargs: Any) -> Node:
    """A node that takes no undeclared parameter; what params files and ``-p`` give is declared as given.

    The given values are declared (untyped) so that :func:`declare_specs` can
    check their names through the public API, then re-declared with their
    descriptors.

    Raises
    ------
    ConfigError
        For a given value rclpy cannot declare: an empty array in a params
        file, which rcl reads as "not set".
    """
    try:
        return Node(node_name, automatically_declare_parameters_from_overrides=True, **kwargs)
    except ValueError as exc:  # rclpy's refusal of a PARAMETER_NOT_SET override
        raise ConfigError(f"{exc} (an empty array in a params file is not set: leave the key out)") from exc


def descriptor_of(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of ``spec``: description, range, read-only unless live; arrays dynamically typed."""
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=not spec.live,
                            dynamic_typing=spec.kind == "array")
    if spec.kind == "double" and (spec.lo is not None or spec.hi is not None):
        lo, hi = spec.bounds()
        d.floating_point_range = [FloatingPointRange(from_value=max(lo, -sys.float_info.max),
                                                     to_value=min(hi, sys.float_info.max), step=0.0)]
    elif spec.kind == "integer" and (spec.lo is not None or spec.hi is not None):
        d.integer_range = [IntegerRange(from_value=_INT64[0] if spec.lo is None else int(spec.lo),
                                        to_value=_INT64[1] if spec.hi is None else int(spec.hi), step=1)]
    return d


def _checked(spec: ParamSpec, value: Any) -> Any:
    value = spec.coerce(value)
    kinds = _PY_TYPES.get(spec.kind)
    if spec.kind == "bool" and not isinstance(value, bool):
        raise ConfigError(f"{spec.name} must be true or false, got {value!r}")
    if kinds is not None and (not isinstance(value, kinds) or (spec.kind == "integer" and isinstance(value, bool))):
        raise ConfigError(f"{spec.name} must be a{'n' if spec.kind[0] in 'ai' else ''} {spec.kind}, got {value!r}")
    if kinds is None and (isinstance(value, (str, bytes)) or not hasattr(value, "__iter__")):
        raise ConfigError(f"{spec.name} must be an array, got {value!r}")
    return value


def declare_specs(node: Node, specs: Specs, extra: ExtraSpec | None = None,
                  validate: Callable[[dict[str, Any]], Any] | None = None) -> dict[str, Any]:
    """Declare every spec with its descriptor (the given value, else the default); return the flat values.

    Parameters
    ----------
    node : Node
        From :func:`make_node`.
    specs : sequence of ParamSpec, or callable
        The node's specs, or ``specs(given) -> specs`` of the given values.
    extra : callable, optional
        ``extra(name, value) -> ParamSpec | None`` for a given name no spec
        lists (the relay's per-link keys); None: the name is unknown.
    validate : callable, optional
        The node's configuration builder, run on the values before they are
        declared, so its messages (which name the parameter and what is
        allowed) come first; a value it accepts outside a declared range is
        still refused.

    Raises
    ------
    ConfigError
        Naming an unknown parameter or a value of the wrong type or range.
    """
    given = flat_parameters(node)
    known = {s.name: s for s in (specs(given) if callable(specs) else specs)}
    unknown = []
    for name in given:
        if name not in known:
            spec = extra(name, given[name]) if extra is not None else None
            if spec is None:
                unknown.append(name)
            else:
                known[name] = spec
    if unknown:
        raise ConfigError(f"unknown parameter(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(known))}")
    values = {name: _checked(spec, given[name]) if name in given else spec.default for name, spec in known.items()}
    if validate is not None:
        validate(values)
    for name, spec in known.items():
        if node.has_parameter(name):
            node.undeclare_parameter(name)
        try:
            node.declare_parameter(name, values[name], descriptor_of(spec), ignore_override=True)
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:  # outside a declared range
            raise ConfigError(f"{name}: {exc}") from exc
    return flat_parameters(node)


def watch_parameters(node: Node, build: Callable[[dict[str, Any]], ConfigT],
                     apply: Callable[[ConfigT, set[str]], None]) -> None:
    """Validate every parameter change with ``build`` on the would-be values; ``apply`` what passed.

    rclpy has already refused read-only parameters, wrong types and values
    out of a declared range; ``build`` (the node's configuration builder,
    raising :class:`~netuav_common.errors.ConfigError`) refuses the rest with
    its reason, and nothing changes. ``apply(config, changed_names)`` makes
    it take effect (it runs on the executor thread, like every callback).
    Any other exception is a bug and propagates.
    """

    def on_set(params: list[Parameter]) -> SetParametersResult:
        names = {p.name for p in params} - ROS_BUILTIN_PARAMETERS
        if not names:
            return SetParametersResult(successful=True)
        values = flat_parameters(node)
        for p in params:
            if p.name in names:
                values[p.name] = list(p.value) if isinstance(p.value, (tuple, list)) or hasattr(p.value, "tolist") \
                    else p.value
        try:
            config = build(values)
            apply(config, names)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        node.get_logger().info(f"parameters changed live: {', '.join(f'{n}={values[n]!r}' for n in sorted(names))}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
