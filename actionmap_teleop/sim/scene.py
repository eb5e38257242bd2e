"""The MuJoCo model of the user-study scene: an arm from its URDF, on a table, with objects.

The arm is example-robot-data's panda.urdf compiled by MuJoCo (its collision STL
meshes; the DAE visuals are dropped because MuJoCo cannot read them). World = the
robot base frame = the URDF's root link, standing on the table top at z = 0, so body poses
read from MuJoCo are in the frame `PandaKinematics` uses. The objects (a blue box
with a cup on it, a red container, a green bin) are described in `config/scene.yaml`.

Static objects are bodies without joints. A `graspable` object (the cup, a cylinder) is
a free body (a free joint named `<name>_free`) whose pose PandaSim sets: its collision
cylinder is in geom group 3 (not drawn by default) and a hollow cup of the same size,
without collisions, is what is drawn. Its `contents` (small spheres) are mocap bodies
`<name>_content<i>` without collisions, placed by PandaSim (see actionmap_teleop/sim/cup.py).

`build_model()` compiles (and caches) the model; `build_spec()` returns the uncompiled
`mujoco.MjSpec` for code that wants to add to the scene before compiling.

Any profiled arm (robot/profile.py; default: the Panda, whose model is built exactly as
before) stands at the same place: `SimRobot` (`sim_robot(profile)`) names its MuJoCo bodies
and joints. An arm whose profile says `gripper: generic` gets a two-finger parallel gripper
at its grasp point (`add_generic_gripper`): a palm body `<robot>_gripper` whose origin is the
grasp point (z: the grasp frame's approach axis, y: the closing direction), and two fingers
`<robot>_finger1/2` on slide joints `<robot>_finger_joint1/2` (0 = closed, 0.04 m = open,
each finger's inner face that far from the centre line, as the Panda's fingers).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
import yaml

from actionmap_teleop.resources import config_file
from actionmap_teleop.robot import urdf as urdf_files
from actionmap_teleop.robot.profile import RobotProfile, default_profile, load_profile

TABLE_BODY = "table"
FLOOR_GEOM = "floor"
SHAPES = ("box", "cylinder", "container")
_OBJECT_KEYS = {"name", "shape", "size", "xy", "stands_on", "rgba", "graspable", "wall", "contents"}
_CONTENTS_KEYS = {"count", "fill", "radius", "rgba"}
HIDDEN_GROUP = 3  # geom group mujoco's default visual options do not draw
CUP_WALL_SEGMENTS = 16
_TABLE_KEYS = {"size", "center_xy", "height", "rgba"}
_SCENE_KEYS = {"table", "objects"}
# The generic gripper (module docstring), in its palm body's frame (origin: the grasp point).
FINGER_STROKE = 0.04  # m per finger: open, as the Panda's
FINGER_HALF = (0.01, 0.005, 0.0275)  # half extents: 2 cm wide, 1 cm thick, 5.5 cm long
FINGER_Z = -0.0175  # finger centre: the pads reach 1 cm past the grasp point, 4.5 cm back
PALM_BOTTOM = -0.045  # the palm's face, 4.5 cm behind the grasp point (the Panda's: 3.8 cm)
PALM_HALF = (0.02, 0.055, 0.0125)
MOUNT_RADIUS = 0.03  # a cylinder from the flange to the palm


@dataclass(frozen=True)
class SimRobot:
    """The arm as the MuJoCo scene has it: which bodies and joints are whose (see sim_robot())."""

    profile: RobotProfile
    is_panda: bool  # the Panda's profile: built exactly as before profiles existed
    arm_joints: tuple[str, ...]
    finger_joints: tuple[str, ...]
    hand_body: str  # the profile's hand frame
    grip_body: str  # the grasp point: where a cup is held
    closing_body: str  # the fingers close along this body's y axis (the grasp rule's direction)
    finger_bodies: tuple[str, ...]
    robot_bodies: tuple[str, ...]  # every body of the arm and its gripper
    urdf_bodies: tuple[str, ...]  # the URDF's links, as MuJoCo bodies (no gripper)
    root_bodies: tuple[str, ...]  # the URDF's links standing on the world (the table)
    wrist_bodies: tuple[str, ...]  # the bodies the last arm joint moves (the gripper's mount)
    finger_open: float = FINGER_STROKE
    finger_closed: float = 0.0

    @property
    def name(self) -> str:
        return self.profile.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """What /joint_states carries: the arm joints, then the finger joints."""
        return self.arm_joints + self.finger_joints

    @property
    def gripper_bodies(self) -> tuple[str, ...]:
        return tuple(b for b in self.robot_bodies if b not in self.urdf_bodies)


def resolve_profile(profile: RobotProfile | str | None) -> RobotProfile:
    """A profile, a bundled robot's name or a profile file, or None: the Panda's."""
    if profile is None:
        return default_profile()
    return profile if isinstance(profile, RobotProfile) else load_profile(profile)


def sim_robot(profile: RobotProfile | str | None = None) -> SimRobot:
    """The SimRobot of a profile (None: the Panda); ValueError for a gripper the sim lacks."""
    return _sim_robot(resolve_profile(profile))


@lru_cache(maxsize=16)
def _sim_robot(profile: RobotProfile) -> SimRobot:
    kind = profile.gripper.kind
    if profile == default_profile():
        return _panda_robot(profile)
    if kind != "generic":
        what = f"gripper joints {list(profile.gripper.joints)}" if kind == "joints" else "no gripper"
        raise ValueError(
            f"robot {profile.name}: the sim cannot simulate its gripper ({kind}: {what}); it simulates the "
            "Panda's fingers and the generic two-finger gripper (profile `gripper: generic`)"
        )
    model = mujoco.MjSpec.from_string(profile.mjcf_urdf()).compile()
    names = [model.body(i).name for i in range(model.nbody)]
    parent = model.body_parentid
    roots = tuple(names[i] for i in range(1, model.nbody) if parent[i] == 0)
    last = model.jnt_bodyid[model.joint(profile.arm_joints[-1]).id]
    wrist = [i for i in range(1, model.nbody) if _moved_only_by(model, i, last)]
    r = profile.name
    gripper = (f"{r}_gripper", f"{r}_finger1", f"{r}_finger2")
    return SimRobot(
        profile, False, profile.arm_joints, (f"{r}_finger_joint1", f"{r}_finger_joint2"), profile.hand_frame,
        gripper[0], gripper[0], gripper[1:], tuple(names[1:]) + gripper, tuple(names[1:]), roots,
        tuple(names[i] for i in wrist),
    )


def _panda_robot(profile: RobotProfile) -> SimRobot:
    """The Panda's bodies, read from its URDF as MuJoCo compiles it: the fingers are the bodies
    the gripper joints move, the hand closes them, and the grasp frame (panda.yaml's grasp) is
    a body without geometry that counts as none of the robot's."""
    model = _panda_arm_model(profile.urdf_path())
    names = [model.body(i).name for i in range(model.nbody)]
    fingers = tuple(names[model.jnt_bodyid[model.joint(j).id]] for j in profile.gripper.joints)
    bodies = tuple(n for n in names[1:] if n != profile.grasp.frame)
    roots = tuple(names[i] for i in range(1, model.nbody) if model.body_parentid[i] == 0)
    last = model.jnt_bodyid[model.joint(profile.arm_joints[-1]).id]
    wrist = tuple(names[i] for i in range(1, model.nbody) if _moved_only_by(model, i, last))
    wrist = tuple(b for b in wrist if b != profile.grasp.frame) + fingers
    hand = profile.hand_frame
    return SimRobot(profile, True, profile.arm_joints, profile.gripper.joints, hand, profile.grasp.frame,
                    hand, fingers, bodies, bodies, roots, wrist)


def _moved_only_by(model: mujoco.MjModel, body: int, joint_body: int) -> bool:
    """Whether `body` is `joint_body` or a descendant of it joined to it by fixed links only."""
    while body != joint_body:
        if body == 0 or model.body_jntnum[body] > 0:
            return False
        body = model.body_parentid[body]
    return True


def __getattr__(name: str):
    """ROBOT_BODIES: the Panda's bodies (SimRobot.robot_bodies), read on first use."""
    if name == "ROBOT_BODIES":
        return sim_robot().robot_bodies
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_keys(entry: dict, allowed: set[str], what: str) -> None:
    """Unknown keys are typos (or `on:`, which YAML reads as True): refuse them."""
    unknown = [k for k in entry if k not in allowed]
    if unknown:
        raise ValueError(f"scene: unknown key(s) {unknown} in {what}; allowed: {sorted(allowed)}")


@dataclass(frozen=True)
class Contents:
    """What a cup holds: `count` small spheres standing for a fill level (`fill` of the
    cup's inner depth) that pours out as a liquid would (see sim/cup.py)."""

    count: int = 20
    fill: float = 0.6
    radius: float = 0.006  # of each sphere (m); for the picture and where they land
    rgba: tuple[float, float, float, float] = (0.45, 0.25, 0.1, 1.0)


@dataclass(frozen=True)
class SceneObject:
    """One static object. `position` is its centre in the base frame; `size` full extents."""

    name: str
    shape: str
    size: tuple[float, float, float]
    position: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    graspable: bool = False
    wall: float = 0.01  # containers and cups: wall (and floor) thickness
    stands_on: str | None = None  # the object below it; None = the table
    contents: Contents | None = None  # graspable cups only

    @property
    def top(self) -> float:
        """Height of the object's top above the table (z in the base frame)."""
        return self.position[2] + self.size[2] / 2


@dataclass(frozen=True)
class SceneConfig:
    """The table and the objects; hashable, so compiled models can be cached by it."""

    table_size: tuple[float, float, float]
    table_center_xy: tuple[float, float]
    table_height: float
    table_rgba: tuple[float, float, float, float]
    objects: tuple[SceneObject, ...]

    def object(self, name: str) -> SceneObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(f"no object {name!r} in the scene; have {[o.name for o in self.objects]}")


def _floats(value, n: int, what: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in value)
    if len(out) != n or not all(np.isfinite(out)):
        raise ValueError(f"scene: {what} must be {n} finite numbers, got {value!r}")
    return out


def parse_scene(doc: dict) -> SceneConfig:
    """A SceneConfig from the YAML document; raises ValueError naming a bad entry."""
    _check_keys(doc, _SCENE_KEYS, "the scene")
    table = doc.get("table") or {}
    _check_keys(table, _TABLE_KEYS, "table")
    table_size = _floats(table.get("size", (1.2, 1.6, 0.04)), 3, "table.size")
    objects: list[SceneObject] = []
    by_name: dict[str, SceneObject] = {}
    for i, entry in enumerate(doc.get("objects") or []):
        name = str(entry.get("name", f"object{i}"))
        _check_keys(entry, _OBJECT_KEYS, f"object {name!r}")
        shape = str(entry.get("shape", "box"))
        if shape not in SHAPES:
            raise ValueError(f"scene: object {name!r} has shape {shape!r}; use one of {SHAPES}")
        if name in by_name or name == TABLE_BODY or name.startswith("panda_"):
            raise ValueError(f"scene: object name {name!r} is taken")
        size = _floats(entry["size"], 3, f"{name}.size")
        if min(size) <= 0:
            raise ValueError(f"scene: {name}.size must be positive, got {size}")
        x, y = _floats(entry["xy"], 2, f"{name}.xy")
        support = entry.get("stands_on")  # not `on`: YAML 1.1 reads that key as True
        if support is None:
            base = 0.0
        elif support in by_name:  # supports must come first in the list
            base = by_name[support].top
        else:
            raise ValueError(f"scene: {name} stands on {support!r}, which is not listed before it")
        graspable = bool(entry.get("graspable", False))
        if graspable and shape != "cylinder":
            raise ValueError(f"scene: graspable object {name!r} must be a cylinder (a cup), not {shape!r}")
        wall = float(entry.get("wall", 0.01))
        if not (np.isfinite(wall) and 0 < wall < min(size) / 2):
            raise ValueError(f"scene: {name}.wall must be in (0, {min(size) / 2:g}), got {wall}")
        contents = _parse_contents(name, entry.get("contents"), graspable)
        obj = SceneObject(
            name=name,
            shape=shape,
            size=size,
            position=(x, y, base + size[2] / 2),
            rgba=_floats(entry.get("rgba", (0.6, 0.6, 0.6, 1.0)), 4, f"{name}.rgba"),
            graspable=graspable,
            wall=wall,
            stands_on=support,
            contents=contents,
        )
        objects.append(obj)
        by_name[name] = obj
    return SceneConfig(
        table_size=table_size,
        table_center_xy=_floats(table.get("center_xy", (0.3, 0.0)), 2, "table.center_xy"),
        table_height=float(table.get("height", 0.75)),
        table_rgba=_floats(table.get("rgba", (0.55, 0.4, 0.28, 1.0)), 4, "table.rgba"),
        objects=tuple(objects),
    )


def _parse_contents(name: str, entry, graspable: bool) -> Contents | None:
    if entry is None:
        return None
    if not graspable:
        raise ValueError(f"scene: only a graspable object (a cup) can have contents, not {name!r}")
    if not isinstance(entry, dict):
        raise ValueError(f"scene: {name}.contents must be a mapping with keys {sorted(_CONTENTS_KEYS)}")
    _check_keys(entry, _CONTENTS_KEYS, f"{name}.contents")
    default = Contents()
    contents = Contents(
        count=int(entry.get("count", default.count)),
        fill=float(entry.get("fill", default.fill)),
        radius=float(entry.get("radius", default.radius)),
        rgba=_floats(entry.get("rgba", default.rgba), 4, f"{name}.contents.rgba"),
    )
    if not 1 <= contents.count <= 200:
        raise ValueError(f"scene: {name}.contents.count must be in [1, 200], got {contents.count}")
    if not 0.0 < contents.fill <= 1.0:
        raise ValueError(f"scene: {name}.contents.fill must be in (0, 1], got {contents.fill}")
    if not 0.0 < contents.radius <= 0.02:
        raise ValueError(f"scene: {name}.contents.radius must be in (0, 0.02] m, got {contents.radius}")
    return contents


def load_scene(path: str | Path | None = None) -> SceneConfig:
    """The scene in `path`, or the package's config/scene.yaml when None or empty."""
    path = Path(path) if path else config_file("scene.yaml")
    return parse_scene(yaml.safe_load(path.read_text()) or {})


def load_scene_for(profile: RobotProfile | str | None = None, path: str | Path | None = None) -> SceneConfig:
    """The scene placed for an arm: `path` as it is, or (None or empty) the profile's scene
    file with its objects' x, y scaled by the profile's scene scale (robot/profile.py
    ScenePlacement). The Panda's: config/scene.yaml, as load_scene() reads it."""
    if path:
        return load_scene(path)
    placement = resolve_profile(profile).scene
    file = Path(placement.file)
    scene = load_scene(file if file.is_absolute() else config_file(placement.file))
    return scaled_scene(scene, placement.scale)


def scaled_scene(scene: SceneConfig, scale: float) -> SceneConfig:
    """The scene with every object's x, y multiplied by `scale` (about the base; heights, sizes
    and the table kept)."""
    if scale == 1.0:
        return scene
    objects = tuple(dataclasses.replace(o, position=(o.position[0] * scale, o.position[1] * scale,
                                                     o.position[2])) for o in scene.objects)
    return dataclasses.replace(scene, objects=objects)


def panda_mjcf_urdf(urdf: Path | None = None) -> str:
    """panda.urdf as MuJoCo can compile it: absolute STL paths, no DAE visuals.

    The <mujoco> extension keeps the fixed links (the flange, the hand and the grasp point)
    as bodies so the hand pose can be read directly, and keeps mesh paths as written.
    """
    urdf = urdf or default_profile().urdf_path()
    text = urdf.read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.DOTALL)
    text = text.replace("package://", str(urdf_files.share_dir_of(urdf)) + "/")
    extension = '<mujoco><compiler fusestatic="false" strippath="false"/></mujoco>'
    return re.sub(r"(<robot\b[^>]*>)", r"\1" + extension, text, count=1)


