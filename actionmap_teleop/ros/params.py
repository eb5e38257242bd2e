"""Node parameters: described in code, valued in `config/<node>.yaml`.

Each node lists its parameters as `Param`s (type, description, range). Their values
come from the node's YAML file in the standard `ros__parameters` layout, so the same
file works with `--ros-args --params-file`; command-line overrides still win because
they are applied when the parameter is declared.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from actionmap_teleop.resources import config_file


@dataclass(frozen=True)
class Param:
    name: str
    type: type
    description: str
    range: tuple[float, float] | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        desc = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.range is not None and self.type is float:
            lo, hi = self.range
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
        elif self.range is not None and self.type is int:
            lo, hi = self.range
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        return desc

    def coerce(self, value: Any) -> Any:
        if self.type is float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if self.type is list:
            return list(value)
        return value


def load_yaml_parameters(path: Path, node_name: str) -> dict[str, Any]:
    """The `ros__parameters` of `node_name` (or of the `/**` wildcard) in a params file."""
    doc = yaml.safe_load(Path(path).read_text()) or {}
    params: dict[str, Any] = {}
    for key in ("/**", node_name, "/" + node_name):
        params.update((doc.get(key) or {}).get("ros__parameters", {}))
    return params


def declare_parameters(
    node: Node, params: list[Param], yaml_name: str, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Declare `params` on `node` with values from `config/<yaml_name>` and return them.

    `overrides` (used by the one-process `teleop` and by tests) replace YAML values
    but not command-line ones.
    """
    defaults = load_yaml_parameters(config_file(yaml_name), node.get_name())
    defaults.update(overrides or {})
    missing = [p.name for p in params if p.name not in defaults]
    if missing:
        raise KeyError(f"config/{yaml_name} has no value for parameter(s) {', '.join(missing)}")
    values = {}
    for p in params:
        declared = node.declare_parameter(p.name, p.coerce(defaults[p.name]), p.descriptor())
        values[p.name] = declared.value
    return values
