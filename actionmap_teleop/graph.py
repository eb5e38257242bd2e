"""The live graph, in one place: the package's stand-in for launch files (launch is not on PyPI).

A graph is a list of `NodeSpec`s, each a node of nodes/ with its parameter overrides. The
same list runs two ways:
- in this process, on one executor (`LiveGraph`): `teleop`, the study runner, `study_sim`
  and the multi-node tests;
- as separate processes (`NodeSpec.command`, `start_processes`): the benchmarks and the
  tests that kill a node, exactly as `ros2 run actionmap_teleop <node>` would start them.

`live_loop` assembles the teleop loop: the sim robot, the interface (joy_input + mapper for
a learned map, or mode_switch), a joystick source, and on request the gripper button, the
task monitor, the study's recorder, the hand-path recorder, the run recorder (a bag to
render to video) and the trial watch (the monitor's client and a status tally). The discovery wait and the
loggers quietened for a participant (blinding) are defined here once. `live_loop(robot=...)`
puts the loop on another arm: every node of ROBOT_NODES gets that `robot` parameter.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from typing import IO, Any

LEARNED_MAPS = ("scn", "scn_loss", "scl", "ae", "ae_loss")
MODE_SWITCHING = "mode_switching"
INTERFACES = (*LEARNED_MAPS, MODE_SWITCHING)
JOY_SOURCES = ("bag", "script", "joystick", "sim_user", "none")

PANDA = "panda"  # the default robot of every node (config/*.yaml)
# The nodes with a read-only `robot` parameter: the arm's profile (robot/profile.py) sets
# their joints, frames, limits, gripper and scene. The others of a loop need no robot.
ROBOT_NODES = ("sim_robot", "mapper", "mode_switch", "sim_user", "gripper_button")

DISCOVERY_S = 0.5  # let a new graph's nodes find each other before a trial's clock starts

# Node name -> (module under actionmap_teleop.nodes, class). The executables of setup.py
# are these modules' `main`; the classes are what an in-process graph builds.
NODES: dict[str, tuple[str, str]] = {
    "sim_robot": ("sim_robot", "SimRobotNode"),
    "joy_input": ("joy_input", "JoyInputNode"),
    "mapper": ("mapper", "MapperNode"),
    "mode_switch": ("mode_switch", "ModeSwitchNode"),
    "joy_player": ("joy_player", "JoyPlayerNode"),
    "joy_script": ("joy_script", "JoyScriptNode"),
    "joystick": ("joystick", "JoystickNode"),
    "gripper_button": ("gripper_button", "GripperButtonNode"),
    "task_monitor": ("task_monitor", "TaskMonitorNode"),
    "record_demo": ("record_demo", "RecordDemoNode"),
    "sim_user": ("sim_user", "SimUserNode"),
    "study": ("study", "StudyNode"),
    "hand_path_recorder": ("hand_path_recorder", "HandPathRecorderNode"),
    "run_recorder": ("run_recorder", "RunRecorderNode"),
    "trial_watch": ("trial_watch", "TrialWatchNode"),
    "cmd_guard": ("cmd_guard", "CmdGuardNode"),
}
GRAPH_LOGGERS = tuple(NODES)  # every node a graph may hold logs under its own name


def node_class(name: str) -> type:
    module, cls = NODES[name]
    return getattr(importlib.import_module(f"actionmap_teleop.nodes.{module}"), cls)


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph: which (a key of NODES) and its parameter overrides."""

    name: str
    overrides: dict[str, Any] = field(default_factory=dict)

    def build(self, context) -> Any:
        return node_class(self.name)(context=context, overrides=dict(self.overrides) or None)

    def command(self, python: str = sys.executable, namespace: str = "/") -> list[str]:
        """The node as its own process, as its executable would run it, overrides as `-p`,
        in `namespace` (`-r __ns:=...`)."""
        ros_args = namespace_args(namespace)[1:]  # without its "--ros-args": one for all below
        for key, value in self.overrides.items():
            ros_args += ["-p", f"{key}:={_ros_arg_value(value)}"]
        cmd = [python, "-m", f"actionmap_teleop.nodes.{NODES[self.name][0]}"]
        return cmd + ["--ros-args", *ros_args] if ros_args else cmd