def _box(body, name: str, half: np.ndarray, pos=(0.0, 0.0, 0.0), material: str = "") -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=pos, material=material)


def _add_cup(spec: mujoco.MjSpec, obj: SceneObject, mat: str) -> None:
    """A free body: a hidden collision cylinder and a drawn hollow cup; its contents as mocap spheres."""
    body = spec.worldbody.add_body(name=obj.name, pos=obj.position)
    body.add_freejoint(name=f"{obj.name}_free")
    radius, half_height = obj.size[0] / 2, obj.size[2] / 2
    body.add_geom(name=obj.name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, half_height, 0],
                  material=mat, group=HIDDEN_GROUP, mass=0.2)
    w = obj.wall
    look = dict(contype=0, conaffinity=0, material=mat, mass=0.0)  # drawn, never in contact
    body.add_geom(name=f"{obj.name}_floor_look", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[radius, w / 2, 0], pos=[0, 0, w / 2 - half_height], **look)
    n = CUP_WALL_SEGMENTS
    mid = radius - w / 2
    for k in range(n):
        a = 2 * np.pi * k / n
        body.add_geom(name=f"{obj.name}_wall_look{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[w / 2, mid * np.tan(np.pi / n) + 1e-4, half_height],
                      pos=[mid * np.cos(a), mid * np.sin(a), 0], quat=[np.cos(a / 2), 0, 0, np.sin(a / 2)],
                      **look)
    if obj.contents is not None:
        c = obj.contents
        spec.add_material(name=f"{obj.name}_content_mat", rgba=c.rgba, specular=0.4, shininess=0.4)
        for i in range(c.count):
            part = spec.worldbody.add_body(name=f"{obj.name}_content{i}", pos=obj.position, mocap=True)
            part.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[c.radius, 0, 0], contype=0, conaffinity=0,
                          material=f"{obj.name}_content_mat")


