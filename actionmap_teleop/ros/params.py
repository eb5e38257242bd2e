"""Node parameters: described in code, valued in `config/<node>.yaml`.

Each node lists its parameters as `Param`s (type, description, range, live or not).
Their defaults come from the package's `config/<node>.yaml`, read by file: the file's
own section is used whatever the node is called at run time, so a renamed or
namespaced node (`-r __node:=mapper2`, `-r __ns:=/arm`) starts with the same defaults.
What the command line gives (`-p name:=value`, or a `--params-file` whose section
matches the node's name or is `/**`, as rcl matches it) wins over them; the `overrides`
of code (the one-process `teleop`, tests) sit in between.

What `ros2 param` says is what the node does:

- a `live` parameter is applied at run time: `declare_parameters` registers one
  on-set callback that checks type and range, calls the node's `apply` hook with the
  changes (the hook raises ValueError to refuse them; it must leave the node as it was
  then), updates the dict it returned at start-up and logs old -> new;
- every other parameter is declared read-only and a set is refused with
  "read-only: restart the node to change it";
- `use_sim_time` is read-only and false (SIM_TIME_REASON): `-p use_sim_time:=true` stops the
  node with one FATAL line, and a set is refused with that reason.

At `--log-level debug` each parameter's value and where it came from is logged, and each refusal.

A value outside `range` is impossible and refused; a value inside it but outside `sane` is
merely odd (e.g. a joystick scale of 1e9): it is accepted with a WARN naming the parameter,
the value and the sane range, at start-up and on every live change to such a value. For a
list of numbers `sane` bounds each item.

An integer is accepted for a float parameter (`-p rate_hz:=500`, `ros2 param set
/mapper speed_scale 1`), and integer lists for float lists. A value of the wrong type
or out of range at start-up raises `ParameterError`, which `run_node` turns into one
FATAL line naming the parameter, the value and what is allowed. Overrides of
parameters the node does not declare get a warning naming them.
"""

from __future__ import annotations

import array
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from actionmap_teleop.resources import config_file

READ_ONLY_REASON = "read-only: restart the node to change it"
USE_SIM_TIME = "use_sim_time"
# Why every node here refuses sim time: their staleness checks and sim_robot's command age
# compare stamps with the wall clock, and nothing here publishes /clock (the timers would stop).
SIM_TIME_REASON = ("use_sim_time is read-only and false: this package runs on the wall clock "
                   "(its input timeouts compare stamps with it; nothing here publishes /clock, "
                   "so its timers would stop)")

# Parameter names the ROS client library handles itself (rclpy's TimeSource, QoS overrides).
_ROS_OWN = ("use_sim_time", "start_type_description_service")
_ROS_OWN_PREFIXES = ("qos_overrides.",)

_TYPE_WORDS = {float: "a number", int: "an integer", bool: "true or false", str: "a string", list: "a list"}
_ITEM_WORDS = {float: "numbers", int: "integers", bool: "booleans (true/false)", str: "strings"}


class ParameterError(ValueError):
    """A parameter value the node cannot use: names the parameter, the value and what is allowed."""

    def __init__(self, name: str, value: Any, problem: str, allowed: str) -> None:
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"parameter {name} := {_show(value)} {problem}; allowed: {allowed}")


def _show(value: Any) -> str:
    if isinstance(value, array.array):
        value = value.tolist()
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, str) else str(value)


def _kind(value: Any) -> type:
    """The Param type of a Python value (bool is not an int here)."""
    if isinstance(value, bool):
        return bool
    if isinstance(value, int):
        return int
    if isinstance(value, float):
        return float
    if isinstance(value, str):
        return str
    if isinstance(value, (list, tuple, array.array)):
        return list
    return type(value)


