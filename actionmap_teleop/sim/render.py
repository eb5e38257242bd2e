"""Render a recorded run through the MuJoCo scene: an MP4 video and a frame-strip PNG.

Per frame at time t the joint positions of the run (sim/run_log.py) are set on the scene
model (sim/scene.py), the cup is put where /cup_state had it with the contents still in it,
`mj_forward` runs, and the off-screen renderer draws the frame; an overlay (PIL) names the
interface, the mode, the stick input, the sim's status, the gripper and the latest task
event. Nothing here runs a controller: rendering is after the run, in its own process. The arm is
the run's robot (`robot`: a profile, a bundled robot's name or a profile file; `run_robot`
reads it from the bag's /run_info, the Panda where a bag does not say), in the scene as
the sim placed it for that arm.

The GL backend must be chosen (sim/gl_backend.choose_backend) before mujoco is imported;
the `render` tool (cli/render.py) does that before it imports this module.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from actionmap_teleop.robot.profile import RobotProfile
from actionmap_teleop.sim.cup import _content_layout, quat_to_mat
from actionmap_teleop.sim.run_log import (
    ACTION,
    CUP_STATE,
    GRIPPER,
    JOY,
    MODE,
    ROBOT_STATUS,
    TASK_EVENTS,
    TASK_OUTCOME,
    RecordedRun,
)
from actionmap_teleop.sim.scene import SceneConfig, build_model, load_scene_for, resolve_profile

PANDA = "panda"  # the robot of a bag whose /run_info names none (recorded before robot profiles)

EVENT_SHOWN_S = 3.0  # a task event stays on screen this long
HIDDEN_Z = -50.0  # content spheres poured out of the cup are not drawn (their landing is not recorded)
BACKGROUND = (20, 22, 26)
# Off-screen quality: MuJoCo's defaults (4096² shadow maps, 4x multisampling) cost most of a
# frame on a software renderer (Mesa llvmpipe); these halve it or better and still look smooth.
SHADOW_SIZE = 1024
MULTISAMPLES = 2


@dataclass(frozen=True)
class Camera:
    """A free camera looking at `lookat` (base frame) from `distance` m, angles in degrees."""

    lookat: tuple[float, float, float] = (0.3, 0.02, 0.3)
    distance: float = 1.95
    azimuth: float = 200.0
    elevation: float = -24.0

    def mjv(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance, cam.azimuth, cam.elevation = self.distance, self.azimuth, self.elevation
        return cam


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); both even (H.264 in yuv420p needs it) and 16..4096."""
    w, sep, h = text.lower().partition("x")
    try:
        width, height = int(w), int(h)
    except ValueError:
        raise ValueError(f"size must be WIDTHxHEIGHT, e.g. 640x480; got {text!r}") from None
    if not sep or not (16 <= width <= 4096 and 16 <= height <= 4096) or width % 2 or height % 2:
        raise ValueError(f"size must be WIDTHxHEIGHT with even sides in 16..4096; got {text!r}")
    return width, height


def frame_times(duration: float, fps: float) -> np.ndarray:
    """The frame times 0, 1/fps, ... up to the run's end."""
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    return np.arange(int(math.floor(duration * fps + 1e-9)) + 1) / fps


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError, ImportError):  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def _event_text(doc: dict) -> str:
    name = str(doc.get("event", "?"))
    extra = {k: v for k, v in doc.items() if k in ("fraction", "location", "mode", "reason", "count")}
    if "fraction" in extra:
        extra["fraction"] = f"{float(extra['fraction']):.0%}"
    return name + (" (" + ", ".join(f"{k} {v}" for k, v in extra.items()) + ")" if extra else "")


def run_robot(run: RecordedRun) -> str:
    """The robot a run was recorded on: its /run_info's "robot", else the Panda."""
    robot = run.info.get("robot")
    return robot if isinstance(robot, str) and robot else PANDA


