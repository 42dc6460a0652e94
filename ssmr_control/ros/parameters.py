"""Declare :class:`~.params.ParamSpec` tables on an rclpy node, with descriptors and ranges."""

from __future__ import annotations

from typing import Any, Iterable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ssmr_control.control.config import ParamSpec

__all__ = ["descriptor", "declare_all", "values_of", "merged_values"]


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
    return d


def declare_all(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Declare every parameter (overrides from ``--ros-args`` apply here)."""
    for s in specs:
        node.declare_parameter(s.name, s.default, descriptor(s))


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