@dataclass(frozen=True)
class Param:
    name: str
    type: type
    description: str
    range: tuple[float, float] | None = None
    # Kept so the nodes' PARAMS read as before: every parameter that is not `live` is read-only.
    read_only: bool = False
    live: bool = False  # applied at run time (the node's apply hook); else refused as read-only
    sane: tuple[float, float] | None = None  # outside it (inside `range`): accepted with a WARN
    sane_reason: str = ""  # why values outside `sane` are odd, for the WARN

    def __post_init__(self) -> None:
        if self.live and self.read_only:
            raise ValueError(f"parameter {self.name} cannot be both live and read-only")

    def descriptor(self) -> ParameterDescriptor:
        description = self.description if self.live else f"{self.description} [{READ_ONLY_REASON}]"
        desc = ParameterDescriptor(description=description, read_only=not self.live)
        if self.range is not None and self.type is float:
            lo, hi = self.range
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
        elif self.range is not None and self.type is int:
            lo, hi = self.range
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        return desc

    def allowed(self, item: type | None = None) -> str:
        if self.type is list:
            return f"a list of {_ITEM_WORDS.get(item, 'values')}" if item else "a list"
        words = _TYPE_WORDS.get(self.type, self.type.__name__)
        if self.range is not None:
            lo, hi = self.range
            words += f" from {lo:g} to {hi:g}"
        return words

    def check(self, value: Any, default: Any = None) -> Any:
        """`value` as this parameter holds it (an int becomes a float for a float parameter),
        or ParameterError. For a list, `default` gives the item type (e.g. all floats)."""
        given, kind = value, _kind(value)
        if self.type is float and kind is int:
            value, kind = float(value), float
        if kind is not self.type:
            item = _item_type(default) if self.type is list else None
            raise ParameterError(self.name, given, "has the wrong type", self.allowed(item))
        if self.type is list:
            return self._check_items(list(value), _item_type(default))
        if self.range is not None and not self.range[0] <= value <= self.range[1]:
            raise ParameterError(self.name, given, "is out of range", self.allowed())
        return value

    def oddity(self, value: Any) -> str | None:
        """The WARN for a value outside `sane` (None when it is inside or there is no `sane`)."""
        if self.sane is None:
            return None
        lo, hi = self.sane
        items = list(value) if isinstance(value, (list, tuple, array.array)) else [value]
        odd = [v for v in items if _kind(v) in (int, float) and not lo <= v <= hi]
        if not odd:
            return None
        what = "an item" if len(items) > 1 or self.type is list else "a value"
        why = f": {self.sane_reason}" if self.sane_reason else ""
        return (f"parameter {self.name} := {_show(value)} is outside the sane range {lo:g} to {hi:g} "
                f"for {what} ({_show(odd[0])}){why}; accepted, but check it")

    def _check_items(self, value: list, item: type | None) -> list:
        if item is None or not value:
            return value
        kinds = {_kind(v) for v in value}
        if item is float and kinds <= {int, float}:
            return [float(v) for v in value]
        if kinds != {item}:
            raise ParameterError(self.name, value, "has the wrong item type", self.allowed(item))
        return value


def _item_type(default: Any) -> type | None:
    """The item type of a homogeneous list (None for an empty or mixed one)."""
    if not isinstance(default, (list, tuple, array.array)) or len(default) == 0:
        return None
    kinds = {_kind(v) for v in default}
    if kinds <= {int, float} and float in kinds:
        return float
    return kinds.pop() if len(kinds) == 1 else None


def load_yaml_parameters(path: Path, node_name: str | None = None) -> dict[str, Any]:
    """The `ros__parameters` of `node_name` (or of the `/**` wildcard) in a params file.

    Without `node_name` the file's one node section is used, whatever its key: the
    package's config files each hold the parameters of one node.
    """
    doc = yaml.safe_load(Path(path).read_text()) or {}
    if node_name is None:
        sections = [key for key in doc if key != "/**"]
        if len(sections) > 1:
            raise ValueError(f"{path} has sections for several nodes ({', '.join(sections)}): name one")
        keys = ["/**", *sections]
    else:
        keys = ["/**", node_name, "/" + node_name]
    params: dict[str, Any] = {}
    for key in keys:
        params.update((doc.get(key) or {}).get("ros__parameters", {}))
    return params


class ParamsFileError(ValueError):
    """A `--params-file` that cannot be read as ROS parameters: names the file and why."""


