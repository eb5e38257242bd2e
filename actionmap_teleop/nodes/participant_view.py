"""`participant_view`: the participant's window on a trial: the live scene, the blind label, the time left.

A process of its own (the `study` runner starts it with `--view`; never in the control loop):
it subscribes to the trial's joint states and cup state (best effort, keep last 1: a slow
frame drops stale states instead of queueing them) and to the study's view topic (a latched
std_msgs/String, JSON {"label", "left_s", "running"}: `view_message`), and draws the MuJoCo
scene into a GLFW window with MuJoCo's own renderer (no read-back: on a software GL the
swap is most of a frame), with the blind label (top left) and the time left (top right); in a
mode-switching trial also the current mode (bottom left, from `mode_topic`, latched, while
mode_switch publishes it: a participant must know what the stick moves, as a joystick's mode
LEDs show). It never learns the map: nothing it draws or logs can name it.

Frame rate: at most `fps`; what it reaches is logged every `report_s` ("participant view:
N frames/s at WxH"). Shadows, reflections and multisampling are off (on Mesa's llvmpipe
they cost most of a frame). The process lowers its own priority (`nice`): on a small machine
the control loop comes first and the view drops frames. `screen` picks the display's
monitor (GLFW's order), `fullscreen` fills it; another X screen is the DISPLAY it runs on.

Exits 0 on SIGINT/SIGTERM, when its window is closed or when its parent (the study) is gone;
1 with one FATAL line when no window can be opened (no DISPLAY, no GLX). Writes "ready" on
stdout once the window shows the scene, for the runner that waits for it.
"""

from __future__ import annotations

import math
import os
import sys
import time
from typing import Any

import rclpy
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from actionmap_teleop.cartesian.modes import MODES, Mode
from actionmap_teleop.ros import topics
from actionmap_teleop.ros.lean_executor import make_executor
from actionmap_teleop.ros.messages import parse_json_message
from actionmap_teleop.ros.node import PackageNode
from actionmap_teleop.ros.params import Param, declare_parameters
from actionmap_teleop.ros.runner import StopSignal
from actionmap_teleop.ros.throttled_log import ThrottledLogger

NODE_NAME = "participant_view"
VIEW_QOS: QoSProfile = topics.LATCHED_QOS  # a view that opens mid-trial still gets the label
DRAIN_CALLBACKS = 12  # per frame: the subscriptions' queues (sensor QoS keeps 5 each) and the label
WAITING_TEXT = "please wait"  # before the study's first message: no label yet
MODE_CHECK_S = 1.0  # how often the view asks whether mode_switch is still there (a graph query)

PARAMS = [
    Param("joint_state_topic", str, "the arm's joint states in (sensor_msgs/JointState)", read_only=True),
    Param("cup_state_topic", str, "the cup's task state in (std_msgs/String, JSON)", read_only=True),
    Param("mode_topic", str, "mode_switch's current mode in (std_msgs/String, latched); shown while "
          "mode_switch publishes it", read_only=True),
    Param("view_topic", str, "the study's blind label and time left in (std_msgs/String, JSON, latched)",
          read_only=True),
    Param("robot", str, "the arm drawn: a bundled robot profile or a profile YAML path", read_only=True),
    Param("width", int, "window width (px)", (160, 7680), True),
    Param("height", int, "window height (px)", (120, 4320), True),
    Param("fps", float, "frames per second at most", (1.0, 240.0), True),
    Param("screen", int, "the display's monitor to open on (0: the first, GLFW's order)", (0, 15), True),
    Param("fullscreen", bool, "fill that monitor", None, True),
    Param("nice", int, "niceness added to this process: the control loop comes first", (0, 19), True),
    Param("idle_priority", bool, "Linux SCHED_IDLE: the view draws only on CPU time nothing else wants",
          None, True),
    Param("report_s", float, "log the frame rate reached every this many s", (1.0, 3600.0), True),
]


def view_message(label: str, left_s: float, running: bool) -> String:
    """What the study publishes for the view: the blind label, the seconds left, whether the clock runs."""
    import json

    return String(data=json.dumps({"label": label, "left_s": round(float(left_s), 2), "running": running}))


def mode_text(mode: Mode) -> str:
    """What the participant reads for a mode: its place in the cycle and its name (the
    experimenter's screen names it the same way)."""
    return f"mode {MODES.index(mode) + 1} of {len(MODES)}: {mode.title}"


def clock_text(seconds: float) -> str:
    s = max(0, int(math.ceil(seconds - 1e-6)))
    return f"{s // 60:02d}:{s % 60:02d} left"