def _add_object(spec: mujoco.MjSpec, obj: SceneObject) -> None:
    spec.add_material(name=f"{obj.name}_mat", rgba=obj.rgba, specular=0.3, shininess=0.3)
    mat = f"{obj.name}_mat"
    if obj.graspable:
        _add_cup(spec, obj, mat)
        return
    body = spec.worldbody.add_body(name=obj.name, pos=obj.position)
    sx, sy, sz = obj.size
    if obj.shape == "box":
        _box(body, obj.name, np.array(obj.size) / 2, material=mat)
    elif obj.shape == "cylinder":
        body.add_geom(
            name=obj.name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[sx / 2, sz / 2, 0], material=mat
        )
    else:  # container: open at the top
        w = obj.wall
        _box(body, f"{obj.name}_floor", np.array([sx, sy, w]) / 2, (0, 0, (w - sz) / 2), mat)
        for sign in (-1, 1):
            x_wall, y_wall = np.array([w, sy, sz]) / 2, np.array([sx - 2 * w, w, sz]) / 2
            _box(body, f"{obj.name}_wall_x{sign:+d}", x_wall, (sign * (sx - w) / 2, 0, 0), mat)
            _box(body, f"{obj.name}_wall_y{sign:+d}", y_wall, (0, sign * (sy - w) / 2, 0), mat)


