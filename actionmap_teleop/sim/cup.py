"""The task's cup: held by a weld grasp, dropped ballistically, its contents poured like a liquid.

Deterministic and cheap (a few µs a step), no contact dynamics. The model:

- Grasp (a weld, not a physical grasp). The cup is *between the fingers* when the grip
  point (the Panda's between the fingertips; another arm's grasp point, where scene.py's
  generic gripper closes along the y axis it is given) is within `GRASP_RADIUS` of the cup's
  axis, at a height along the axis within the cup (`GRASP_BELOW_RIM_MIN` below the rim
  at least, `GRASP_ABOVE_BOTTOM` above the bottom), and the fingers close across the axis
  (their closing direction, the hand's y, within 60° of perpendicular to it). Closing
  fingers then stop at the cup's surface (finger position = outer radius) and, once
  there, the cup is welded to the hand: its pose relative to the hand is frozen and it
  follows the hand. Opening the gripper breaks the weld at once.
- Release. An unheld cup above the surface under it falls straight down (gravity, no
  drag, no sideways motion, its orientation kept) until its lowest point reaches that
  surface, then stands upright there (its heading kept). The surface under a point is
  the highest of: the table (the floor off the table), a box's or static cylinder's top,
  a container's floor inside its walls or its rim over a wall (`support_below`). Only
  the cup's centre decides: a cup centred inside the green bin's walls lands on its floor.
- Contents. `count` spheres stand for a liquid filling `fill` of the inner depth. A cup
  tilted by θ can hold at most V(θ) (the exact volume a cylinder holds below the plane
  through its lowest rim point, tabulated once), so while V(θ) is less than what is left
  the top spheres leave, one per step, from that lowest rim point (the lip) and fall
  straight down; each lands where it falls (`support_below`), and the place's name is
  where it is counted (`red_container`, `table`, ...). Contents never go back in.

Frames: everything in the base frame (= MuJoCo world); rotations are 3x3 matrices and
quaternions (w, x, y, z), MuJoCo's order.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from actionmap_teleop.sim.scene import SceneConfig, SceneObject
from actionmap_teleop.task.snapshot import FALLING, HAND, IN_CUP

GRAVITY = 9.81  # m/s^2
GRASP_RADIUS = 0.02  # m: grip point to the cup's axis (the fingers open 8 cm, the cup is 7 cm)
GRASP_ABOVE_BOTTOM = 0.01  # m: grip point at least this above the cup's bottom
GRASP_BELOW_RIM_MIN = 0.0  # m: ... and not above its rim
GRASP_MAX_AXIS_COS = 0.5  # |hand y . cup axis| below this: the fingers close across the cup
HELD_TOLERANCE = 0.002  # m: a held cup may press this deep into the scene (it stood on it)
FLOOR = "floor"
TABLE = "table"


def mat_to_quat(rotation: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(9))
    return quat


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def held_volume(tilt: float, radius: float, depth: float, n: int = 401) -> float:
    """Volume (m^3) an open cylinder (inner radius, depth) tilted by `tilt` rad holds without
    spilling: the part below the horizontal plane through its lowest rim point."""
    if tilt >= math.pi / 2:
        return 0.0
    x = np.linspace(-radius, radius, n)  # across the cup, towards the lip at x = +radius
    width = 2.0 * np.sqrt(np.maximum(radius**2 - x**2, 0.0))
    height = np.clip(depth - (radius - x) * math.tan(tilt), 0.0, depth)
    return float(np.trapezoid(width * height, x))


def support_below(scene: SceneConfig, x: float, y: float) -> tuple[float, str]:
    """Height (base frame z) and name of the highest static surface under the point (x, y)."""
    tx, ty, _ = scene.table_size
    cx, cy = scene.table_center_xy
    if abs(x - cx) > tx / 2 or abs(y - cy) > ty / 2:
        return -scene.table_height, FLOOR
    best, name = 0.0, TABLE
    for obj in scene.objects:
        if obj.graspable:
            continue
        px, py, pz = obj.position
        sx, sy, sz = obj.size
        dx, dy = abs(x - px), abs(y - py)
        if obj.shape == "cylinder":
            inside = math.hypot(x - px, y - py) <= sx / 2
            height = obj.top
        else:
            inside = dx <= sx / 2 and dy <= sy / 2
            height = obj.top
            if obj.shape == "container" and dx < sx / 2 - obj.wall and dy < sy / 2 - obj.wall:
                height = pz - sz / 2 + obj.wall  # on its floor, inside the walls
        if inside and height > best:
            best, name = height, obj.name
    return best, name


def _content_layout(obj: SceneObject) -> np.ndarray:
    """(count, 3) sphere centres in the cup frame, packed from the floor up, bottom layer
    first (the last rows are the top: they leave first)."""
    c = obj.contents
    inner = obj.size[0] / 2 - obj.wall - c.radius
    step = 2.0 * c.radius
    ring = [(0.0, 0.0)]
    r = step
    while r <= inner + 1e-9:
        k = max(int(2 * math.pi * r / step), 1)
        ring += [(r * math.cos(2 * math.pi * j / k), r * math.sin(2 * math.pi * j / k)) for j in range(k)]
        r += step
    bottom = -obj.size[2] / 2 + obj.wall + c.radius
    out = [
        (px, py, bottom + step * (i // len(ring)))
        for i, (px, py) in ((i, ring[i % len(ring)]) for i in range(c.count))
    ]
    return np.array(out, dtype=float)


class Cup:
    """One graspable cup's state: pose, grasp, fall and contents (see the module docstring)."""

    def __init__(self, obj: SceneObject, scene: SceneConfig) -> None:
        self.obj = obj
        self.scene = scene
        self.name = obj.name
        self.radius = obj.size[0] / 2
        self.half_height = obj.size[2] / 2
        inner_radius = self.radius - obj.wall
        inner_depth = obj.size[2] - obj.wall
        c = obj.contents
        self.count = c.count if c is not None else 0
        if c is not None:
            tilts = np.linspace(0.0, math.pi / 2, 181)
            full = math.pi * inner_radius**2 * inner_depth * c.fill
            self._tilts = tilts
            self._capacity = np.array(
                [min(held_volume(t, inner_radius, inner_depth) / full, 1.0) for t in tilts]
            )
            self._layout = _content_layout(obj)
            self._particle_radius = c.radius
        self.reset()

    # --- state -----------------------------------------------------------------------------------
    def reset(self) -> None:
        """On its start support, upright, full, not held."""
        self.position = np.array(self.obj.position, dtype=float)
        self.rotation = np.eye(3)
        self.held = False
        self.in_hand: tuple[np.ndarray, np.ndarray] | None = None  # (R, p) of the cup in the hand frame
        self.falling = False
        self.fall_speed = 0.0
        self.location = self.obj.stands_on or TABLE
        n = self.count
        self.in_cup = np.ones(n, dtype=bool)
        self.particle_position = np.zeros((n, 3))  # world, for those out of the cup
        self.particle_speed = np.zeros(n)  # downwards, m/s
        self.particle_place = [IN_CUP] * n

    @property
    def quaternion(self) -> np.ndarray:
        return mat_to_quat(self.rotation)

    @property
    def axis(self) -> np.ndarray:
        return self.rotation[:, 2]

    @property
    def tilt(self) -> float:
        """Angle (rad) between the cup's axis and straight up."""
        return float(math.acos(float(np.clip(self.axis[2], -1.0, 1.0))))

    def lowest_point(self, position: np.ndarray | None = None, rotation: np.ndarray | None = None) -> float:
        """z of the cylinder's lowest point."""
        position = self.position if position is None else position
        a = (self.rotation if rotation is None else rotation)[:, 2]
        return float(
            position[2] - self.half_height * abs(a[2]) - self.radius * math.sqrt(max(1 - a[2] ** 2, 0))
        )

    def clearance(self) -> float:
        """Height of the cup's lowest point above the surface under its centre (m)."""
        return self.lowest_point() - support_below(self.scene, self.position[0], self.position[1])[0]

    def contents(self) -> dict[str, float]:
        """Fractions of the contents by where they are: `cup`, `falling`, or the landing place's name."""
        if not self.count:
            return {}
        counts: dict[str, int] = {}
        for place in self.particle_place:
            counts[place] = counts.get(place, 0) + 1
        return {place: n / self.count for place, n in counts.items()}

    def particle_positions(self) -> np.ndarray:
        """(count, 3) world positions of the spheres (those in the cup move with it)."""
        if not self.count:
            return np.zeros((0, 3))
        out = self.particle_position.copy()
        inside = self.in_cup
        out[inside] = self.position + self._layout[inside] @ self.rotation.T
        return out

    # --- grasp -----------------------------------------------------------------------------------
    def between_fingers(self, grip_point: np.ndarray, hand_rotation: np.ndarray) -> bool:
        """Whether closing fingers at this grip point and hand orientation close around the cup."""
        if self.falling:
            return False
        local = self.rotation.T @ (np.asarray(grip_point) - self.position)
        if math.hypot(local[0], local[1]) > GRASP_RADIUS:
            return False
        if not (-self.half_height + GRASP_ABOVE_BOTTOM <= local[2] <= self.half_height - GRASP_BELOW_RIM_MIN):
            return False
        return abs(float(hand_rotation[:, 1] @ self.axis)) < GRASP_MAX_AXIS_COS

    def attach(self, hand_position: np.ndarray, hand_rotation: np.ndarray) -> None:
        """Weld the cup to the hand where it is now."""
        self.in_hand = (hand_rotation.T @ self.rotation, hand_rotation.T @ (self.position - hand_position))
        self.held, self.falling, self.fall_speed, self.location = True, False, 0.0, HAND

    def detach(self) -> None:
        """Let go: it falls from where it is (if above the surface under it)."""
        self.held, self.in_hand = False, None
        self.falling = self.clearance() > 1e-9
        self.fall_speed = 0.0
        self.location = FALLING
        if not self.falling:
            self._land()

    def pose_in_hand(
        self, hand_position: np.ndarray, hand_rotation: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) the held cup has with the hand at this pose."""
        rot, pos = self.in_hand
        return hand_position + hand_rotation @ pos, hand_rotation @ rot

    def follow(self, hand_position: np.ndarray, hand_rotation: np.ndarray) -> None:
        self.position, self.rotation = self.pose_in_hand(hand_position, hand_rotation)

    # --- physics ---------------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance the fall and the contents by dt (after the hand has moved a held cup)."""
        if self.falling:
            self.fall_speed += GRAVITY * dt
            self.position[2] -= self.fall_speed * dt
            if self.clearance() <= 0.0:
                self._land()
        if self.count:
            self._pour()
            self._fall_particles(dt)

    def _land(self) -> None:
        """Stand upright on the surface under the centre, heading kept."""
        yaw = math.atan2(self.rotation[1, 0], self.rotation[0, 0])
        c, s = math.cos(yaw), math.sin(yaw)
        self.rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        height, name = support_below(self.scene, self.position[0], self.position[1])
        self.position[2] = height + self.half_height
        self.falling, self.fall_speed, self.location = False, 0.0, name

    def retained_fraction(self) -> float:
        """The fraction of the full contents the cup can hold at its current tilt."""
        return float(np.interp(self.tilt, self._tilts, self._capacity)) if self.tilt < math.pi / 2 else 0.0

    def _pour(self) -> None:
        """One sphere leaves (from the lip) if the cup holds less than it has."""
        left = int(self.in_cup.sum())
        if left == 0 or left <= math.ceil(self.count * self.retained_fraction() - 1e-9):
            return
        i = int(np.flatnonzero(self.in_cup)[-1])  # the top one
        self.in_cup[i] = False
        a = self.axis
        across = (self._lip() - self.position - self.half_height * a) / self.radius
        spread = (i / max(self.count - 1, 1) - 0.5) * self.radius  # along the lip: a pile, not one spot
        self.particle_position[i] = self._lip() + spread * np.cross(a, across)
        self.particle_speed[i] = 0.0
        self.particle_place[i] = FALLING

    def _lip(self) -> np.ndarray:
        """The rim's lowest point (where a tilted cup pours from)."""
        a = self.axis
        down = np.array([0.0, 0.0, -1.0])
        across = down - (down @ a) * a  # the rim plane's most downward direction
        norm = np.linalg.norm(across)
        across = across / norm if norm > 1e-9 else self.rotation[:, 0]
        return self.position + self.half_height * a + self.radius * across

    def _fall_particles(self, dt: float) -> None:
        r = self._particle_radius
        for i in range(self.count):
            if self.particle_place[i] != FALLING:
                continue
            self.particle_speed[i] += GRAVITY * dt
            p = self.particle_position[i]
            p[2] -= self.particle_speed[i] * dt
            height, name = support_below(self.scene, p[0], p[1])
            if p[2] - r <= height:
                p[2] = height + r
                self.particle_place[i] = name
