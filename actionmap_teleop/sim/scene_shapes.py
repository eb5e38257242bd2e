"""The study scene as plain shapes, for viewers: what `/scene_markers` draws (ROS-free).

The same geometry scene.py compiles into MuJoCo, in the base frame (the arm's root link:
the shapes do not depend on the arm):
the table (its top at z = 0), each box and static cylinder, each container as its floor
and four walls, each graspable cup as a cylinder at its current pose and its contents
as spheres where they are (in the cup, falling or landed). Sizes are full extents
(a cylinder's are diameter, diameter, height); quaternions are (w, x, y, z), MuJoCo's
order; colours are the scene's rgba.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from actionmap_teleop.sim.cup import Cup
from actionmap_teleop.sim.scene import TABLE_BODY, SceneConfig, SceneObject

BOX, CYLINDER, SPHERES = "box", "cylinder", "spheres"
IDENTITY = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Shape:
    """One drawn primitive of a scene object (`object`: its name, or "table").

    `kind` BOX or CYLINDER: centred at `position`, rotated by `quaternion`, of full extents
    `size`. SPHERES: one sphere of diameter size[0] at each of `points`.
    """

    object: str
    kind: str
    position: tuple[float, float, float]
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    quaternion: tuple[float, float, float, float] = IDENTITY
    points: tuple[tuple[float, float, float], ...] = ()


def _tuple(values) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _object_shapes(obj: SceneObject) -> list[Shape]:
    """A static object's shapes, as scene._add_object builds its geoms."""
    if obj.shape in (BOX, CYLINDER):
        return [Shape(obj.name, obj.shape, obj.position, obj.size, obj.rgba)]
    sx, sy, sz = obj.size  # a container: open at the top
    w = obj.wall
    centre = np.array(obj.position)
    parts = [((0.0, 0.0, (w - sz) / 2), (sx, sy, w))]
    for sign in (-1, 1):
        parts.append(((sign * (sx - w) / 2, 0.0, 0.0), (w, sy, sz)))
        parts.append(((0.0, sign * (sy - w) / 2, 0.0), (sx - 2 * w, w, sz)))
    return [Shape(obj.name, BOX, _tuple(centre + offset), size, obj.rgba) for offset, size in parts]


def _cup_shapes(obj: SceneObject, cup: Cup | None) -> list[Shape]:
    """A cup's cylinder at its current pose (its scene pose without a Cup), and its contents."""
    if cup is None:
        return [Shape(obj.name, CYLINDER, obj.position, obj.size, obj.rgba)]
    shapes = [Shape(obj.name, CYLINDER, _tuple(cup.position), obj.size, obj.rgba, _tuple(cup.quaternion))]
    if cup.count:
        c = obj.contents
        points = tuple(_tuple(p) for p in cup.particle_positions())
        d = 2 * c.radius
        shapes.append(Shape(obj.name, SPHERES, (0.0, 0.0, 0.0), (d, d, d), c.rgba, points=points))
    return shapes


def static_shapes(scene: SceneConfig) -> list[Shape]:
    """The table and every object that never moves (all but the graspable ones)."""
    tx, ty, tz = scene.table_size
    cx, cy = scene.table_center_xy
    shapes = [Shape(TABLE_BODY, BOX, (cx, cy, -tz / 2), scene.table_size, scene.table_rgba)]
    for obj in scene.objects:
        if not obj.graspable:
            shapes += _object_shapes(obj)
    return shapes


def cup_shapes(scene: SceneConfig, cups: Mapping[str, Cup] | None = None) -> list[Shape]:
    """The graspable objects where `cups` (PandaSim.cups) has them now, with their contents;
    without a Cup, at their start pose and without contents."""
    shapes: list[Shape] = []
    for obj in scene.objects:
        if obj.graspable:
            shapes += _cup_shapes(obj, (cups or {}).get(obj.name))
    return shapes


def scene_shapes(scene: SceneConfig, cups: Mapping[str, Cup] | None = None) -> list[Shape]:
    """static_shapes, then cup_shapes: the whole scene."""
    return static_shapes(scene) + cup_shapes(scene, cups)


def cups_state(cups: Mapping[str, Cup]) -> np.ndarray:
    """Everything of the cups that moves (pose, content positions) as one vector: what a
    viewer's picture of the scene must follow."""
    parts = [np.concatenate([c.position, c.quaternion, c.particle_positions().reshape(-1)])
             for c in cups.values()]
    return np.concatenate(parts) if parts else np.zeros(0)