class ViewNode(PackageNode):
    """The view's subscriptions: the latest joint positions, cup state and study state."""

    def __init__(self, *, context=None) -> None:
        super().__init__(NODE_NAME, context=context)
        self.throttled = ThrottledLogger(self.get_logger())
        self.params = p = declare_parameters(self, PARAMS, f"{NODE_NAME}.yaml")
        self.joints: dict[str, float] = {}
        self.cup_state: dict[str, Any] | None = None
        self.view: dict[str, Any] | None = None
        self.view_at = 0.0  # time.monotonic() the view message came
        self.mode: Mode | None = None  # mode_switch's, while it runs (a mode-switching trial)
        self.mode_checked = 0.0
        self.changed = True  # the scene needs drawing again
        self.create_subscription(JointState, p["joint_state_topic"], self._on_joints, topics.SENSOR_QOS)
        self.create_subscription(String, p["cup_state_topic"], self._on_cup, topics.SENSOR_QOS)
        self.create_subscription(String, p["view_topic"], self._on_view, VIEW_QOS)
        self.create_subscription(String, p["mode_topic"], self._on_mode, topics.MODE_QOS)

    def _on_joints(self, msg: JointState) -> None:
        if len(msg.name) != len(msg.position):
            self.throttled.warn("bad-joints", "joint state: names and positions differ in length; ignored")
            return
        good = {n: q for n, q in zip(msg.name, msg.position, strict=True) if math.isfinite(q)}
        self.joints.update(good)
        self.changed = True

    def _on_cup(self, msg: String) -> None:
        doc = parse_json_message(msg.data)
        if doc is None:
            self.throttled.warn("bad-cup", "cup state is not a JSON object; ignored")
            return
        self.cup_state, self.changed = doc, True

    def _on_view(self, msg: String) -> None:
        doc = parse_json_message(msg.data)
        left = doc.get("left_s") if doc is not None else None
        if (doc is None or not isinstance(doc.get("label"), str) or not isinstance(left, (int, float))
                or not math.isfinite(left)):
            self.throttled.warn("bad-view", f"view message not {{label, left_s, running}}: {msg.data[:80]!r}")
            return
        if self.view is None or self.view.get("label") != doc["label"]:
            self.get_logger().info(f"showing {doc['label']!r}")
        self.view, self.view_at, self.changed = doc, time.monotonic(), True

    def _on_mode(self, msg: String) -> None:
        try:
            self.mode = Mode.from_label(msg.data)
        except ValueError as err:
            self.throttled.warn("bad-mode", f"mode topic: {err}; not shown")

    def mode_line(self, now: float) -> str:
        """The current mode, or "" when no mode_switch publishes one (a map's trial, between
        trials: its latched mode leaves with it)."""
        if self.mode is not None and now - self.mode_checked >= MODE_CHECK_S:
            self.mode_checked = now
            if self.count_publishers(self.params["mode_topic"]) == 0:
                self.mode = None
        return mode_text(self.mode) if self.mode is not None else ""

    def texts(self, now: float) -> tuple[str, str]:
        """The blind label and the time left (top left and right)."""
        if self.view is None:
            return WAITING_TEXT, ""
        left = float(self.view["left_s"]) - ((now - self.view_at) if self.view.get("running") else 0.0)
        return self.view["label"], clock_text(left)