class ScenePose:
    """Puts the scene in a state: joint positions by name, the cup where a /cup_state (JSON dict)
    has it with the contents still in it (the scene's place, full, without one); RunRenderer
    uses it per frame and the live participant view per message."""

    def __init__(self, model: mujoco.MjModel, scene: SceneConfig) -> None:
        self.model = model
        self._joint_qpos = {model.joint(j).name: int(model.jnt_qposadr[j]) for j in range(model.njnt)}
        self._cups = {o.name: o for o in scene.objects if o.graspable}
        self._contents = {  # a cup's content spheres: their layout in the cup and mocap ids
            o.name: (_content_layout(o), [int(model.body(f"{o.name}_content{i}").mocapid[0])
                                          for i in range(o.contents.count)])
            for o in self._cups.values() if o.contents is not None}

    def apply(self, data: mujoco.MjData, joints: dict[str, float], state) -> None:
        for name, q in joints.items():
            adr = self._joint_qpos.get(name)
            if adr is not None:
                data.qpos[adr] = q
        for name, obj in self._cups.items():
            if isinstance(state, dict) and state.get("cup", name) == name and "position" in state:
                position = np.array(state["position"], dtype=float)
                quat = np.array(state.get("quaternion", (1, 0, 0, 0)), dtype=float)
                in_cup = float((state.get("contents") or {}).get("cup", 1.0))
            else:  # no cup state recorded: where the scene puts it, full
                position, quat, in_cup = np.array(obj.position, dtype=float), np.array([1.0, 0, 0, 0]), 1.0
            adr = self._joint_qpos[f"{name}_free"]
            data.qpos[adr:adr + 3] = position
            data.qpos[adr + 3:adr + 7] = quat
            if name in self._contents:
                layout, ids = self._contents[name]
                kept = int(round(in_cup * len(layout)))
                spheres = np.full((len(layout), 3), (0.0, 0.0, HIDDEN_Z))
                spheres[:kept] = position + layout[:kept] @ quat_to_mat(quat).T
                data.mocap_pos[ids] = spheres
        mujoco.mj_forward(self.model, data)