def _ros_arg_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_ros_arg_value(v) for v in value) + "]"
    return str(value)


# --- the interfaces ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Interface:
    """What turns the joystick into joint velocities: a learned map or mode switching."""

    name: str  # one of INTERFACES
    model: str | None = None  # a map file instead of the bundled models/<name>.pt
    allow_list: str | None = None  # trusted digests for `model`
    verify_model: bool = True  # False: load without checking the SHA-256 (development only)

    def __post_init__(self) -> None:
        if self.name not in INTERFACES:
            raise ValueError(f"unknown interface {self.name!r}; expected one of {', '.join(INTERFACES)}")

    @property
    def learned(self) -> bool:
        return self.name != MODE_SWITCHING

    def model_overrides(self) -> dict[str, Any]:
        """The model parameters of the mapper (and of a simulated user driving the same map)."""
        overrides: dict[str, Any] = (
            {"model": self.model} if self.model else {"default_model": f"{self.name}.pt"})
        if self.allow_list:
            overrides["model_allow_list"] = self.allow_list
        if not self.verify_model:
            overrides["verify_model"] = False
        return overrides

    def nodes(self) -> list[NodeSpec]:
        if not self.learned:
            return [NodeSpec("mode_switch")]
        return [NodeSpec("joy_input"), NodeSpec("mapper", self.model_overrides())]


# --- the joystick sources ------------------------------------------------------------------------


@dataclass(frozen=True)
class JoySource:
    """Where /joy comes from: a bag, a script, a real joystick, a simulated user, or nobody."""

    kind: str = "bag"  # one of JOY_SOURCES
    file: str | None = None  # the bag folder (bag) or script file (script)
    device: str | None = None  # joystick device, e.g. /dev/input/js0
    loop: bool = False  # bag and script: start again at the end
    wait_for_subscribers: int = 0  # bag and script: start once this many subscribers matched
    overrides: dict[str, Any] = field(default_factory=dict)  # more parameters of that node

    def __post_init__(self) -> None:
        if self.kind not in JOY_SOURCES:
            raise ValueError(f"unknown joystick source {self.kind!r} ({', '.join(JOY_SOURCES)})")

    def nodes(self) -> list[NodeSpec]:
        if self.kind == "none":
            return []
        overrides: dict[str, Any] = {}
        if self.kind in ("bag", "script"):
            if self.loop:
                overrides["loop"] = True
            if self.wait_for_subscribers:
                overrides["wait_for_subscribers"] = self.wait_for_subscribers
            if self.file:
                overrides["bag_path" if self.kind == "bag" else "script_file"] = self.file
        elif self.kind == "joystick" and self.device:
            overrides["dev"] = self.device
        name = {"bag": "joy_player", "script": "joy_script", "joystick": "joystick", "sim_user": "sim_user"}
        return [NodeSpec(name[self.kind], {**overrides, **self.overrides})]