def _add_looks(spec: mujoco.MjSpec, robot: SimRobot | None = None) -> None:
    """Lights, sky and materials: collision meshes alone render as a dark grey blob."""
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]
    spec.add_texture(
        name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.6, 0.75, 0.9], rgb2=[0.1, 0.15, 0.25], width=256, height=256,
    )
    spec.add_texture(
        name="checker", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.3, 0.32, 0.35], rgb2=[0.22, 0.24, 0.27], width=256, height=256,
    )
    floor = spec.add_material(name="floor_mat", texrepeat=[8, 8], reflectance=0.1)
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
    spec.add_material(name="panda_white", rgba=[0.92, 0.92, 0.95, 1], specular=0.5, shininess=0.5)
    spec.add_material(name="panda_dark", rgba=[0.2, 0.2, 0.22, 1], specular=0.3, shininess=0.3)
    robot = robot or sim_robot()
    # The Panda's fingers and its last link (wrist_bodies[0], the last arm joint's body) are dark.
    dark = (robot.finger_bodies + robot.wrist_bodies[:1]) if robot.is_panda else robot.gripper_bodies
    for geom in spec.geoms:
        body = geom.parent.name
        if body in robot.robot_bodies:
            geom.material = "panda_dark" if body in dark else "panda_white"
    for pos, direction in (([1.5, -1.0, 2.5], [-0.5, 0.35, -1]), ([-1.0, 1.2, 2.0], [0.5, -0.5, -1])):
        spec.worldbody.add_light(
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=pos, dir=direction,
            diffuse=[0.55, 0.55, 0.55], specular=[0.2, 0.2, 0.2], castshadow=True,
        )


