"""Declare :class:`~ssmr_control.control.config.ParamSpec` tables on an rclpy node, with
descriptors and ranges.

Start-up values (``--ros-args -p NAME:=VALUE``, a params file) are checked before rclpy sees
them (:meth:`~ssmr_control.control.config.ParamSpec.check`): a wrong type or an out-of-range
value is one :class:`~ssmr_control.control.config.ConfigError` line naming the parameter, the
value and what is allowed (the node then exits with status 2), and an integer given for a
floating-point parameter (``-p k1:=2``, ``k1: 2`` in a file) is taken as that number. The same
conversion applies at run time (``ros2 param set /controller k1 2``) through a pre-set
callback.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from ssmr_control.control.config import ConfigError, ParamSpec

__all__ = ["descriptor", "declare_all", "values_of", "merged_values", "as_declared"]

#: Parameters every rclpy node has (or takes from its context): never reported as unknown.
_RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """A ParameterDescriptor with description, read-only flag and range (for numbers)."""
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=spec.read_only)
    if spec.low is not None and spec.high is not None and not isinstance(spec.default, bool):
        if isinstance(spec.default, int):
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=0)]
        elif isinstance(spec.default, float):
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
    if spec.choices:
        d.additional_constraints = f"one of {', '.join(spec.choices)}"
    return d


def as_declared(spec: ParamSpec, param: Parameter) -> Parameter:
    """``param`` with the type ``spec`` declares: an integer (or a list of them) for a
    floating-point parameter becomes a float; anything else is returned as it is (rclpy and
    the validators judge it).
    """
    v = param.value
    if isinstance(spec.default, float) and isinstance(v, int) and not isinstance(v, bool):
        return Parameter(param.name, Parameter.Type.DOUBLE, float(v))
    if (isinstance(spec.default, list) and param.type_ == Parameter.Type.INTEGER_ARRAY
            and all(isinstance(x, float) for x in spec.default)):
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(x) for x in v])
    return param


def declare_all(node: Node, specs: Sequence[ParamSpec]) -> None:
    """Declare every parameter (overrides from ``--ros-args`` apply here).

    Each start-up value is checked first (:meth:`~ssmr_control.control.config.ParamSpec.check`,
    raising
    :class:`ConfigError`: one line), integers become floats where a float is declared, and
    rclpy's own refusals (which would escape as tracebacks) become :class:`ConfigError` too.
    An override that names no parameter of the node is logged as a warning (a typo would
    otherwise be ignored). At run time, integers for floating-point parameters are converted
    the same way (a pre-set callback).

    An empty list default is a double array (``chi_curve_chi``): rclpy would type ``[]`` as a
    byte array, so it is declared by type and then set to ``[]`` unless an override gave it a
    value (a params file's ``[]`` leaves it unset).
    """
    # rclpy keeps the node's resolved start-up values (command line, params files, wildcard
    # sections) here; there is no public accessor before the parameters are declared.
    overrides: dict[str, Parameter] = getattr(node, "_parameter_overrides", {})
    by_name = {s.name: s for s in specs}
    for s in specs:
        given = overrides.get(s.name)
        if (given is not None and given.value is None and isinstance(s.default, list)
                and not s.default):
            # a params file's ``[]``: rclpy gives an empty list no type (NOT_SET); it is the
            # default, an empty double array
            del overrides[s.name]
            given = None
        if given is not None:
            s.check(given.value)
            overrides[s.name] = as_declared(s, given)
        try:
            if isinstance(s.default, list) and not s.default:
                node.declare_parameter(s.name, Parameter.Type.DOUBLE_ARRAY, descriptor(s))
                try:
                    node.get_parameter(s.name)
                except ParameterUninitializedException:
                    node.set_parameters([Parameter(s.name, Parameter.Type.DOUBLE_ARRAY, [])])
            else:
                node.declare_parameter(s.name, s.default, descriptor(s))
        except InvalidParameterTypeException:
            raise ConfigError(f"{s.name} := {overrides[s.name].value!r} has the wrong type; "
                              f"allowed: {s.allowed()}") from None
        except InvalidParameterValueException as exc:
            raise ConfigError(f"{s.name}: {exc}; allowed: {s.allowed()}") from None
    unknown = sorted(n for n in overrides
                     if n not in by_name and n not in _RCLPY_PARAMETERS
                     and not n.startswith("qos_overrides."))
    if unknown:
        node.get_logger().warning(
            f"ignoring unknown parameter(s) {', '.join(unknown)} (this node declares "
            "none of that name: a typo?)")

    def convert(params: list[Parameter]) -> list[Parameter]:
        return [as_declared(by_name[p.name], p) if p.name in by_name else p for p in params]

    node.add_pre_set_parameters_callback(convert)


def values_of(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Current values by name."""
    return {s.name: node.get_parameter(s.name).value for s in specs}


def merged_values(node: Node, specs: Iterable[ParamSpec],
                  changes: Iterable[Parameter]) -> dict[str, Any]:
    """Current values with ``changes`` applied on top (what the set would produce)."""
    values: dict[str, Any] = values_of(node, specs)
    for p in changes:
        values[p.name] = p.value
    return values