class Window:
    """A GLFW window that MuJoCo draws the scene into (its own context; no off-screen copy)."""

    def __init__(self, node: ViewNode) -> None:
        import copy

        import glfw
        import mujoco

        from actionmap_teleop.sim.render import Camera, ScenePose
        from actionmap_teleop.sim.scene import build_model, load_scene_for, resolve_profile

        p = node.params
        self.glfw, self.mj = glfw, mujoco
        if not glfw.init():
            shown = os.environ.get("DISPLAY")
            raise RuntimeError(f"cannot open a window: GLFW found no display (DISPLAY={shown!r})")
        monitors = glfw.get_monitors() or []
        if p["screen"] >= len(monitors):
            raise ValueError(f"screen {p['screen']}: the display has {len(monitors)} monitor(s)")
        monitor = monitors[p["screen"]]
        glfw.window_hint(glfw.SAMPLES, 0)
        self.window = glfw.create_window(p["width"], p["height"], "participant view",
                                         monitor if p["fullscreen"] else None, None)
        if not self.window:
            raise RuntimeError("cannot open a window: GLFW could not create an OpenGL context (GLX)")
        if not p["fullscreen"]:
            x, y = glfw.get_monitor_pos(monitor)
            glfw.set_window_pos(self.window, x, y)
        glfw.make_context_current(self.window)
        glfw.swap_interval(0)  # paced by `fps`, not the display's refresh
        profile = resolve_profile(p["robot"] or None)
        scene = load_scene_for(profile)
        self.model = copy.copy(build_model(scene, profile))
        self.data = mujoco.MjData(self.model)
        self.pose = ScenePose(self.model, scene)
        self.camera = Camera().mjv()
        self.option = mujoco.MjvOption()
        self.scene = mujoco.MjvScene(self.model, maxgeom=2000)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            self.scene.flags[flag] = 0  # most of a frame on a software renderer
        self.context = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_200)

    def closed(self) -> bool:
        return bool(self.glfw.window_should_close(self.window))

    def draw(self, node: ViewNode, now: float) -> None:
        mj = self.mj
        if node.changed:
            self.pose.apply(self.data, node.joints, node.cup_state)
            node.changed = False
        width, height = self.glfw.get_framebuffer_size(self.window)
        viewport = mj.MjrRect(0, 0, width, height)
        mj.mjv_updateScene(self.model, self.data, self.option, None, self.camera, mj.mjtCatBit.mjCAT_ALL,
                           self.scene)
        mj.mjr_render(viewport, self.scene, self.context)
        label, left = node.texts(now)
        mj.mjr_overlay(mj.mjtFont.mjFONT_BIG, mj.mjtGridPos.mjGRID_TOPLEFT, viewport, label, "", self.context)
        if left:
            mj.mjr_overlay(mj.mjtFont.mjFONT_BIG, mj.mjtGridPos.mjGRID_TOPRIGHT, viewport, left, "",
                           self.context)
        mode = node.mode_line(now)
        if mode:
            mj.mjr_overlay(mj.mjtFont.mjFONT_BIG, mj.mjtGridPos.mjGRID_BOTTOMLEFT, viewport, mode, "",
                           self.context)
        self.glfw.swap_buffers(self.window)
        self.glfw.poll_events()

    def close(self) -> None:
        self.context.free()
        self.glfw.destroy_window(self.window)
        self.glfw.terminate()


def _loop(node: ViewNode, window: Window, stop: StopSignal, parent: int) -> None:
    executor = make_executor(node.context)
    executor.add_node(node)
    period = 1.0 / node.params["fps"]
    frames, since = 0, time.monotonic()
    next_frame = since
    try:
        while stop.requested is None and not window.closed() and os.getppid() == parent:
            now = time.monotonic()
            while now < next_frame:  # messages until the frame is due
                executor.spin_once(timeout_sec=next_frame - now)
                now = time.monotonic()
            for _ in range(DRAIN_CALLBACKS):  # behind (no time left to wait): what is queued, still
                executor.spin_once(timeout_sec=0.0)
            window.draw(node, now)
            frames += 1
            next_frame = max(next_frame + period, time.monotonic())  # behind: no catching up
            if now - since >= node.params["report_s"]:
                p = node.params
                node.get_logger().info(f"participant view: {frames / (now - since):.1f} frames/s at "
                                       f"{p['width']}x{p['height']} (at most {p['fps']:g})")
                frames, since = 0, now
    finally:
        executor.remove_node(node)


def _idle_priority(node: Any) -> None:
    """SCHED_IDLE for this process and the GL threads it starts later (they inherit it): nice
    alone still gave the view a share beside a busy loop on two cores, and late control cycles."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError) as err:  # not Linux, or refused
        node.get_logger().warning(f"idle_priority: SCHED_IDLE not available ({err}); nice only")


def main(args: list[str] | None = None) -> int:
    args = args if args is not None else sys.argv
    os.environ["MUJOCO_GL"] = "glfw"  # before mujoco is imported: the window's own GL, no EGL
    parent = os.getppid()
    stop = StopSignal()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = window = None
    try:
        node = ViewNode()
        os.nice(node.params["nice"])
        if node.params["idle_priority"]:
            _idle_priority(node)
        window = Window(node)
        window.draw(node, time.monotonic())
        print("ready", flush=True)
        _loop(node, window, stop, parent)
        return 0
    except (RuntimeError, ValueError, KeyError) as err:
        logger = node.get_logger() if node is not None else rclpy.logging.get_logger(NODE_NAME)
        logger.fatal(f"cannot start: {err}")
        return 1
    finally:
        if window is not None:
            window.close()
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