def _name_robot_geoms(spec: mujoco.MjSpec, bodies: tuple[str, ...]) -> None:
    """The URDF's collision geoms are unnamed: call them <link>_collision<k> for messages."""
    count: dict[str, int] = {}
    for geom in spec.geoms:
        body = geom.parent.name
        if not geom.name and body in bodies:
            geom.name = f"{body}_collision{count.get(body, 0)}"
            count[body] = count.get(body, 0) + 1


def add_generic_gripper(spec: mujoco.MjSpec, robot: SimRobot) -> None:
    """The generic two-finger gripper (module docstring) at the profile's grasp point."""
    grasp = robot.profile.grasp
    palm = spec.body(grasp.frame).add_body(name=robot.grip_body, pos=list(grasp.offset))
    palm.add_geom(name=f"{robot.grip_body}_palm", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PALM_HALF),
                  pos=[0, 0, PALM_BOTTOM - PALM_HALF[2]])
    # The mount: from the grasp frame's origin (the flange) back along z to the palm's top.
    top = PALM_BOTTOM - 2 * PALM_HALF[2]
    flange = -float(grasp.offset[2])
    if top - flange > 1e-3:
        palm.add_geom(name=f"{robot.grip_body}_mount", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                      size=[MOUNT_RADIUS, (top - flange) / 2, 0], pos=[0, 0, (top + flange) / 2])
    for k, (body, joint) in enumerate(zip(robot.finger_bodies, robot.finger_joints, strict=True)):
        side = 1.0 if k == 0 else -1.0  # finger 1 on +y, finger 2 on -y; both open outwards
        finger = palm.add_body(name=body)
        finger.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, side, 0],
                         range=[robot.finger_closed, robot.finger_open])
        finger.add_geom(name=f"{body}_pad", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(FINGER_HALF),
                        pos=[0, side * FINGER_HALF[1], FINGER_Z], mass=0.015)