def live_loop(
    interface: Interface,
    joy: JoySource,
    *,
    gripper: bool = False,
    task_monitor: bool = False,
    recorder: dict[str, Any] | None = None,
    hand_path: bool = False,
    run_recorder: dict[str, Any] | None = None,
    trial_watch: bool = False,
    sim: dict[str, Any] | None = None,
    lockstep: bool = False,
    shaper: bool | None = None,
    robot: str = PANDA,
) -> list[NodeSpec]:
    """The teleop loop: sim robot, interface, the optional nodes, and the joystick source last.

    task_monitor: its trial starts when asked (its reset-trial service), not at launch.
    recorder: the study's StudyNode with these parameter overrides (None: no recorder).
    run_recorder: the RunRecorderNode (a run to render: `teleop --video`) with this run info.
    trial_watch: the TrialWatchNode (`teleop`: starts and ends the monitor's trial, keeps
    its outcome, tallies the status codes on /diagnostics).
    lockstep: the sim steps once per command, the mapper commands once per action and the
    source (a bag or the simulated user) sends one Joy per joint state: one causal chain,
    the same run however slow the machine (actionmap_teleop.ros.lockstep).
    shaper: the interface's command shaper (ros.command_output) on or off; None: off in
    lockstep (the replays and the simulated user's runs were recorded without it), else on
    as config/ sets it.
    robot: the arm (a bundled profile's name or a profile file): the `robot` parameter of every
    node of ROBOT_NODES in the loop (left to their config, the Panda, when PANDA).
    The joystick source comes last so that it is created once its subscribers exist.
    """
    sim = dict(sim or {})
    if lockstep:
        sim["lockstep"] = True
    specs = [NodeSpec("sim_robot", sim), *interface.nodes()]
    if lockstep:
        specs, joy = _in_lockstep(specs, interface, joy, sim)
    if shaper is not None or lockstep:
        commander = "mapper" if interface.learned else "mode_switch"
        specs = with_overrides(specs, {commander: {"shaper": bool(shaper)}})
    if gripper:
        specs.append(NodeSpec("gripper_button"))
    if task_monitor:
        specs.append(NodeSpec("task_monitor", {"start_on_launch": False}))
    if recorder is not None:
        specs.append(NodeSpec("study", dict(recorder)))
    if hand_path:
        specs.append(NodeSpec("hand_path_recorder"))
    if run_recorder is not None:
        specs.append(NodeSpec("run_recorder", dict(run_recorder)))
    if trial_watch:
        specs.append(NodeSpec("trial_watch"))
    return on_robot(specs + joy.nodes(), robot)


def on_robot(specs: Iterable[NodeSpec], robot: str = PANDA) -> list[NodeSpec]:
    """The graph on `robot`: its `robot` parameter for every node of ROBOT_NODES (none added for
    the Panda, every node's default, so the Panda's graph is the one it always was)."""
    specs = list(specs)
    if robot == PANDA:
        return specs
    return with_overrides(specs, {name: {"robot": robot} for name in ROBOT_NODES})


def sim_settings(sim: dict[str, Any] | None = None) -> dict[str, Any]:
    """The sim robot's parameters: config/sim_robot.yaml with `sim`'s overrides."""
    from actionmap_teleop.resources import config_file
    from actionmap_teleop.ros.params import load_yaml_parameters

    return {**load_yaml_parameters(config_file("sim_robot.yaml"), "sim_robot"), **(sim or {})}


def sim_tick_s(sim: dict[str, Any] | None = None) -> float:
    """One sim step, dt = 1 / rate_hz: a lockstep run's time per joint state."""
    return 1.0 / float(sim_settings(sim)["rate_hz"])


def _in_lockstep(specs: list[NodeSpec], interface: Interface, joy: JoySource,
                 sim: dict[str, Any]) -> tuple[list[NodeSpec], JoySource]:
    """The mapper and the source of a lockstep loop (the sim's settings from its YAML + `sim`)."""
    if joy.kind not in ("bag", "sim_user"):
        raise ValueError(f"lockstep needs a bag or the simulated user as the source, not {joy.kind}")
    states = sim_settings(sim)["joint_state_topic"]
    source = ({"lockstep": True, "pace_topic": states} if joy.kind == "bag"
              else {"lockstep": True, "tick_period": sim_tick_s(sim), "joint_state_topic": states})
    interface_node = "mapper" if interface.learned else "mode_switch"
    return (with_overrides(specs, {interface_node: {"lockstep": True}}),
            replace(joy, overrides={**joy.overrides, **source}))


def with_overrides(specs: Iterable[NodeSpec], overrides: dict[str, dict[str, Any]]) -> list[NodeSpec]:
    """The same graph with more parameter overrides for the nodes named in `overrides`."""
    return [NodeSpec(s.name, {**s.overrides, **overrides.get(s.name, {})}) for s in specs]


# --- running a graph in this process -------------------------------------------------------------


def namespace_args(namespace: str = "/") -> list[str]:
    """The ROS arguments that put a process's (or a context's) nodes in `namespace`; none for the root.
    Raises ValueError for a name ROS would refuse (rcl's own check, so the message is ROS's)."""
    if namespace in ("", "/"):
        return []
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(namespace)
    except Exception as err:  # rclpy's InvalidNamespaceException
        raise ValueError(f"namespace {namespace!r}: {str(err).splitlines()[0]}") from None
    return ["--ros-args", "-r", f"__ns:={namespace}"]