def params_files(args: list[str]) -> list[str]:
    """The files given as `--params-file F` among the ROS arguments (after --ros-args)."""
    files, ros = [], False
    for i, word in enumerate(args):
        if word == "--ros-args":
            ros = True
        elif word == "--":
            ros = False
        elif ros and word == "--params-file" and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def check_params_file(path: str) -> None:
    """ParamsFileError unless `path` is readable UTF-8 YAML whose top level maps node names to
    sections (rcl checks the sections). rcl's own message for such a file ("Error parsing a
    event near line 0") names neither the byte nor the problem; an unreadable one is only
    "Error opening YAML file"; a top level that is a plain string it accepts and ignores."""
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise ParamsFileError(f"params file {path}: cannot read it: {err.strerror or err}") from err
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ParamsFileError(f"params file {path}: not text (a binary file?): byte "
                              f"0x{data[err.start]:02x} at offset {err.start} is not UTF-8") from err
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ParamsFileError(f"params file {path}: not YAML: {problem}{where}") from err
    if doc is not None and not isinstance(doc, dict):
        raise ParamsFileError(f"params file {path}: its top level is a {type(doc).__name__}, not node names "
                              "mapping to ros__parameters (e.g. 'mapper: {ros__parameters: {rate_hz: 500}}')")
    _check_sections(doc or {}, path, [])


def _check_sections(doc: dict, path: str, keys: list[str]) -> None:
    """Every value above `ros__parameters` is a mapping (namespaces, node names), as rcl needs;
    said here so the line names the key (rcl: "Cannot have a value before ros__parameters")."""
    for key, value in doc.items():
        if key == "ros__parameters" and keys:
            continue
        where = "/".join(map(str, [*keys, key]))
        if not isinstance(value, dict):
            raise ParamsFileError(f"params file {path}: {where} holds {_show(value)[:60]}, not a node "
                                  "section (node names, then ros__parameters, then the parameters)")
        _check_sections(value, path, [*keys, str(key)])


def rcl_init_reason(err: Exception) -> str:
    """rcl's message for arguments it refused at init, without its C source locations."""
    text = str(err).strip().removeprefix("failed to initialize rcl: ")
    text = re.sub(r",? at /\S+:\d+", "", text)
    m = re.match(r"Couldn't parse params file: '--params-file (.*?)'\. Error: (.*)", text, re.S)
    return f"params file {m.group(1)}: {m.group(2).strip()}" if m else text


ApplyHook = Callable[[dict[str, Any]], None]


def declare_parameters(
    node: Node, params: list[Param], yaml_name: str, overrides: dict[str, Any] | None = None,
    apply: ApplyHook | None = None,
) -> dict[str, Any]:
    """Declare `params` on `node` with values from `config/<yaml_name>` and return them.

    `overrides` (used by the one-process `teleop` and by tests) replace YAML values
    but not command-line ones. The returned dict is kept up to date: a successful set of
    a live parameter changes it after `apply(changes)` accepted the new values.
    """
    defaults = load_yaml_parameters(config_file(yaml_name))
    defaults.update(overrides or {})
    missing = [p.name for p in params if p.name not in defaults]
    if missing:
        raise KeyError(f"config/{yaml_name} has no value for parameter(s) {', '.join(missing)}")
    hold_wall_clock(node)
    command_line = _command_line_overrides(node)
    _warn_unknown(node, params, command_line, overrides or {})
    values: dict[str, Any] = {}
    for p in params:
        value = command_line[p.name].value if p.name in command_line else defaults[p.name]
        source = ("command line" if p.name in command_line
                  else "override" if p.name in (overrides or {}) else f"config/{yaml_name}")
        node.get_logger().debug(f"parameter {p.name} = {_show(value)} (from the {source})")
        value = p.check(value, defaults[p.name])
        # The value is checked and typed here, so rclpy's own override (an int for a float
        # parameter would fail its type check) is not applied a second time.
        declared = node.declare_parameter(p.name, value, p.descriptor(), ignore_override=True)
        values[p.name] = declared.value
        if (odd := p.oddity(value)) is not None:
            node.get_logger().warn(odd)
    _LiveParameters(node, {p.name: p for p in params}, values, apply).register()
    return values


def hold_wall_clock(node: Node) -> None:
    """Refuse `use_sim_time:=true` at start-up and make it read-only (SIM_TIME_REASON), so a
    `ros2 param set ... use_sim_time true` is refused instead of freezing the node."""
    if not node.has_parameter(USE_SIM_TIME):
        return
    if node.get_parameter(USE_SIM_TIME).value is True:
        raise ParameterError(USE_SIM_TIME, True, "is not supported", f"false ({SIM_TIME_REASON})")
    if not node.describe_parameter(USE_SIM_TIME).read_only:  # a node may declare parameters twice
        node.set_descriptor(USE_SIM_TIME, ParameterDescriptor(
            type=Parameter.Type.BOOL.value, description=SIM_TIME_REASON, read_only=True))