class RunRenderer:
    """Draws frames of recorded runs: `with RunRenderer(640, 480) as r: r.frame(run, t)`.
    `robot`: the arm drawn (None: the Panda); `scene`: None for the one placed for it."""

    def __init__(self, width: int, height: int, scene: SceneConfig | None = None,
                 camera: Camera | None = None, overlay: bool = True,
                 robot: RobotProfile | str | None = None) -> None:
        profile = resolve_profile(robot)
        self.scene = scene or load_scene_for(profile)
        self.model = copy.copy(build_model(self.scene, profile))  # private: the shared model is not modified
        self.model.vis.quality.shadowsize = SHADOW_SIZE
        self.model.vis.quality.offsamples = MULTISAMPLES
        # The off-screen framebuffer must hold the image (the model's default is 640x480).
        self.model.vis.global_.offwidth = max(int(self.model.vis.global_.offwidth), width)
        self.model.vis.global_.offheight = max(int(self.model.vis.global_.offheight), height)
        self.data = mujoco.MjData(self.model)
        self.width, self.height = width, height
        self.overlay = overlay
        self.camera = (camera or Camera()).mjv()
        self._renderer = mujoco.Renderer(self.model, height, width)
        self._pose = ScenePose(self.model, self.scene)
        self._font = _font(max(9, height // 26))
        self._line = self._font.getbbox("Ag")[3] + max(2, height // 160)
        mujoco.mj_forward(self.model, self.data)

    def __enter__(self) -> RunRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the GL context now (its destructor at exit prints ctypes errors otherwise)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- the scene -------------------------------------------------------------------------------
    def _set_state(self, run: RecordedRun, t: float) -> None:
        self._pose.apply(self.data, run.joints_at(t), run.stream(CUP_STATE).at(t))

    def frame(self, run: RecordedRun, t: float) -> np.ndarray:
        """The (height, width, 3) uint8 image of the run at time t (s from its start)."""
        self._set_state(run, t)
        self._renderer.update_scene(self.data, self.camera)
        image = self._renderer.render()
        if self.overlay:
            image = self._draw_overlay(image, run, t)
        return image

    # --- the overlay -----------------------------------------------------------------------------
    def overlay_lines(self, run: RecordedRun, t: float) -> list[str]:
        interface = run.info.get("interface") or "run"
        lines = [f"{interface}   t = {t:5.1f} s"]
        mode = run.stream(MODE).at(t)
        if mode:
            lines.append(f"mode: {mode}")
        stick = run.stream(ACTION).at(t) or run.stream(JOY).at(t)
        if stick is not None:
            axes = stick[0][:2]
            lines.append(("action" if run.stream(ACTION) else "stick") + ": "
                         + " ".join(f"{a:+.2f}" for a in axes))
        gripper = run.stream(GRIPPER).at(t)
        if gripper is not None:
            lines.append("gripper: " + ("closed" if gripper else "open"))
        status = run.stream(ROBOT_STATUS).at(t)
        if status:
            lines.append(f"sim: {status.partition(':')[0]}")  # the code; the reason is in the bag
        for _when, doc in reversed(run.stream(TASK_EVENTS).since(t, EVENT_SHOWN_S)):
            if isinstance(doc, dict):
                lines.append(f"event: {_event_text(doc)}")
                break
        outcome = run.stream(TASK_OUTCOME).at(t)
        if isinstance(outcome, dict) and "outcome" in outcome:
            lines.append(f"outcome: {outcome['outcome']}")
        return lines

    def _fit(self, draw: ImageDraw.ImageDraw, line: str, width: float) -> str:
        """The line, cut with '..' to `width` pixels."""
        if draw.textlength(line, font=self._font) <= width:
            return line
        while len(line) > 1 and draw.textlength(line + "..", font=self._font) > width:
            line = line[:-1]
        return line + ".."

    def _draw_overlay(self, image: np.ndarray, run: RecordedRun, t: float) -> np.ndarray:
        img = Image.fromarray(image)
        draw = ImageDraw.Draw(img, "RGBA")
        pad = max(3, self.height // 80)
        lines = [self._fit(draw, line, 0.62 * self.width) for line in self.overlay_lines(run, t)]
        width = max(draw.textlength(line, font=self._font) for line in lines)
        draw.rectangle((0, 0, width + 2 * pad, len(lines) * self._line + 2 * pad), fill=(0, 0, 0, 150))
        for k, line in enumerate(lines):
            draw.text((pad, pad + k * self._line), line, font=self._font, fill=(255, 255, 255, 255))
        stick = run.stream(ACTION).at(t) or run.stream(JOY).at(t)
        if stick is not None and len(stick[0]) >= 2:
            r = max(8, self.height // 12)
            cx, cy = self.width - r - 2 * pad, self.height - r - 2 * pad
            draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=(0, 0, 0, 120), outline=(255, 255, 255, 200))
            x, y = np.clip(stick[0][:2], -1.0, 1.0)
            dx, dy = cx - x * r, cy - y * r  # Joy: axis 0 positive left, axis 1 positive up
            d = max(2, r // 5)
            draw.ellipse((dx - d, dy - d, dx + d, dy + d), fill=(255, 200, 40, 255))
        return np.asarray(img)


# --- outputs ---------------------------------------------------------------------------------------


@dataclass
class RenderStats:
    frames: int
    seconds: float

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("inf")


def render_video(run: RecordedRun, out: str | Path, fps: float, size: tuple[int, int], *,
                 overlay: bool = True, camera: Camera | None = None, scene: SceneConfig | None = None,
                 progress: Callable[[Iterable], Iterable] | None = None,
                 robot: RobotProfile | str | None = None) -> RenderStats:
    """Write the run as an H.264 MP4 (imageio-ffmpeg's own ffmpeg) at `fps`, `size` = (w, h);
    the arm is `robot`, else the run's (run_robot)."""
    import imageio.v2 as imageio

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    times = frame_times(run.duration, fps)
    start = time.perf_counter()
    robot = robot or run_robot(run)
    with RunRenderer(*size, scene=scene, camera=camera, overlay=overlay, robot=robot) as renderer:
        writer = imageio.get_writer(out, fps=fps, codec="libx264", macro_block_size=2,
                                    pixelformat="yuv420p", ffmpeg_log_level="error")
        try:
            for t in progress(times) if progress else times:
                writer.append_data(renderer.frame(run, float(t)))
        finally:
            writer.close()
    return RenderStats(len(times), time.perf_counter() - start)


def render_strip(run: RecordedRun, out: str | Path, frames: int, size: tuple[int, int], *,
                 overlay: bool = True, camera: Camera | None = None,
                 scene: SceneConfig | None = None, robot: RobotProfile | str | None = None) -> RenderStats:
    """A PNG of `frames` frames side by side, equally spaced from the run's start to its end;
    the arm is `robot`, else the run's (run_robot)."""
    if frames < 1:
        raise ValueError(f"a strip needs at least one frame, got {frames}")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    times = np.linspace(0.0, run.duration, frames)
    start = time.perf_counter()
    robot = robot or run_robot(run)
    with RunRenderer(*size, scene=scene, camera=camera, overlay=overlay, robot=robot) as renderer:
        images = [renderer.frame(run, float(t)) for t in times]
    gap = 2
    strip = np.full((size[1], frames * size[0] + (frames - 1) * gap, 3), BACKGROUND, dtype=np.uint8)
    for k, image in enumerate(images):
        strip[:, k * (size[0] + gap):k * (size[0] + gap) + size[0]] = image
    Image.fromarray(strip).save(out, optimize=True)
    return RenderStats(frames, time.perf_counter() - start)