def keep_discovery_local() -> None:
    """Teleop traffic stays on this machine unless the user chose otherwise."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@contextlib.contextmanager
def quiet_loggers(names: Iterable[str] = GRAPH_LOGGERS) -> Iterator[None]:
    """While in the block, these nodes log only warnings and errors (start-up lines name the map:
    blinding). Logger levels belong to the process: they are put back after it, or a later
    graph in the same process (a test run's next test) would never log its INFO lines."""
    import rclpy.logging
    from rclpy.logging import LoggingSeverity

    previous = {name: rclpy.logging.get_logger_level(name) for name in names}
    for name in names:
        rclpy.logging.set_logger_level(name, LoggingSeverity.WARN)
    try:
        yield
    finally:
        for name, level in previous.items():
            rclpy.logging.set_logger_level(name, level)


class LiveGraph:
    """Nodes on one executor in a private rclpy context: `with LiveGraph(specs) as g: g["mapper"]`.

    Nodes are built in the order given; if one fails to build, those already built are
    destroyed and the error propagates. `hold` names nodes that are built but not added to
    the executor until `start(name)` (a simulated user whose clock starts with the trial).
    `namespace` (e.g. "/left") puts every node there, as `-r __ns:=/left` would: their relative
    topics and services move with it (/left/joy, /left/joint_states, ...), so two graphs run
    side by side on one domain.
    """

    def __init__(self, specs: Iterable[NodeSpec] = (), *, domain_id: int | None = None,
                 quiet: bool = False, hold: Iterable[str] = (), namespace: str = "/") -> None:
        self.specs = list(specs)
        self.domain_id = domain_id
        self.namespace = namespace
        self.quiet = quiet
        self.hold = set(hold)
        self.nodes: list = []

    def __enter__(self) -> LiveGraph:
        import rclpy
        from rclpy.context import Context

        from actionmap_teleop.ros.lean_executor import make_executor

        keep_discovery_local()
        self._quiet = quiet_loggers() if self.quiet else contextlib.nullcontext()
        self._quiet.__enter__()
        self.context = Context()
        rclpy.init(args=namespace_args(self.namespace), context=self.context, domain_id=self.domain_id)
        self.executor = make_executor(self.context)
        try:
            for spec in self.specs:
                node = spec.build(self.context)
                self.nodes.append(node)
                if spec.name not in self.hold:
                    self.executor.add_node(node)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc) -> None:
        import rclpy

        from actionmap_teleop.ros.runner import exit_node

        for node in self.nodes:  # a commander stops the arm while everything still runs
            exit_node(node)
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        self.nodes = []
        rclpy.shutdown(context=self.context)
        self._quiet.__exit__(None, None, None)

    def add(self, node):
        """Add a node (or build one from its NodeSpec) once the graph runs; destroyed with the graph."""
        if isinstance(node, NodeSpec):
            node = node.build(self.context)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def __getitem__(self, name: str):
        """The graph's node of that name."""
        found = [n for n in self.nodes if n.get_name() == name]
        if not found:
            raise KeyError(f"the graph has no node {name!r}")
        return found[0]

    def start(self, name: str) -> None:
        """Add a held node to the executor."""
        self.executor.add_node(self[name])

    def spin_once(self, timeout: float = 0.02) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(end - time.monotonic(), 0.0)))

    def spin_until(self, condition: Callable[[], bool], timeout: float = 5.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def discover(self) -> None:
        """Let the nodes find each other (DDS matching) before anything is timed."""
        self.spin_for(DISCOVERY_S)


# --- running a graph as processes ----------------------------------------------------------------


def start_processes(specs: Iterable[NodeSpec], env: dict[str, str] | None = None,
                    logs: dict[str, IO] | None = None, namespace: str = "/") -> dict[str, subprocess.Popen]:
    """Each node as its own process in `namespace` (stdout and stderr to logs[name], else discarded)."""
    env = dict(os.environ if env is None else env)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    procs = {}
    for spec in specs:
        out = (logs or {}).get(spec.name, subprocess.DEVNULL)
        procs[spec.name] = subprocess.Popen(spec.command(namespace=namespace), env=env, stdout=out,
                                            stderr=subprocess.STDOUT)
    return procs