def _urdf_box(size, xyz) -> str:
    s, o = " ".join(f"{v:g}" for v in size), " ".join(f"{v:g}" for v in xyz)
    return (f'<visual><origin xyz="{o}"/><geometry><box size="{s}"/></geometry></visual>'
            f'<collision><origin xyz="{o}"/><geometry><box size="{s}"/></geometry></collision>')


def _urdf_link(name: str, mass: float, geometry: str) -> str:
    inertia = '<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>'
    return f'<link name="{name}"><inertial><mass value="{mass:g}"/>{inertia}</inertial>{geometry}</link>'


def gripper_urdf(robot: SimRobot) -> str:
    """The generic gripper as URDF links and joints (add_generic_gripper's boxes; the mount
    cylinder drawn as a box): a fixed joint at the grasp point, two prismatic finger joints."""
    grasp = robot.profile.grasp
    offset = " ".join(f"{v:g}" for v in grasp.offset)
    palm = _urdf_box([2 * h for h in PALM_HALF], (0, 0, PALM_BOTTOM - PALM_HALF[2]))
    parts = [
        _urdf_link(robot.grip_body, 0.3, palm),
        f'<joint name="{robot.grip_body}_joint" type="fixed"><parent link="{grasp.frame}"/>'
        f'<child link="{robot.grip_body}"/><origin xyz="{offset}"/></joint>',
    ]
    for k, (body, joint) in enumerate(zip(robot.finger_bodies, robot.finger_joints, strict=True)):
        side = 1.0 if k == 0 else -1.0
        pad = _urdf_box([2 * h for h in FINGER_HALF], (0, side * FINGER_HALF[1], FINGER_Z))
        parts += [
            _urdf_link(body, 0.015, pad),
            f'<joint name="{joint}" type="prismatic"><parent link="{robot.grip_body}"/><child link="{body}"/>'
            f'<axis xyz="0 {side:g} 0"/><limit lower="{robot.finger_closed:g}" upper="{robot.finger_open:g}" '
            'effort="20" velocity="0.2"/></joint>',
        ]
    return "\n  ".join(parts)