def _command_line_overrides(node: Node) -> Mapping[str, Parameter]:
    """`-p` and `--params-file` values rcl matched to this node (its name, namespace or `/**`).

    rclpy keeps them in `Node._parameter_overrides` and has no public getter for them.
    """
    return getattr(node, "_parameter_overrides", {}) or {}


def _warn_unknown(node: Node, params: list[Param], command_line: Mapping[str, Any],
                  overrides: Mapping[str, Any]) -> None:
    known = {p.name for p in params}
    unknown = sorted(
        name for name in set(command_line) | set(overrides)
        if name not in known and name not in _ROS_OWN and not name.startswith(_ROS_OWN_PREFIXES)
        and not node.has_parameter(name)
    )
    if unknown:
        node.get_logger().warn(
            f"ignoring unknown parameter(s) {', '.join(unknown)}: {node.get_name()} has no such "
            f"parameter (its parameters: {', '.join(sorted(known))})"
        )


class _LiveParameters:
    """The one on-set mechanism of every node: see the module docstring."""

    def __init__(self, node: Node, specs: dict[str, Param], values: dict[str, Any],
                 apply: ApplyHook | None) -> None:
        self.node, self.specs, self.values, self.apply = node, specs, values, apply

    def register(self) -> None:
        node = self.node
        if hasattr(node, "add_pre_set_parameters_callback"):
            node.add_pre_set_parameters_callback(self._widen_integers)
        node.add_on_set_parameters_callback(self._on_set)
        self._explain_read_only()

    def _widen_integers(self, parameters: list[Parameter]) -> list[Parameter]:
        """`ros2 param set /mapper speed_scale 1` sends an integer: make it the float it means."""
        out = []
        for prm in parameters:
            spec = self.specs.get(prm.name)
            if spec is not None and spec.type is float and prm.type_ == Parameter.Type.INTEGER:
                prm = Parameter(prm.name, Parameter.Type.DOUBLE, float(prm.value))
            elif (spec is not None and spec.type is list and prm.type_ == Parameter.Type.INTEGER_ARRAY
                  and _item_type(self.values.get(prm.name)) is float):
                prm = Parameter(prm.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in prm.value])
            out.append(prm)
        return out

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for prm in parameters:
            spec = self.specs.get(prm.name)
            if spec is None:
                continue  # use_sim_time and such: rclpy's own
            if not spec.live:
                return SetParametersResult(successful=False, reason=f"{prm.name} is {READ_ONLY_REASON}")
            try:
                changes[prm.name] = spec.check(prm.value, self.values[prm.name])
            except ParameterError as err:
                self.node.get_logger().debug(f"refused to set {prm.name}: {err}")
                return SetParametersResult(successful=False, reason=str(err))
        if not changes:
            return SetParametersResult(successful=True)
        if self.apply is not None:
            try:
                self.apply(changes)
            except ValueError as err:
                names = ", ".join(changes)
                self.node.get_logger().debug(f"the node refused {names}: {err}")
                return SetParametersResult(successful=False, reason=f"refused {names}: {err}")
        for name, new in changes.items():
            old = self.values[name]
            self.values[name] = new
            self.node.get_logger().info(f"parameter {name}: {_show(old)} -> {_show(new)}")
            if (odd := self.specs[name].oddity(new)) is not None:
                self.node.get_logger().warn(odd)
        return SetParametersResult(successful=True)

    def _explain_read_only(self) -> None:
        """Give rclpy's refusal of a read-only parameter the reason (rclpy says only
        "Trying to set a read-only parameter"); it checks before any on-set callback runs."""
        node = self.node
        original = getattr(node, "_apply_descriptor", None)
        if original is None:
            return

        def apply_descriptor(parameter, descriptor=None, check_read_only=True):
            result = original(parameter, descriptor, check_read_only)
            if (not result.successful and check_read_only and parameter.name in self.specs
                    and not self.specs[parameter.name].live):
                result.reason = f"{parameter.name} is {READ_ONLY_REASON}"
            elif not result.successful and check_read_only and parameter.name == USE_SIM_TIME:
                result.reason = SIM_TIME_REASON
            if not result.successful:
                node.get_logger().debug(f"refused to set {parameter.name}: {result.reason}")
            return result

        node._apply_descriptor = apply_descriptor
