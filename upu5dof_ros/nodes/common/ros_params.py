"""Declare the project's parameters (config.PARAMETERS) on a node, and validate every change as a whole."""
from __future__ import annotations

import array
from typing import Any, Callable, Dict, List

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ...config import PARAMETERS, SPEC_BY_NAME, ParameterSpec, Settings, settings_from_values
from ...core.errors import Upu5dofError
from .private_apis import parameter_overrides


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (array.array, tuple)) else value


def declare(node: Node) -> Settings:
    """Declare every parameter with a descriptor (description, range); return the validated Settings.

    Raises Upu5dofError when the values given (for example by --params-file) are invalid as a whole.
    """
    overrides = parameter_overrides(node)                      # what --params-file / -p gave
    for spec in PARAMETERS:
        # read_only specs are fixed at start-up, enforced in on_change rather than by the descriptor, so that the
        # package's own YAML (which sets them to what they are) still loads through the parameter services
        desc = ParameterDescriptor(description=spec.description)
        if spec.low is not None and isinstance(spec.default, float):
            desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high),
                                                            step=0.0)]
        elif spec.low is not None and isinstance(spec.default, int):
            desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
        elif spec.low is not None:
            desc.additional_constraints = f"each value in [{spec.low}, {spec.high}]"
        if spec.choices:
            desc.additional_constraints = ("one of: " if isinstance(spec.default, str) else "each one of: ") + \
                ", ".join(spec.choices)
        given = overrides.get(spec.name)
        declared = None if given is None else _as_declared(spec, given)
        if declared is not given:                                 # `base_side: 1` in a file means 1.0
            node.declare_parameter(spec.name, declared.value, desc, ignore_override=True)
        else:                                                     # rclpy applies the override (and its type check)
            node.declare_parameter(spec.name, spec.default, desc)
    unknown = sorted(n for n in overrides if not node.has_parameter(n))
    if unknown:
        node.get_logger().warning(f"parameter(s) given but not used by this node (misspelt?): {', '.join(unknown)}")
    return settings_from_values(current_values(node))


def _as_declared(spec: ParameterSpec, param: Parameter) -> Parameter:
    """An integer (or integer list) given for a double (or double list) parameter, as the double it means."""
    if isinstance(spec.default, float) and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, value=float(param.value))
    if (isinstance(spec.default, list) and spec.default and isinstance(spec.default[0], float)
            and param.type_ == Parameter.Type.INTEGER_ARRAY):
        return Parameter(param.name, value=[float(v) for v in param.value])
    return param


def current_values(node: Node) -> Dict[str, Any]:
    return {p.name: _plain(node.get_parameter(p.name).value) for p in PARAMETERS}


def on_change(node: Node, apply: Callable[[Settings], None]) -> None:
    """Validate each set of changes against all current values; refuse it (old values stay) with the reason."""

    def callback(params: List[Parameter]) -> SetParametersResult:
        values = current_values(node)
        for p in params:
            spec = SPEC_BY_NAME.get(p.name)
            if spec is not None and spec.read_only and _plain(p.value) != values[p.name]:
                reason = (f"{p.name} is fixed at start-up (it is {values[p.name]!r}): restart the node with the "
                          "new value")
                node.get_logger().warning(f"parameter change refused: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        values.update({p.name: _plain(p.value) for p in params if p.name in values})
        try:
            settings = settings_from_values(values)
        except (Upu5dofError, TypeError, ValueError) as exc:
            node.get_logger().warning(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        apply(settings)
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(lambda params: [_as_declared(SPEC_BY_NAME[p.name], p)
                                                         if p.name in SPEC_BY_NAME else p for p in params])
    node.add_on_set_parameters_callback(callback)