def robot_description(profile: RobotProfile | str | None = None) -> str:
    """What /robot_description carries for the sim's arm: the profile's URDF (mesh paths as
    file:// URIs), with the generic gripper's links appended for a `gripper: generic` arm, so
    its joints are the sim's /joint_states."""
    robot = sim_robot(profile)
    text = robot.profile.robot_description()
    if robot.profile.gripper.kind != "generic":
        return text
    head, tail = text.rsplit("</robot>", 1)
    comment = "<!-- actionmap_teleop's generic two-finger gripper (sim/scene.py), not in the URDF file -->"
    return f"{head}  {comment}\n  {gripper_urdf(robot)}\n</robot>{tail}"


def build_spec(scene: SceneConfig | None = None, urdf: Path | None = None,
               profile: RobotProfile | str | None = None) -> mujoco.MjSpec:
    """The uncompiled scene: the arm (default: the Panda) on the table with the objects, lights
    and materials. `urdf` replaces the profile's URDF file (same links)."""
    scene = scene or load_scene()
    robot = sim_robot(profile)
    if robot.is_panda:
        text = panda_mjcf_urdf(urdf)
    else:
        text = urdf_files.mjcf_urdf(urdf) if urdf is not None else robot.profile.mjcf_urdf()
    spec = mujoco.MjSpec.from_string(text)
    spec.modelname = "actionmap_teleop_scene"
    spec.compiler.discardvisual = False  # URDF's default would drop the floor and the materials
    _name_robot_geoms(spec, robot.robot_bodies)
    if robot.profile.gripper.kind == "generic":
        add_generic_gripper(spec, robot)
    tx, ty, tz = scene.table_size
    cx, cy = scene.table_center_xy
    spec.add_material(name="table_mat", rgba=scene.table_rgba, specular=0.2, shininess=0.2)
    table = spec.worldbody.add_body(name=TABLE_BODY, pos=[cx, cy, -tz / 2])
    _box(table, TABLE_BODY, np.array([tx, ty, tz]) / 2, material="table_mat")
    _add_looks(spec, robot)
    # The floor is only for looks: nothing can reach under the table, and it must not collide.
    spec.worldbody.add_geom(
        name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], pos=[0, 0, -scene.table_height],
        material="floor_mat", contype=0, conaffinity=0,
    )
    for obj in scene.objects:
        _add_object(spec, obj)
    for body1, body2 in neighbour_pairs(robot):
        spec.add_exclude(bodyname1=body1, bodyname2=body2)
    return spec


def neighbour_pairs(robot: SimRobot | None = None) -> list[tuple[str, str]]:
    """Body pairs whose contacts never count: touching by construction, not collisions.

    The Panda's (None): consecutive links from the base to the last arm joint's (their
    collision meshes overlap at every joint angle), the wrist's links (the last link and the
    geometry-less flange) with the hand, the hand and its fingers, the two fingers (their
    pads touch when closed) and the base standing on the table. Another arm's: _generic_pairs.
    """
    robot = robot or sim_robot()
    if not robot.is_panda:
        return _generic_pairs(robot)
    hand, fingers = robot.hand_body, robot.finger_bodies
    chain = robot.root_bodies + tuple(_joint_bodies(robot.profile.urdf_path(), robot.arm_joints))
    wrist = [b for b in robot.wrist_bodies if b != hand and b not in fingers]
    pairs = list(zip(chain[:-1], chain[1:], strict=True))
    pairs += [(w, hand) for w in wrist]
    pairs += [(hand, f) for f in fingers] + [fingers]
    pairs += [(root, TABLE_BODY) for root in robot.root_bodies]
    return pairs


@lru_cache(maxsize=2)
def _panda_arm_model(urdf: Path) -> mujoco.MjModel:
    """The Panda's URDF alone, compiled (shared: not to be modified)."""
    return mujoco.MjSpec.from_string(panda_mjcf_urdf(urdf)).compile()


def _joint_bodies(urdf: Path, joints: tuple[str, ...]) -> list[str]:
    """The MuJoCo body each of the Panda's joints moves, in the joints' order."""
    model = _panda_arm_model(urdf)
    return [model.body(model.jnt_bodyid[model.joint(j).id]).name for j in joints]


def _generic_pairs(robot: SimRobot) -> list[tuple[str, str]]:
    """Another arm's: each link and its parent link, the profile's ignore_collisions, the
    links standing on the world with the table, the gripper with the wrist it is mounted on,
    the palm with its fingers and the two fingers (touching when closed)."""
    spec = mujoco.MjSpec.from_string(robot.profile.mjcf_urdf())
    pairs = [(b.parent.name, b.name) for b in spec.bodies if b.name != "world" and b.parent.name != "world"]
    pairs += list(robot.profile.ignore_collisions)
    pairs += [(root, TABLE_BODY) for root in robot.root_bodies]
    if robot.gripper_bodies:
        pairs += [(w, g) for w in robot.wrist_bodies for g in robot.gripper_bodies]
        pairs += [(robot.grip_body, f) for f in robot.finger_bodies] + [robot.finger_bodies]
    unique: dict[frozenset, tuple[str, str]] = {}
    for pair in pairs:
        unique.setdefault(frozenset(pair), pair)
    return list(unique.values())


def build_model(scene: SceneConfig | None = None,
                profile: RobotProfile | str | None = None) -> mujoco.MjModel:
    """The compiled scene (None: config/scene.yaml) with the profile's arm (None: the Panda),
    cached per SceneConfig and profile. The model is shared: give each user its own MjData and
    do not modify it (`copy.copy` for a private one)."""
    robot = sim_robot(profile)
    return _compiled(scene or load_scene()) if robot.is_panda else _compiled_arm(scene or load_scene(), robot)


@lru_cache(maxsize=4)
def _compiled(scene: SceneConfig) -> mujoco.MjModel:
    return build_spec(scene).compile()


@lru_cache(maxsize=8)
def _compiled_arm(scene: SceneConfig, robot: SimRobot) -> mujoco.MjModel:
    return build_spec(scene, profile=robot.profile).compile()


def body_name(model: mujoco.MjModel, body_id: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id) or f"body{body_id}"


def geom_name(model: mujoco.MjModel, geom_id: int) -> str:
    """The geom's name (`<body>/geom<i>` for an unnamed one)."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom_id)
    return name or f"{body_name(model, model.geom_bodyid[geom_id])}/geom{geom_id}"
